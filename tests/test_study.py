"""Studies: evaluate.split, the stages a sweep job skips, the job's intervals over its training
seeds, and the sweep report's intervals, order and categorical figures (conf/study/qann.yaml)."""

import contextlib
import io
import json
import math
from pathlib import Path

import pandas as pd
import pytest
import yaml
from scipy import stats

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.core.config import ConfigError
from qann_pipeline.pipeline.settings import load_config
from qann_pipeline.sweeps.sweep import job_summary, run_pipeline
from qann_pipeline.sweeps.sweep_report import SweepReportError, sweep_report

ROOT = Path(__file__).resolve().parents[1]
STUDY = ["experiment=debug", "study=qann", "variant=base"]


def _cfg(overrides):
    return yaml.safe_load(compose_params(ROOT / "conf", overrides))


def test_the_study_group_and_the_default_split():
    default = _cfg([])
    assert load_config(default).evaluate.split == "test"
    assert _cfg(["variant=base"]) == default  # the base variant changes nothing
    s = _cfg(STUDY)
    assert s["seeds"] == [0, 1, 2] and s["jobs"] == 2
    assert s["evaluate"]["split"] == "validation" and s["evaluate"]["perturbations"] == []
    assert s["evaluate"]["methods"] == ["q_only", "q_ann", "q_ann_retrained"] and s["evaluate"]["trajectory_worlds"] == 0
    assert s["worlds"] == _cfg(["experiment=debug"])["worlds"]  # after the experiment: its budgets stay


@pytest.fixture(scope="module")
def study_job(tmp_path_factory):
    """One study job on the debug budgets, one seed in-process (a few seconds)."""
    root = tmp_path_factory.mktemp("study") / "job"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        summary = run_pipeline(_cfg([*STUDY, "seeds=[0]", "jobs=1"]), root)
    return root, summary, out.getvalue()


