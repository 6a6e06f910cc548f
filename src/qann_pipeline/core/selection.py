"""Keeping the best evaluation: the one rule every learner selects its kept weights by.

Each learner evaluates what it is training every so often (the Q-table's greedy rollouts, the
ANN's validation accuracy, the retrained network's and DQN's validation tasks) and keeps a copy of
the best so far. :class:`BestKeeper` is that rule, written once: what counts as better (a tie goes
to the later evaluation, the more trained one, or stays with the earlier), and ``last`` (keep the
latest whatever its score) for the Q-table's ``keep: last``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal


class BestKeeper:
    """The best score offered so far, the step it came at and a snapshot of what scored it.

    ``ties``: ``later`` keeps an equal score's newer snapshot (``>=``), ``earlier`` the first one
    (``>``). ``rule``: ``best`` or ``last`` (every offer is kept). ``score``, ``step`` and
    ``value`` are the starting point: what is kept when no offer beats it (e.g. the untrained
    weights at step 0, or nothing with a score below every real one)."""

    def __init__(self, ties: Literal["later", "earlier"] = "later", rule: Literal["best", "last"] = "best",
                 score: float = -1.0, step: int | None = None, value: Any = None):
        if ties not in ("later", "earlier"):
            raise ValueError(f"ties: later or earlier, got {ties!r}")
        if rule not in ("best", "last"):
            raise ValueError(f"rule: best or last, got {rule!r}")
        self.ties, self.rule = ties, rule
        self.score, self.step, self.value = score, step, value

    def beats(self, score: float) -> bool:
        """Whether an offer of ``score`` would be kept."""
        if self.rule == "last":
            return True
        return score >= self.score if self.ties == "later" else score > self.score

    def offer(self, step: int, score: float, snapshot: Callable[[], Any]) -> bool:
        """Keep ``snapshot()`` (called only when kept) if ``score`` beats the kept one; True if kept."""
        if not self.beats(score):
            return False
        self.score, self.step, self.value = score, step, snapshot()
        return True
