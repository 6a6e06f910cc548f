"""The report (reporting/report.py): its verdicts and tables from the debug pipeline, and that it
follows the metrics it reads."""

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from qann_pipeline.reporting.report import build_report
from qann_pipeline.stages import report as report_stage


@pytest.mark.slow
def test_report_from_the_debug_pipeline(debug_pipeline):
    cfg, paths, _ = debug_pipeline
    out = report_stage.run(cfg, paths)
    text = paths.report.read_text()
    for label in ("Q-learning only", "Q-ANN (supervised)", "Q-ANN (retrained)", "ANN only", "DQN (SB3)",
                  "straight-to-goal", "random"):
        assert f"| {label} |" in text
    assert set(out["claims"]) == {"C1", "C2", "C3"}
    head = text.split("## Test worlds")[0]
    for claim, v in out["claims"].items():  # the report opens with one line per claim
        assert v in ("holds", "does not hold", "no effect", "not shown") and f"- **{claim}**" in head
        assert f"**{v}**" in head
    assert "Rule: a figure reads no effect when" in head and f"{len(cfg['seeds'])} training seeds" in head
    assert "**Primary comparison**" in head and "| arm | claim | verdict |" in head
    assert "On the structured family" in head and "### The structured family: every method" not in head
    assert "## The structured family: every method" in text and "Success per world kind" in text
    assert (paths.figures / "difficulty.png").read_bytes()[:4] == b"\x89PNG"
    assert set(out["families"]["structured"]["None"]) == {"C1", "C2", "C3"}
    for f in ("summary.png", "learning_curves.png", "learning_speed.png"):
        assert (paths.figures / f).read_bytes()[:4] == b"\x89PNG"
    assert out["figures"] and all(Path(f).is_file() for f in out["figures"])
    assert "Package versions:" in text and "| stage | wall time" not in text  # timings live apart
    assert "## Robustness: sensor perturbations" in text and "| nominal | noise=0.02 |" in text
    assert (paths.figures / "robustness.png").read_bytes()[:4] == b"\x89PNG"
    assert "Per training seed" in text and all(f"seed {s}" in text for s in cfg["seeds"])
    speed = pd.read_csv(paths.learning_speed)
    assert {"q_only", "q_ann_retrained", "ann_only", "dqn"} <= set(speed["method"])
    assert (speed["seeds"] == len(cfg["seeds"])).any()
    heads = {f.stem: json.loads(f.read_text()) for f in paths.headline.glob("*.json")}
    assert heads["q_ann_retrained"]["C1"] == out["claims"]["C1"] and set(heads["dqn"]) == {"success", "spl", "path_ratio"}



def _interval(value, lo, hi):
    from qann_pipeline.evaluation.metrics import holm_levels, level_key

    # the same interval at every Holm level: the secondary figures are judged at those
    return {"value": value, "ci95": [lo, hi], "ci_levels": {level_key(lv): [lo, hi] for lv in holm_levels()}}



@pytest.mark.slow
def test_report_changes_with_the_metrics(debug_pipeline, tmp_path):
    """The verdicts are computed: rewrite the paired figures, the claims follow."""
    cfg, paths, _ = debug_pipeline
    from qann_pipeline.core.paths import Paths

    copy = tmp_path / "copy"
    shutil.copytree(paths.root, copy)
    p = Paths(cfg, copy)
    # the ANN-only comparator as learned, so that both halves of C1 count (degenerate: below)
    ann_only = json.loads(p.metrics_file("ann_only").read_text())
    p.metrics_file("ann_only").write_text(json.dumps({**ann_only, "status": "learned", "status_text": "probe"}))
    ev = json.loads(p.metrics_file("evaluate").read_text())
    for key in ("q_ann_retrained_vs_q_only", "q_ann_retrained_vs_ann_only"):
        ev["paired"][key].update(success_rate_diff=_interval(0.2, 0.1, 0.3), spl_diff=_interval(0.1, 0.05, 0.15),
                                 path_length_ratio=_interval(0.9, 0.85, 0.95),
                                 both_solved=50)  # enough tasks both solved for the path ratio to be judged
    for m in ("q_ann_retrained", "q_only", "ann_only"):  # off the 2 % floor (tiny budgets succeed rarely)
        ev["methods"][m]["success_rate"].update(value=0.5, ci95=[0.4, 0.6])
    p.metrics_file("evaluate").write_text(json.dumps(ev))
    out = build_report(cfg, p)["claims"]
    assert out["C1"] == "holds" and out["C2"] == "holds"
    ev["paired"]["q_ann_retrained_vs_ann_only"]["spl_diff"] = _interval(-0.1, -0.15, -0.05)
    ev["paired"]["q_ann_retrained_vs_q_only"]["path_length_ratio"] = _interval(1.1, 1.05, 1.2)
    p.metrics_file("evaluate").write_text(json.dumps(ev))
    out = build_report(cfg, p)["claims"]
    assert out["C1"] == "does not hold" and out["C2"] == "does not hold"
    assert "- **C1** (Q-ANN (retrained) is better than either part alone): **does not hold**" in p.report.read_text()
    # a degenerate ANN-only comparator tests nothing: C1's ANN-only half is untestable, C1 rests on Q-only
    p.metrics_file("ann_only").write_text(json.dumps({**ann_only, "status": "degenerate", "status_text": "probe"}))
    out = build_report(cfg, p)["claims"]
    assert out["C1"] == "holds"
    text = p.report.read_text()
    assert "vs ANN-only: untestable, the ANN-only arm is degenerate" in text and "ANN-only status: **degenerate**" in text
