"""The paper's claims (docs/design.md section 5), each with a verdict computed from the evaluation.

Rule (four verdicts): each paired figure a claim rests on gets an interval from the crossed
bootstrap over training seeds and test worlds (:func:`qann_pipeline.evaluation.metrics.seed_world_bootstrap`),
paired by task, and reads

- **no effect** when the whole interval lies inside the equivalence band line +- delta (:data:`DELTA`,
  fixed before any result was read: 3 success points and 0.03 SPL on paired differences, 5 % on the
  path-length ratio); a difference smaller than delta counts as none, even where it is clear of 0;
- else **holds** when the interval lies wholly on the claimed side of the line, **does not hold**
  when it lies wholly on the other side, and **not shown** otherwise.

A claim **does not hold** when one of its figures does not; else reads **no effect** when one of
them does (it is not better there, and worse nowhere); else **holds** when all hold; else is **not
shown**, and then prints the seeds a decision would need (:func:`plan`, 80 % power in the worst case
over the true difference, from the bootstrap's seed and world shares: :func:`_need`).

Levels. The primary comparison (:data:`PRIMARY`: C1's success rate against Q-learning only, in the
primary arm) is tested at 95 %. The primary arm's other figures form one secondary family, tested
with Holm's step-down at family-wise 5 %: at each step the undecided figures are judged at level
1 - 0.05 / k (k: how many are still undecided), those decided leave the family, until a step decides
none. The other arms' figures are **exploratory**: each at 95 % with no correction, because those
arms answer "what if the paper meant otherwise" questions asked after reading it, not the
confirmatory one; their verdicts are marked so.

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

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

from .methods import BASELINE, MAIN, METHOD_NAMES, label
from .metrics import ALPHA, decision_power, level_key

# The equivalence band of each paired figure: (line, delta). Fixed by the verdict's design (issue
# "a verdict that decides"), not tuned: 3 success points, 0.03 SPL, 5 % on the path-length ratio.
DELTA = {"success_rate_diff": 0.03, "spl_diff": 0.03, "path_length_ratio": 0.05}
VERDICTS = ("holds", "does not hold", "no effect", "not shown")
PRIMARY = ("C1", "success_rate_diff", "q_only")  # claim, figure, C1's half: the one primary comparison
POWER = 0.8  # of the seeds a "not shown" figure would need
MIN_BOTH_SOLVED = 10  # the path ratio on fewer task-seed pairs both solved is not judged (one has no spread)
FLOOR = 0.02  # a success or SPL difference between two methods both at or below 2 % success (or above 98 %): not judged
# The figures the power analysis's pilot sizes (`qann power`, conf/power/): (key, claim, method a,
# method b, figure), differences a - b per seed, world and task; the first is the primary comparison.
PILOT_FIGURES = (
    ("C1_success_vs_q_only", "C1", MAIN, BASELINE, "success_rate_diff"),
    ("C1_spl_vs_q_only", "C1", MAIN, BASELINE, "spl_diff"),
    ("C1_success_vs_ann_only", "C1", MAIN, "ann_only", "success_rate_diff"),
    ("C1_spl_vs_ann_only", "C1", MAIN, "ann_only", "spl_diff"),
)
ROLES = ("primary", "exploratory")  # the arm's: its figures confirmatory (primary + Holm) or exploratory

RULE = ("a figure reads no effect when its whole interval lies inside the band +- delta (3 success points, 0.03 SPL, "
        "5 % on the path ratio), else holds when it lies wholly on the claimed side, does not hold when wholly on "
        "the other, not shown otherwise; a claim does not hold if one figure does not, else no effect if one figure "
        "shows none, else holds if all hold, else not shown. The primary comparison (C1's success vs Q-learning "
        "only, primary arm) at 95 %; the primary arm's other figures by Holm's step-down at family-wise 5 %; the "
        "other arms exploratory (95 %, uncorrected). Intervals from a crossed bootstrap over training seeds and "
        "test worlds, paired by task; a claim not shown gives the seeds that would decide it at 80 % power")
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


def judge_one(lo: float | None, hi: float | None, side: int, line: float, delta: float) -> str:
    """One figure's verdict (the module's rule) from its interval [lo, hi], the claimed side
    (+1: above ``line``, -1: below) and the band half-width ``delta``."""
    if lo is None or hi is None:
        return "not shown"
    if line - delta < lo and hi < line + delta:
        return "no effect"
    if (lo > line) if side > 0 else (hi < line):
        return "holds"
    if (hi < line) if side > 0 else (lo > line):
        return "does not hold"
    return "not shown"


def combine(verdicts: list[str]) -> str:
    """A claim's verdict from its figures' (the module's rule)."""
    if not verdicts:
        return "not shown"
    if "does not hold" in verdicts:
        return "does not hold"
    if "no effect" in verdicts:
        return "no effect"
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "not shown"


def judge(intervals: list[tuple[float | None, float | None, int, float]], delta: float = 0.0) -> str:
    """The rule on [(lo, hi, side, line)], every figure against the same band ``delta``
    (0: the band is empty and no figure reads "no effect")."""
    return combine([judge_one(lo, hi, side, line, delta) for lo, hi, side, line in intervals])


def holm(figures: list[dict], alpha: float = ALPHA) -> None:
    """Holm's step-down over a family of figures (dicts with ``side``, ``line``, ``delta`` and
    ``ci_levels`` {level_key: [lo, hi]}): sets each figure's ``verdict`` and ``level`` in place.

    While some figures are undecided: k of them remain; each is judged on its interval at level
    1 - alpha / k; those decided leave the family (their level recorded); a step that decides none
    ends the procedure, and the rest are "not shown" at that step's level. This is Holm's
    procedure for the decision p-value of each figure (the smallest alpha' at which its interval
    decides), without computing it."""
    left = list(figures)
    while left:
        level = 1.0 - alpha / len(left)
        decided = []
        for f in left:
            if level_key(level) not in (f.get("ci_levels") or {}):
                raise ValueError(f"{f.get('text', 'a figure')}: no interval at Holm's level {level:.6g} (ci_levels): "
                                 "the evaluation's metrics (reports/metrics/evaluate.json) predate the verdicts, or the "
                                 "family is larger than metrics.HOLM_MAX; rerun the evaluate stage")
            lo, hi = f["ci_levels"][level_key(level)]
            f["level"], f["ci"] = level, [lo, hi]
            f["verdict"] = judge_one(lo, hi, f["side"], f["line"], f["delta"])
            if f["verdict"] != "not shown":
                decided.append(f)
        if not decided:
            return
        left = [f for f in left if f not in decided]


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


def _fmt(v: dict, pct: bool, ci=None, level: float | None = None) -> str:
    """A figure's value with its interval (``ci``, default its 95 % one; ``level`` named when
    it is another)."""
    if v.get("value") is None:
        return "n/a"
    lo, hi = v["ci95"] if ci is None else ci
    at = "" if level is None or abs(level - (1 - ALPHA)) < 1e-12 else f" at {100 * level:.4g} %"
    if pct:
        return (f"{100 * v['value']:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}]{at}" if lo is not None
                else f"{100 * v['value']:+.1f} points")
    return f"{v['value']:.3f} [{lo:.3f}, {hi:.3f}]{at}" if lo is not None else f"{v['value']:.3f}"


def _rates(ev: dict, pair: str) -> tuple[float | None, float | None] | None:
    """The two methods' success rates (over every test task) of a pair key ``a_vs_b``."""
    a, _, b = pair.split(":", 1)[-1].partition("_vs_")
    m = ev.get("methods") or {}
    if a not in m or b not in m:
        return None
    return m[a]["success_rate"].get("value"), m[b]["success_rate"].get("value")


def _thin(f: dict) -> str | None:
    """Why figure ``f`` rests on too little to be judged (None: it does not): defined on fewer
    than two seeds (when there are several), or a path ratio on fewer than
    :data:`MIN_BOTH_SOLVED` tasks both solved."""
    if f.get("pair") is None or f["v"].get("value") is None:
        return "no data"
    rates = f.get("rates")
    if f["figure"] in ("success_rate_diff", "spl_diff") and rates and all(r is not None for r in rates) and (
            max(rates) <= FLOOR or min(rates) >= 1 - FLOOR):
        return (f"both methods at {'or below' if max(rates) <= FLOOR else 'or above'} "
                f"{100 * (FLOOR if max(rates) <= FLOOR else 1 - FLOOR):.0f} % success (a floor, not a comparison)")
    per = f["v"].get("per_seed") or {}
    defined = sum(x is not None for x in per.values())
    if per and defined < min(2, len(per)):
        return f"defined on {defined} of {len(per)} seeds"
    p = f.get("pair")
    if f["figure"] == "path_length_ratio" and p is not None and p.get("both_solved", 0) < MIN_BOTH_SOLVED:
        return f"{p.get('both_solved', 0)} tasks both solved (fewer than {MIN_BOTH_SOLVED})"
    return None


@functools.lru_cache(maxsize=None)  # a pure function of three floats, asked for again and again
def max_se(delta: float, level: float = 1 - ALPHA, power: float = POWER) -> float:
    """The largest standard error at which an interval at ``level`` still decides against
    +- ``delta`` with worst-case ``power`` (:func:`qann_pipeline.evaluation.metrics.decision_power`; about
    delta / 3.41 at 95 % and 80 %)."""
    lo, hi = 0.0, delta
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if decision_power(mid, delta, level) >= power else (lo, mid)
    return lo


def plan(per_seed_var: float, floor_var: float, delta: float, level: float = 1 - ALPHA, power: float = POWER,
         max_seeds: int = 100_000) -> int | None:
    """The fewest seeds S >= 2 with se^2 = floor_var + per_seed_var / S small enough to decide
    (:func:`max_se`); None when the floor alone is too large (more worlds are needed, not more
    seeds) or S would exceed ``max_seeds``. ``floor_var``: the part no number of seeds removes,
    the between-world variance over the number of worlds, every seed being scored on the same
    worlds."""
    target = max_se(delta, level, power) ** 2
    room = target - floor_var
    if room <= 0:
        return None
    s = max(2, math.ceil(per_seed_var / room - 1e-12))
    return s if s <= max_seeds else None


def world_floor(pilot: dict | None, f: dict, n_worlds: int) -> tuple[float | None, float | None]:
    """(var_world / n_worlds, var_world) of figure ``f`` from the power analysis's pilot
    (conf/power/: its figure of the same claim, pair and statistic), or (None, None)."""
    key = _pilot_key(f)
    fig = ((pilot or {}).get("figures") or {}).get(key) if key else None
    if not fig or n_worlds < 1:
        return None, None
    return fig["var_world"] / n_worlds, fig["var_world"]


def _pilot_key(f: dict) -> str | None:
    for key, claim, _a, b, figure in PILOT_FIGURES:
        if (claim, figure, b) == (f["claim"], f["figure"], f["half"]):
            return key
    return None


def shares(f: dict) -> tuple[float | None, float | None]:
    """(per-seed variance, world floor) of figure ``f`` from its own crossed bootstrap
    (:func:`qann_pipeline.evaluation.metrics.seed_world_bootstrap`) on S seeds and W worlds (``n_seeds``,
    ``n_worlds``), the terms of se^2 = floor + per_seed / S that :func:`plan` takes; None where the
    bootstrap gives none (fewer than 2 seeds, or 2 worlds for the floor).

    - per seed: S^2 / (S - 1) boot_se_seeds^2 (the seeds-only bootstrap sees (S - 1) / S of the
      per-seed variance over S), about var_seed + var_resid / W;
    - floor: W / (W - 1) boot_se_worlds^2, about var_world / W + var_resid / (S W), less that
      residual share (the worlds-only bootstrap's world means hold the residual averaged over the
      S seeds of the run, which more seeds shrink), estimated from the interaction share as
      S W / ((S - 1)(W - 1)) boot_se_interaction^2 (the crossed bootstrap sees (S - 1)(W - 1) / (S W)
      of var_resid / (S W), :func:`qann_pipeline.evaluation.metrics.bootstrap_se`); at least 0. Without
      ``boot_se_interaction`` the residual share stays in (a conservative floor)."""
    se_s, se_w, se_g = f.get("boot_se_seeds"), f.get("boot_se_worlds"), f.get("boot_se_interaction")
    n, w = f.get("n_seeds") or 0, f.get("n_worlds") or 0
    if se_s is None or n < 2:
        return None, None
    per_seed = n * n / (n - 1) * se_s * se_s
    if se_w is None or w < 2:
        return per_seed, None
    resid = 0.0 if se_g is None else n * w / ((n - 1) * (w - 1)) * se_g * se_g
    return per_seed, max(0.0, w / (w - 1) * se_w * se_w - resid)


def _need(f: dict, pilot: dict | None = None, n_worlds: int = 0) -> tuple[int | None, str | None]:
    """(seeds, why none) to decide figure ``f`` at its level (:func:`plan`). The part that shrinks
    with the seeds comes from the run's own bootstrap (:func:`shares`); the part that does not,
    every seed being scored on the same worlds, from the pilot's between-world variance over
    ``n_worlds`` (:func:`world_floor`) where the pilot sized this figure, else from the run's own
    bootstrap (:func:`shares`; 0 where it gives none, an optimistic count). ``has_shares`` False
    (set by :func:`claims`): the figure comes from metrics without ``boot_se_seeds``."""
    if f.get("boot_se") is None or (f.get("n_seeds") or 0) < 2:
        return None, "no estimate from this run"
    if not f.get("has_shares", True):
        return None, ("the evaluation's metrics predate the crossed bootstrap (no boot_se_seeds): "
                      "rerun the evaluate stage")
    per_seed, own_floor = shares(f)
    if per_seed is None:
        return None, "no estimate from this run"
    floor, var_w = world_floor(pilot, f, n_worlds)
    where = n_worlds
    if floor is None and own_floor is not None:
        where = f["n_worlds"]
        floor, var_w = own_floor, own_floor * where
    s = plan(per_seed, floor or 0.0, f["delta"], f["level"])
    target = max_se(f["delta"], f["level"]) ** 2
    if s is None and floor is not None and floor >= target:
        return None, f"no number of seeds on these {where} worlds: at least {math.ceil(var_w / target)} worlds"
    return s, (None if s is not None else "more than 100,000")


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


def _figure(ev: dict, name: str, t: Test, role: str, n_seeds: int) -> dict:
    """One figure of claim ``name`` (its test ``t``) as :func:`claims` judges it: the paired
    figure's value and bootstrap parts from ``ev``, its band, and its role (primary, secondary or
    exploratory)."""
    p = _pair(ev, t.pair)
    v = p[t.figure] if p is not None else {"value": None, "ci95": [None, None]}
    pct = t.figure != "path_length_ratio"
    f = {"claim": name, "text": t.text, "figure": t.figure, "half": t.half, "side": t.side, "line": t.line,
         "delta": DELTA[t.figure], "v": v, "pct": pct, "ci_levels": v.get("ci_levels"),
         "boot_se": v.get("boot_se"), "n_seeds": v.get("n_seeds", n_seeds), "pair": p,
         "boot_se_seeds": v.get("boot_se_seeds"), "boot_se_worlds": v.get("boot_se_worlds"),
         "boot_se_interaction": v.get("boot_se_interaction"),
         "n_worlds": v.get("n_worlds"), "has_shares": "boot_se_seeds" in v,
         "rates": _rates(ev, t.pair)}
    if role == "primary" and (name, t.figure, t.half) == PRIMARY:
        f["role"] = "primary"
    else:
        f["role"] = "secondary" if role == "primary" else "exploratory"
    return f


def _judge_figures(flat: list[dict]) -> None:
    """Every figure's ``thin``, ``level``, ``ci`` and ``verdict`` in place: a thin figure is not
    judged (and stays out of Holm's family: it could never decide), the primary and exploratory
    ones at 95 %, the secondary ones by Holm's step-down (:func:`holm`)."""
    for f in flat:
        f["thin"] = _thin(f)
        if f["thin"]:  # not judged, and out of Holm's family (it could never decide)
            f["level"], f["ci"], f["verdict"] = 1 - ALPHA, [None, None], "not shown"
        elif f["role"] != "secondary":
            f["level"], f["ci"] = 1 - ALPHA, list(f["v"]["ci95"])
            f["verdict"] = judge_one(*f["ci"], f["side"], f["line"], f["delta"])
    holm([f for f in flat if f["role"] == "secondary" and not f["thin"]])


def _figure_texts(name: str, f: dict) -> list[str]:
    """A judged figure in words, with its counts and verdict (C2's with SPL's difference beside it)."""
    p = f["pair"]
    if p is None:
        return [f"{f['text']}: n/a"]
    n = p["both_solved"] if f["figure"] == "path_length_ratio" else p["tasks"]
    what = "tasks both solved" if f["figure"] == "path_length_ratio" else "task-seed pairs"
    shown = _fmt(f["v"], f["pct"], f["ci"], f["level"]) if not f["thin"] else \
        f"{_fmt(f['v'], f['pct'], [None, None])}, not judged: {f['thin']}"
    texts = [f"{f['text']}: {shown} ({n} {what}): {f['verdict']}"]
    if name == "C2":
        texts.append(f"SPL difference beside it: {_fmt(p['spl_diff'], True)}")
    return texts


def _claim(name: str, statement: str, fs: list[dict], n_seeds: int, pilot: dict | None,
           n_worlds: int) -> tuple[dict, dict[str, list[str]]]:
    """One claim's entry of :func:`claims` from its judged figures ``fs`` (each given its
    ``seeds_needed`` and ``why_no_seeds`` in place), and its figures' verdicts per C1 half."""
    parts, halves = [], {}
    for f in fs:
        parts += _figure_texts(name, f)
        f["seeds_needed"], f["why_no_seeds"] = (_need(f, pilot, n_worlds) if f["verdict"] == "not shown"
                                                 and not f["thin"] else (None, None))
        if f["half"]:
            halves.setdefault(f["half"], []).append(f["verdict"])
    verdict = combine([f["verdict"] for f in fs])
    needs = [f["seeds_needed"] for f in fs if f["verdict"] == "not shown" and not f["thin"]]
    entry = {
        "verdict": verdict, "statement": statement, "figures": parts, "seeds": n_seeds,
        "seeds_needed": (max(needs) if needs and None not in needs else None) if verdict == "not shown" else None,
        "tests": [{"text": f["text"], "figure": f["figure"], "role": f["role"], "level": f["level"],
                   "value": f["v"].get("value"), "ci": f["ci"], "delta": f["delta"], "verdict": f["verdict"],
                   "seeds_needed": f["seeds_needed"], "why_no_seeds": f["why_no_seeds"],
                   "not_judged": f["thin"]} for f in fs],
    }
    return entry, halves


def _add_halves(c1: dict, halves: dict[str, list[str]], status: str | None, why: str | None) -> None:
    """C1's ``halves`` (each half's verdict; ``untestable`` for a degenerate ANN-only arm) and
    ``ann_only_status`` in place, and, for a degenerate arm, the sentence saying why."""
    halves.setdefault("ann_only", [])
    c1["halves"] = {h: (UNTESTABLE if h == "ann_only" and status == "degenerate" else combine(vs))
                    for h, vs in halves.items()}
    c1["ann_only_status"] = status
    if status == "degenerate":
        c1["figures"].append(
            "vs ANN-only: untestable, the ANN-only arm is degenerate (it learned nothing a constant or random "
            "policy does not do" + (f": {why}" if why else "") + "), so the verdict rests on the Q-only half")


def claims(ev: dict, ann_only_status=None, role: str = "primary", pilot: dict | None = None) -> dict[str, dict]:
    """Per claim: its verdict, its statement, and each figure with its interval and counts.

    ``role`` (:data:`ROLES`): ``primary`` for the primary arm (or a config without arms): the
    primary comparison at 95 %, its other figures by Holm's step-down; ``exploratory`` for the
    other arms: every figure at 95 %, uncorrected. Each claim holds ``tests`` (per figure: its
    text, role, level, value, interval at that level, verdict and, when not shown, the seeds that
    would decide it), ``seeds`` (used) and ``seeds_needed`` (when the claim is not shown: the most
    any of its undecided figures needs; None when unknown).

    ``ann_only_status`` (see :func:`ann_only_state`): where it is ``degenerate``, C1's ANN-only
    half reads ``untestable`` and C1's verdict rests on its Q-only half. C1 also carries
    ``halves``, each half's own verdict by the same rule (``untestable`` for a degenerate
    ANN-only arm), and ``ann_only_status``. ``pilot`` (conf/power/'s figures) gives the
    between-world variance the seeds-needed estimate cannot shrink (:func:`_need`)."""
    if role not in ROLES:
        raise ValueError(f"role: one of {', '.join(ROLES)}, got {role!r}")
    n_seeds = len(ev.get("seeds", []))
    n_worlds = int(ev.get("worlds") or 0)
    status, why = ann_only_state(ann_only_status)
    figs: dict[str, list[dict]] = {}
    for name, (_statement, tests) in _tests().items():
        figs[name] = [_figure(ev, name, t, role, n_seeds) for t in tests
                      if not (t.half == "ann_only" and status == "degenerate")]
    _judge_figures([f for fs in figs.values() for f in fs])
    out = {}
    for name, (statement, _tests_of) in _tests().items():
        out[name], halves = _claim(name, statement, figs[name], n_seeds, pilot, n_worlds)
        if name == "C1":
            _add_halves(out[name], halves, status, why)
    return out


def family_claims(ev: dict, arm: str | None, primary: str | None, family: str = "test", ann_only_metrics=None,
                  pilot: dict | None = None) -> dict[str, dict]:
    """:func:`claims` of one arm's summary ``ev`` on one test family, as the report judges it: the
    primary arm's figures confirmatory on the test split only (everything else exploratory), the
    pilot's world share only where it was measured (the test split), and the ANN-only status
    taken from ``ann_only_metrics`` (its stage's metrics) when they carry one."""
    m = ann_only_metrics if isinstance(ann_only_metrics, Mapping) and (
        "status" in ann_only_metrics or "overall" in ann_only_metrics) else None
    test = family == "test"
    return claims(ev, ann_only_status=m, role="primary" if test and arm in (None, primary) else "exploratory",
                  pilot=pilot if test else None)


def primary_line(verdicts: dict) -> str | None:
    """The primary comparison's verdict in one sentence, from the primary arm's :func:`claims`."""
    c = verdicts.get(PRIMARY[0]) or {}
    for t in c.get("tests", []):
        if t["role"] == "primary":
            lo, hi = t["ci"]
            iv = f" [{100 * lo:+.1f}, {100 * hi:+.1f}]" if lo is not None else ""
            need = ""
            if t["verdict"] == "not shown" and t.get("not_judged"):
                need = f"; not judged: {t['not_judged']}"
            elif t["verdict"] == "not shown":
                need = (f"; deciding it against +-{100 * t['delta']:.0f} points at {100 * POWER:.0f} % power would take "
                        + (f"about {t['seeds_needed']} seeds" if t["seeds_needed"] else t.get("why_no_seeds") or "?"))
            v = "n/a" if t["value"] is None else f"{100 * t['value']:+.1f} points"
            return (f"**{t['verdict']}**: {t['text']}, {v}{iv} (95 %), {c.get('seeds', 0)} seeds{need}")
    return None


def claim_lines(ev: dict, verdicts: dict | None = None, ann_only_status=None) -> list[str]:
    """One line per claim, for the top of the report: of ``verdicts`` (what :func:`claims`
    returned) when given, else of ``claims(ev, ann_only_status)``."""
    cs = verdicts if verdicts is not None else claims(ev, ann_only_status)
    return [f"- **{k}** ({c['statement']}): **{c['verdict']}**. " + "; ".join(c["figures"]) +
            f". {c['seeds']} seed{'' if c['seeds'] == 1 else 's'}" + _needed_text(c) + "." for k, c in cs.items()]


def _needed_text(c: dict) -> str:
    if c["verdict"] != "not shown":
        return ""
    n = c.get("seeds_needed")
    if n:
        return f"; a decision would need about {n} seeds at {100 * POWER:.0f} % power"
    whys = [t["why_no_seeds"] or t["not_judged"] for t in c.get("tests", []) if t["verdict"] == "not shown"
            and (t.get("why_no_seeds") or t.get("not_judged"))]
    return "; no seed count decides it from this run" + (f" ({'; '.join(dict.fromkeys(whys))})" if whys else "")


def context_lines(ev: dict) -> list[str]:
    """What the learned methods' figures are to be read against: the references that need no
    learning (Bug2, the textbook sensor-based planner for this robot's situation, and
    straight-to-goal) beside DQN and any method of the user's own (evaluation/methods.py), on the
    same test tasks."""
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
    parts += [f"{label(name)} {rate(name)}" for name in m if name not in METHOD_NAMES]  # a user's own methods
    return [f"- Context: {'; '.join(parts)}."] if parts else []