def test_a_study_job_skips_what_nobody_reads_and_evaluates_on_validation(study_job):
    root, summary, stdout = study_job
    assert "ann_only skipped: ann_only is not in evaluate.methods" in stdout
    assert "train_dqn skipped: dqn is not in evaluate.methods" in stdout
    assert "report skipped: evaluate.split is validation" in stdout
    assert "evaluate ..." in stdout and "retrain_ann ..." in stdout
    assert not (root / "data/models/ann_only").exists() and not (root / "data/models/dqn").exists()
    assert not (root / "reports/report.md").exists()
    assert set(json.loads((root / "timings.json").read_text())) == {
        "generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "evaluate"}
    ev = json.loads((root / "reports/metrics/evaluate.json").read_text())
    assert ev["split"] == "validation" and set(ev["methods"]) == {"q_only", "q_ann", "q_ann_retrained"}
    n_validation = len(list((root / "data/worlds/validation").glob("*.json")))
    assert ev["worlds"] == n_validation != len(list((root / "data/worlds/test").glob("*.json")))
    assert summary == json.loads((root / "summary.json").read_text())
    assert summary["evaluate.split"] == "validation" and summary["seeds"] == 1
    for m in ("q_only", "q_ann", "q_ann_retrained"):
        assert summary[f"{m}.success_rate_lo"] <= summary[f"{m}.success_rate"] <= summary[f"{m}.success_rate_hi"]
        assert f"{m}.spl_lo" in summary and f"{m}.spl_hi" in summary
        assert summary[f"{m}.success_rate_seed_ci95"] is None  # one seed: no t-interval
    assert summary["ann.val_accuracy_n"] == 1 and summary["ann.val_accuracy_ci95"] is None
    assert "dqn.success_rate" not in summary and not any(k.startswith("verdict.") for k in summary)


@pytest.mark.parametrize("value", ["train", "Validation"])
def test_a_bad_split_is_named(tmp_path, value):
    cfg = _cfg(["experiment=debug", f"++evaluate.split={value}"])
    with pytest.raises(ConfigError, match=rf"evaluate\.split: must be test or validation, got '{value}'"):
        run_pipeline(cfg, tmp_path / "job")
    assert not (tmp_path / "job").exists()


def _metric(value, lo, hi, per_seed):
    return {"value": value, "ci95": [lo, hi], "per_seed": per_seed}


def _metrics(acc, success, split="validation"):
    """A job's stage metrics as run_pipeline gathers them, one training seed per value."""
    seeds = {str(s): {"val_accuracy": a, "hidden_size": 8} for s, a in enumerate(acc)}
    per = {str(s): x for s, x in enumerate(success)}
    mean = sum(success) / len(success)
    methods = {m: {"success_rate": _metric(mean, mean - 0.05, mean + 0.04, per),
                   "collision_rate": _metric(0.1, 0.0, 0.2, {}), "spl": _metric(mean / 2, mean / 2 - 0.03, mean / 2 + 0.03, per),
                   "path_ratio": _metric(1.2, 1.1, 1.3, {}), "n_seeds": len(success)}
               for m in ("q_only", "q_ann", "q_ann_retrained")}
    return {"qlearn": {"seeds": {"0": {"greedy_success_rate": 0.5}, "1": {"greedy_success_rate": 0.7},
                                 "2": {"greedy_success_rate": 0.6}}},
            "train_ann": {"seeds": seeds}, "evaluate": {"seeds": list(range(len(success))), "split": split, "methods": methods}}


def test_job_summary_has_the_intervals_over_training_seeds():
    s = job_summary(_metrics([0.6, 0.62, 0.7], [0.5, 0.6, 0.7]))
    half = stats.t.ppf(0.975, 2) * 0.1 / math.sqrt(3)  # sd of (0.5, 0.6, 0.7) is 0.1
    assert s["ann.val_accuracy"] == pytest.approx(0.64) and s["ann.val_accuracy_n"] == 3
    assert s["q_ann_retrained.success_rate_seed_ci95"] == pytest.approx(half)
    assert s["qlearn.validation_success_ci95"] == pytest.approx(half)
    assert s["q_ann_retrained.success_rate_lo"] == pytest.approx(0.55) and s["q_ann_retrained.spl_hi"] == pytest.approx(0.33)
    assert s["evaluate.split"] == "validation" and s["q_only.n_seeds"] == 3
    json.dumps(s, allow_nan=False)  # summary.json takes it as it is


def _job(root: Path, name: str, overrides: list[str], summary: dict) -> None:
    (root / name / ".hydra").mkdir(parents=True)
    (root / name / ".hydra/overrides.yaml").write_text(yaml.safe_dump(overrides))
    (root / name / "summary.json").write_text(json.dumps(summary))


def test_sweep_report_of_a_study_intervals_order_and_figures(tmp_path):
    sweep = tmp_path / "multirun"
    # variant names of strings, the seeds inside each job (n = 1 per row)
    for k, (v, acc, success) in enumerate([("base", [0.6, 0.62, 0.7], [0.5, 0.6, 0.7]),
                                           ("wide_hidden", [0.8, 0.8, 0.8], [0.1, 0.2, 0.3]),
                                           ("modern_trainer", [0.7, 0.75, 0.7], [0.8, 0.8, 0.9])]):
        _job(sweep, str(k), ["study=qann", f"variant={v}"], job_summary(_metrics(acc, success)))
    out = tmp_path / "page"
    res = sweep_report(sweep, out, sort="q_ann_retrained.success_rate")
    md = (out / "sweep.md").read_text()
    assert "the **validation** worlds (`evaluate.split`), 3 training seeds per job" in md
    assert "(the same in every job: study=qann)" in md
    rows = [line for line in md.splitlines() if line.startswith("| ") and "variant" not in line]
    # the best point (the highest q_ann_retrained.spl, the default objective) is marked
    assert [r.split(" | ")[0].strip("| ") for r in rows] == ["modern_trainer **(best)**", "base", "wide_hidden"]
    header = next(line for line in md.splitlines() if line.startswith("| variant"))
    for col in ("q_ann_retrained.spl", "ann.val_accuracy", "qlearn.validation_success"):
        assert col in header
    base = rows[1]
    assert "0.600 [0.55, 0.64]" in base  # the job's bootstrap bounds of evaluate
    half = stats.t.ppf(0.975, 2) * math.sqrt(((0.6 - 0.64) ** 2 + (0.62 - 0.64) ** 2 + (0.7 - 0.64) ** 2) / 2) / math.sqrt(3)
    assert f"0.640 ± {half:.3f}" in base  # the copy's accuracy ± the t-interval over its seeds
    assert list(res["table"]["variant"]) == ["modern_trainer", "base", "wide_hidden"]
    for f in ("sweep_variant.png", "sweep_variant_copy_accuracy.png"):
        assert (out / "figures" / f).read_bytes()[:4] == b"\x89PNG" and f"](figures/{f})" in md
    with pytest.raises(SweepReportError, match=r"--sort nope: not a column"):
        sweep_report(sweep, out, sort="nope")
    assert qann(["sweep-report", str(sweep), "--out", str(out), "--sort", "nope"]) == 1
    with contextlib.redirect_stdout(io.StringIO()):
        assert qann(["sweep-report", str(sweep), "--out", str(out), "--sort", "ann.val_accuracy"]) == 0
    assert list(pd.read_csv(out / "sweep_summary.csv")["variant"]) == ["wide_hidden", "modern_trainer", "base"]


@pytest.mark.slow
def test_sweep_report_over_swept_seeds_and_a_second_categorical_key(tmp_path):
    sweep = tmp_path / "multirun"
    k = 0
    for v in ("base", "wide_hidden"):
        for reward in ("default", "paper"):
            for seed in (0, 1):
                x = 0.3 + 0.2 * (v == "base") + 0.1 * seed
                _job(sweep, str(k), [f"variant={v}", f"reward={reward}", f"seeds=[{seed}]"],
                     job_summary(_metrics([x], [x], split="test")))
                k += 1
    res = sweep_report(sweep, tmp_path / "page")
    t = res["table"]
    assert list(t["n"]) == [2, 2, 2, 2]
    half = stats.t.ppf(0.975, 1) * math.sqrt(0.005) / math.sqrt(2)  # sd of (x, x + 0.1)
    assert t["q_ann_retrained.success_rate_ci95"].iloc[0] == pytest.approx(half)
    assert t["q_ann_retrained.success_rate_lo"].isna().all()  # a job's own bounds: rows of one job only
    md = res["markdown"]
    assert "the **test** worlds" in md and "1 training seed per job" in md
    rows = [line for line in md.splitlines() if line.startswith("| ") and "variant" not in line]
    assert len(rows) == 4 and f"0.550 ± {half:.3f}" in rows[0] and not any(" [" in r for r in rows)
    names = {Path(f).name for f in res["figures"]}
    assert {"sweep_variant.png", "sweep_reward.png", "sweep_heatmap.png"} <= names
