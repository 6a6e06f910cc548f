"""The report's verdict, the tiny end-to-end `dvc repro`, and a 2-job joblib sweep."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from qann_pipeline.reporting.report import build_report
from qann_pipeline.stages import report as report_stage

ROOT = Path(__file__).resolve().parents[1]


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


def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        src = ROOT / f
        if src.is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / f)


def _run(cmd, cwd, timeout=600):
    env = dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t",
               GIT_COMMITTER_EMAIL="t@t", DVC_NO_ANALYTICS="1")
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_tiny_dvc_repro_end_to_end_and_a_remote_round_trip(tmp_path):
    repo = tmp_path / "repo"
    _copy_repo(repo)
    for d in ("data", "reports"):
        shutil.rmtree(repo / d, ignore_errors=True)
    (repo / "dvc.lock").unlink(missing_ok=True)
    assert _run(["git", "init", "-q"], repo).returncode == 0
    r = _run([sys.executable, "-m", "qann_pipeline.cli", "params", "experiment=debug"], repo)
    assert r.returncode == 0, r.stderr
    assert _run(["git", "add", "-A"], repo).returncode == 0
    assert _run(["git", "commit", "-qm", "tiny"], repo).returncode == 0
    r = _run(["dvc", "repro"], repo)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    report = (repo / "reports" / "report.md").read_text()
    assert "| Q-ANN (retrained) |" in report and "| DQN (SB3) |" in report
    ep = pd.read_csv(repo / "reports" / "eval" / "episodes.csv")
    assert ep["method"].nunique() == 8
    # the arms' methods once per arm, the shared ones (DQN, the references) once
    assert set(ep.loc[ep["method"] == "q_only", "arm"]) == {"paper_literal", "faithful", "beyond"}
    assert set(ep.loc[ep["method"].isin(["dqn", "bug2"]), "arm"]) == {"all"}
    assert "## Arm `faithful` (primary)" in report and "## Arm `paper_literal`" in report
    r = _run(["dvc", "status"], repo)
    assert r.returncode == 0 and "up to date" in r.stdout, r.stdout
    # a collaborator's round trip through a DVC remote (a local folder here; README "Sharing results")
    remote = tmp_path / "remote"
    for cmd in (["dvc", "remote", "add", "-d", "shared", str(remote)], ["dvc", "push"], ["git", "add", "-A"],
                ["git", "commit", "-qm", "results and the remote"]):
        r = _run(cmd, repo)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-2000:])
    clone = tmp_path / "clone"
    assert _run(["git", "clone", "-q", str(repo), str(clone)], tmp_path).returncode == 0
    assert not (clone / "data" / "arms").exists()  # the data are not in git
    r = _run(["dvc", "pull"], clone)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    for arm in ("paper_literal", "faithful", "beyond"):  # every arm's chain in its own folder
        table = Path("data") / "arms" / arm / "qtable" / "seed_0" / "qtable.npz"
        assert (clone / table).read_bytes() == (repo / table).read_bytes()
    r = _run(["dvc", "status"], clone)
    assert r.returncode == 0 and "up to date" in r.stdout, r.stdout  # nothing to rerun
    r = _run(["dvc", "repro", "--dry"], clone)
    assert "Running stage" not in r.stdout, r.stdout
    # A value out of range for a late stage (train_ann's ann.a) stops dvc repro at its first stage,
    # check_config, with one line naming the key and its range: no world is generated, no table trained.
    r = _run([sys.executable, "-m", "qann_pipeline.cli", "params", "experiment=debug", "ann.a=20", "qlearning.episodes=7"],
             clone)
    assert r.returncode == 0, r.stderr
    r = _run(["dvc", "repro"], clone)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "config error: ann.a: must be in [1, 10] (eq. 1), got 20.0" in out, out[-3000:]
    assert "Running stage 'check_config'" in out and "Running stage 'qlearn'" not in out, out[-3000:]
    assert "Traceback" not in out


@pytest.mark.slow
def test_two_job_joblib_sweep_and_sweep_report(tmp_path):
    sweep_dir = tmp_path / "multirun"
    r = _run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "experiment=debug", "ann.a=1,4",
              f"hydra.sweep.dir={sweep_dir}"], ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "Launching 2 jobs locally" in r.stdout + r.stderr or "Joblib" in r.stdout + r.stderr
    metrics = sorted(sweep_dir.glob("*/reports/metrics/evaluate.json"))
    assert len(metrics) == 2
    hidden = sorted(json.loads(p.read_text())["seeds"]["0"]["hidden_size"]
                    for p in sweep_dir.glob("*/reports/metrics/train_ann.json"))
    assert hidden == [5, 8]
    r = _run([sys.executable, "-m", "qann_pipeline.cli", "sweep-report", str(sweep_dir)], ROOT)
    assert r.returncode == 0, r.stderr
    table = pd.read_csv(sweep_dir / "sweep.csv")
    assert sorted(table["ann.a"]) == [1, 4] and "q_ann_retrained.success_rate" in table
    assert (sweep_dir / "sweep.md").is_file() and (sweep_dir / "figures" / "sweep_ann.a.png").is_file()
