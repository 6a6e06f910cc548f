"""The paper's claims (DESIGN.md section 5), each with a verdict computed from the evaluation.

Rule: a claim **holds** when the 95 % interval of every paired figure it rests on lies wholly on
the claimed side, **does not hold** when the interval of at least one lies wholly on the other
side, and is **not shown** otherwise (an interval that straddles the line, or no data). The
intervals come from the two-level bootstrap over training seeds and test worlds, paired by task.

- C1, better than either part alone: the retrained Q-ANN against Q-learning only and against
  ANN-only, on success rate and on SPL (differences > 0). Its ANN-only half is **untestable** when
  the ANN-only arm's status (its stage, :mod:`.stages.ann_only`) is ``degenerate``: a comparator
  that learned nothing a constant or random policy does not do tests nothing. C1's verdict then
  rests on its Q-only half alone, and its text says why the other half is untestable.
- C2, shorter paths than Q-learning only: the paired path-length ratio (retrained Q-ANN / Q-only)
  on the tasks both solved (< 1); SPL's difference beside it.
- C3, the ANN compensates what the table cannot learn: on the test tasks where Q-learning only
  met states its table never visited, the retrained Q-ANN's success against Q-only's (> 0); the
  learning-speed figure (validation success against env steps) beside it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from .methods import BASELINE, MAIN, label

RULE = ("holds when the 95 % interval of every paired figure lies wholly on the claimed side, does not hold when "
        "one lies wholly on the other side, not shown otherwise; intervals from a two-level bootstrap over training "
        "seeds and test worlds, paired by task")
UNTESTABLE = "untestable"  # the verdict of a half of C1 whose comparator learned nothing
ANN_ONLY_STATUSES = ("learned", "degenerate")


@dataclass(frozen=True)
class Test:
    """One paired figure of a claim: ``figure`` of ``pair`` is claimed to be above (side +1) or
    below (side -1) ``line``."""

    pair: str
    figure: str
    side: int
    line: float
    text: str
    half: str = ""  # C1's halves: "q_only" or "ann_only" (the comparator the figure is against)


def judge(intervals: list[tuple[float | None, float | None, int, float]]) -> str:
    """The rule on [(lo, hi, side, line)]."""
    if not intervals or any(lo is None or hi is None for lo, hi, _, _ in intervals):
        return "not shown"
    if any((hi < line) if side > 0 else (lo > line) for lo, hi, side, line in intervals):
        return "does not hold"
    if all((lo > line) if side > 0 else (hi < line) for lo, hi, side, line in intervals):
        return "holds"
    return "not shown"


def _tests() -> dict[str, tuple[str, list[Test]]]:
    a = MAIN
    return {
        "C1": (f"{label(a)} is better than either part alone", [
            Test(f"{a}_vs_{BASELINE}", "success_rate_diff", +1, 0.0, "success vs Q-learning only", "q_only"),
            Test(f"{a}_vs_{BASELINE}", "spl_diff", +1, 0.0, "SPL vs Q-learning only", "q_only"),
            Test(f"{a}_vs_ann_only", "success_rate_diff", +1, 0.0, "success vs ANN-only", "ann_only"),
            Test(f"{a}_vs_ann_only", "spl_diff", +1, 0.0, "SPL vs ANN-only", "ann_only"),
        ]),
        "C2": (f"{label(a)} finds shorter paths than Q-learning only", [
            Test(f"{a}_vs_{BASELINE}", "path_length_ratio", -1, 1.0, "path ratio on the tasks both solved"),
        ]),
        "C3": (f"{label(a)} compensates what the table cannot learn", [
            Test(f"unvisited:{a}_vs_{BASELINE}", "success_rate_diff", +1, 0.0,
                 "success vs Q-learning only where Q-only met unvisited states"),
        ]),
    }


def _pair(ev: dict, key: str) -> dict | None:
    if key.startswith("unvisited:"):
        return (ev.get("unvisited_tasks") or {}).get(key.split(":", 1)[1])
    return (ev.get("paired") or {}).get(key)


def _fmt(v: dict, pct: bool) -> str:
    if v.get("value") is None:
        return "n/a"
    lo, hi = v["ci95"]
    if pct:
        return (f"{100 * v['value']:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}]" if lo is not None
                else f"{100 * v['value']:+.1f} points")
    return f"{v['value']:.3f} [{lo:.3f}, {hi:.3f}]" if lo is not None else f"{v['value']:.3f}"


def ann_only_state(ann_only_status) -> tuple[str | None, str | None]:
    """(status, why) from what the caller knows of the ANN-only arm's status: None (unknown: C1
    as before), ``"learned"`` / ``"degenerate"``, or a mapping: the ann_only stage's metrics
    (top-level ``status`` and ``status_text``, pooled figures under ``overall``) or that
    ``overall`` block (``status``, ``validation_success``, ``best_reference``, ``margin``)."""
    if ann_only_status is None:
        return None, None
    if isinstance(ann_only_status, str):
        st, why = ann_only_status, None
    elif isinstance(ann_only_status, Mapping):
        m = ann_only_status
        st = m.get("status")
        if isinstance(st, Mapping):
            return ann_only_state(st)
        if st is None and isinstance(m.get("overall"), Mapping):
            st = m["overall"].get("status")
        why = m.get("status_text") or _why(m.get("overall") if isinstance(m.get("overall"), Mapping) else m)
    else:
        raise TypeError(f"ann_only_status: a status string or the ann_only metrics, got {type(ann_only_status).__name__}")
    if st not in ANN_ONLY_STATUSES:
        raise ValueError(f"ann_only_status: one of {', '.join(ANN_ONLY_STATUSES)} (or None), got {st!r}")
    return st, why


def _why(block: Mapping) -> str | None:
    """The evidence of an ``overall`` block in words, or None where it has none."""
    try:
        best, margin = block["best_reference"], block["margin"]
        lo, hi = margin["ci95"]
        text = (f"its kept validation success {100 * block['validation_success']:.1f} % against the best policy that "
                f"needs no learning, {best['name']} at {100 * best['success_rate']:.1f} % (margin "
                f"{100 * margin['value']:+.1f} points, 95 % interval [{100 * lo:+.1f}, {100 * hi:+.1f}])")
    except (KeyError, TypeError, ValueError):
        return None
    share = block.get("action_share")
    if isinstance(share, Mapping) and share:
        top = max(share, key=share.get)
        text += f"; {100 * share[top]:.0f} % of its validation steps are {top}"
    return text


def claims(ev: dict, ann_only_status=None) -> dict[str, dict]:
    """Per claim: its verdict, its statement, and each figure with its interval and counts.

    ``ann_only_status`` (see :func:`ann_only_state`): where it is ``degenerate``, C1's ANN-only
    half reads ``untestable`` and C1's verdict rests on its Q-only half. C1 also carries
    ``halves``, each half's own verdict by the same rule (``untestable`` for a degenerate
    ANN-only arm), and ``ann_only_status``."""
    n_seeds = len(ev.get("seeds", []))
    status, why = ann_only_state(ann_only_status)
    out = {}
    for name, (statement, tests) in _tests().items():
        parts, intervals, halves = [], [], {}
        for t in tests:
            if t.half == "ann_only" and status == "degenerate":
                halves[t.half] = []
                continue
            p = _pair(ev, t.pair)
            if p is None:
                iv = (None, None, t.side, t.line)
                parts.append(f"{t.text}: n/a")
            else:
                v = p[t.figure]
                iv = (*v["ci95"], t.side, t.line)
                n = p["both_solved"] if t.figure == "path_length_ratio" else p["tasks"]
                what = "tasks both solved" if t.figure == "path_length_ratio" else "task-seed pairs"
                parts.append(f"{t.text}: {_fmt(v, t.figure != 'path_length_ratio')} ({n} {what})")
                if name == "C2":
                    parts.append(f"SPL difference beside it: {_fmt(p['spl_diff'], True)}")
            intervals.append(iv)
            if t.half:
                halves.setdefault(t.half, []).append(iv)
        out[name] = {"verdict": judge(intervals), "statement": statement, "figures": parts, "seeds": n_seeds}
        if halves:
            out[name]["halves"] = {h: (UNTESTABLE if h == "ann_only" and status == "degenerate" else judge(ivs))
                                   for h, ivs in halves.items()}
            out[name]["ann_only_status"] = status
            if status == "degenerate":
                out[name]["figures"].append(
                    "vs ANN-only: untestable, the ANN-only arm is degenerate (it learned nothing a constant or random "
                    "policy does not do" + (f": {why}" if why else "") + "), so the verdict rests on the Q-only half")
    return out


def claim_lines(ev: dict, verdicts: dict | None = None, ann_only_status=None) -> list[str]:
    """One line per claim, for the top of the report: of ``verdicts`` (what :func:`claims`
    returned) when given, else of ``claims(ev, ann_only_status)``."""
    cs = verdicts if verdicts is not None else claims(ev, ann_only_status)
    return [f"- **{k}** ({c['statement']}): **{c['verdict']}**. " + "; ".join(c["figures"]) +
            f". {c['seeds']} seed{'' if c['seeds'] == 1 else 's'}." for k, c in cs.items()]


def context_lines(ev: dict) -> list[str]:
    """What the learned methods' figures are to be read against: the references that need no
    learning (Bug2, the textbook sensor-based planner for this robot's situation, and
    straight-to-goal) beside DQN, on the same test tasks."""
    m = ev.get("methods", {})

    def rate(name: str) -> str:
        v = m[name]["success_rate"]
        lo, hi = v["ci95"]
        ci = f" [{100 * lo:.1f}, {100 * hi:.1f}]" if lo is not None else ""
        return f"{100 * v['value']:.1f} %{ci} success (SPL {m[name]['spl']['value']:.3f})"

    parts = []
    if "bug2" in m:
        parts.append(f"Bug2, with no learning, reaches {rate('bug2')}")
    if "straight_to_goal" in m:
        parts.append(f"straight-to-goal {rate('straight_to_goal')}")
    if "dqn" in m:
        parts.append(f"DQN {rate('dqn')}")
    return [f"- Context: {'; '.join(parts)}."] if parts else []
