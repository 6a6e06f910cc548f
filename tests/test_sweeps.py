"""Sweeps and studies (sweeps/): the study group and its points, the stage cache, a job's summary
and intervals over its training seeds, sweep and study pages (sweep_report), sweep-best, Optuna
tuning, a 2-job joblib sweep, and failures that stay with their job."""

import contextlib
import io
import json
import math
import shutil
import subprocess
import sys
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
from shell import run as shell

ROOT = Path(__file__).resolve().parents[1]



POINT_STUDIES = ("quantization", "reward", "rates")



def _cfg(overrides):
    return yaml.safe_load(compose_params(ROOT / "conf", overrides))



def _points(study):
    return sorted(f.stem for f in (ROOT / "conf" / "point" / study).glob("*.yaml"))



@pytest.mark.slow
@pytest.mark.parametrize("study", POINT_STUDIES)
def test_every_point_of_a_study_composes_validates_and_changes_something(study):
    base = _cfg([f"study={study}", f"+point/{study}=base"])
    assert base["evaluate"]["split"] == "validation" and base["seeds"] == [0, 1, 2]
    assert base["sweep"]["name"] == study and base["sweep"]["cache"]
    load_config(base)
    for point in _points(study):
        cfg = _cfg([f"study={study}", f"+point/{study}={point}"])
        load_config(cfg)  # every point is a valid config
        if point != "base":
            changed = [k for k in ("quantization", "reward", "qlearning", "ann", "retrain") if cfg[k] != base[k]]
            assert changed, f"point {study}/{point} changes nothing"



@pytest.mark.slow
def test_the_study_files_sweep_their_points_on_the_validation_worlds():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        for study in POINT_STUDIES:
            c = compose("config", overrides=[f"study={study}"], return_hydra_config=True)
            assert dict(c.hydra.sweeper.params) == {f"+point/{study}": "glob(*)"}
            assert c.hydra.sweep.dir == f"multirun/studies/{study}"
        assert len(_points("rates")) == 24  # the 24-job study of the scale target
        c = compose("config", overrides=["study=hidden"], return_hydra_config=True)
        assert set(c.hydra.sweeper.params) == {"ann.a", "+point/trainer"}
        modern = compose("config", overrides=["study=hidden", "+point/trainer=modern"])
        assert modern.ann.trainer == "modern" and modern.ann.lr_hidden == 0.01  # Adam's rate, not eq. (6)'s
        for study, objective in (("tune_qann", "q_ann_retrained.spl"), ("tune_dqn", "dqn.spl")):
            c = compose("config", overrides=[f"study={study}"], return_hydra_config=True)
            assert c.hydra.sweeper._target_.endswith("OptunaSweeper") and c.hydra.sweeper.direction == "maximize"
            assert c.sweep.objective == objective and c.evaluate.split == "validation"
        trials = {s: compose("config", overrides=[f"study={s}"], return_hydra_config=True).hydra.sweeper.n_trials
                  for s in ("tune_qann", "tune_dqn")}
        assert trials["tune_qann"] == trials["tune_dqn"]  # equal budgets



def test_a_bad_objective_is_named():
    with pytest.raises(ConfigError, match=r"sweep\.objective: must be <method>\.<metric>"):
        load_config(_cfg(["sweep.objective=q_ann.speed"]))
    with pytest.raises(ConfigError, match=r"sweep\.objective: 'dqn\.spl' names dqn, which is not in evaluate\.methods"):
        load_config(_cfg(["study=qann", "sweep.objective=dqn.spl"]))



def _run(cfg, root, cache=None):
    import contextlib
    import io

    from qann_pipeline.sweeps.sweep import run_pipeline

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        summary = run_pipeline(cfg, root, cache=cache)
    return summary, out.getvalue()



def _tree(root: Path, rel: str) -> dict[str, bytes]:
    base = root / rel
    return {str(f.relative_to(base)): f.read_bytes() for f in sorted(base.rglob("*")) if f.is_file()}



@pytest.mark.slow
def test_the_stage_cache_copies_shared_stages_and_a_rerun_skips_a_finished_job(tmp_path):
    """Two points of a study that differ in the network only: the second copies the worlds, the
    Q-table and the export from the cache and gets what an uncached run gets; the first, run again
    in its folder, is recognised as finished; a changed Q-learning key misses the cache."""
    study = ["experiment=debug", "study=qann", "seeds=[0]", "jobs=1"]
    cache = tmp_path / "cache"
    first, out1 = _run(_cfg([*study, "ann.a=1"]), tmp_path / "a1", cache)
    assert "qlearn ..." in out1 and "stage cache" not in out1
    second, out2 = _run(_cfg([*study, "ann.a=6"]), tmp_path / "a6", cache)
    for stage in ("generate_worlds", "qlearn", "export_qtable"):
        assert f"{stage}: the same inputs ran before, outputs copied from the stage cache" in out2
    assert "train_ann ..." in out2 and "evaluate ..." in out2  # what the network changes runs
    timings = json.loads((tmp_path / "a6" / "timings.json").read_text())
    assert "cached" in timings["qlearn"] and isinstance(timings["train_ann"], float)
    plain, _ = _run(_cfg([*study, "ann.a=6"]), tmp_path / "plain")
    assert second == plain  # the copied stages give the job the same figures
    for rel in ("data", "reports/metrics", "reports/plots", "reports/eval"):  # every output but the wall times
        got, want = _tree(tmp_path / "a6", rel), _tree(tmp_path / "plain", rel)
        assert got.keys() == want.keys() and got == want, rel
    assert (tmp_path / "a6" / "reports/plots/qlearn_curve.csv").is_file()  # a copied stage's curves come along
    assert second["ann.hidden_size"] == 10 and first["ann.hidden_size"] == 5
    again, out3 = _run(_cfg([*study, "ann.a=1"]), tmp_path / "a1", cache)
    assert "finished before (same config and source): skipped" in out3 and again == first
    other, out4 = _run(_cfg([*study, "ann.a=1", "qlearning.gamma=0.8"]), tmp_path / "a1", cache)
    assert "finished before" not in out4 and "qlearn ..." in out4  # another config: it runs
    assert "generate_worlds: the same inputs ran before" in out4  # the worlds do not read gamma



@pytest.mark.slow
def test_stage_keys_follow_dvc_yaml_params_and_upstream():
    from qann_pipeline.sweeps.stagecache import stage_keys

    stages = ("generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "evaluate")
    base = stage_keys(_cfg(["experiment=debug"]), stages)
    net = stage_keys(_cfg(["experiment=debug", "ann.a=6"]), stages)
    gamma = stage_keys(_cfg(["experiment=debug", "qlearning.gamma=0.8"]), stages)
    same = [s for s in stages if base[s] == net[s]]
    assert same == ["generate_worlds", "qlearn", "export_qtable"]  # train_ann reads ann, and after it all
    assert base["generate_worlds"] == gamma["generate_worlds"]
    assert all(base[s] != gamma[s] for s in stages[1:])  # qlearn reads gamma; the rest read its outputs
    assert stage_keys(_cfg(["experiment=debug", "jobs=1", "sweep.cache=/x"]), stages) == base
    assert stage_keys(_cfg(["experiment=debug", "ann.a=4"]), stages) == base  # Optuna's int 4 is conf/'s 4.0



def test_the_methods_stage_map_agrees_with_dvc_yaml():
    """METHOD_STAGES (what a DQN-only study skips) is closed under dvc.yaml's deps."""
    from qann_pipeline.sweeps.stagecache import resolve, stage_specs
    from qann_pipeline.sweeps.sweep import METHOD_STAGES

    specs = stage_specs()
    paths = _cfg([])["paths"]
    outs = {s: {resolve(o, paths).rstrip("/") for o in v["outs"]} for s, v in specs.items()}
    for method, stages in METHOD_STAGES.items():
        for stage in stages:
            deps = {resolve(d, paths).rstrip("/") for d in specs[stage]["deps"]}
            upstream = {s for s, o in outs.items() if o & deps and s != "generate_worlds"}
            assert upstream <= set(stages), f"{method}: {stage} reads {upstream - set(stages)}"



def test_sweep_best_writes_a_config_that_composes(tmp_path):
    from hydra import compose, initialize_config_dir

    from qann_pipeline.sweeps.sweep_report import write_point

    conf = tmp_path / "conf"

    shutil.copytree(ROOT / "conf", conf)
    write_point(["ann.a=3", "retrain.lr=0.002", "+point/reward=w9_0", "+point/net=128x128"],
                conf / "tuned" / "probe.yaml", "a probe")
    with initialize_config_dir(config_dir=str(conf), version_base=None):
        c = compose("config", overrides=["+tuned=probe"])
    assert c.ann.a == 3 and c.retrain.lr == 0.002 and list(c.reward.w)[9] == 0.0
    assert list(c.dqn.hyperparams.policy_kwargs.net_arch) == [128, 128]
    load_config(yaml.safe_load(compose_params(conf, ["+tuned=probe"])))



@pytest.mark.slow
def test_the_page_of_a_point_study_has_its_dimensions_and_best_point(tmp_path):
    """Fake jobs of a reward study: the dimensions come from the resolved configs (the sonar
    weights' scale as one dimension reward.w.0-7), the best point is the highest SPL."""
    from qann_pipeline.sweeps.sweep import job_summary
    from qann_pipeline.sweeps.sweep_report import sweep_report

    sweep = tmp_path / "multirun"
    points = {"base": 0.5, "sonar_scale_0": 0.3, "sonar_scale_2": 0.7, "w9_0": 0.4}
    for k, (point, success) in enumerate(points.items()):
        cfg = _cfg(["study=reward", f"+point/reward={point}"])
        job = sweep / str(k)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra/overrides.yaml").write_text(yaml.safe_dump([f"+point/reward={point}", "study=reward"]))
        (job / ".hydra/config.yaml").write_text(yaml.safe_dump(cfg))
        (job / "summary.json").write_text(json.dumps(job_summary(_metrics([0.6] * 3, [success - 0.05, success, success + 0.05]))))
    res = sweep_report(sweep, tmp_path / "page")
    assert res["objective"] == "q_ann_retrained.spl" and res["best"]["point/reward"] == "sonar_scale_2"
    dims = res["dimensions"]
    assert set(dims) == {"reward.w.0-7", "reward.w.9"}
    assert dims["reward.w.0-7"]["rows"] == {"sonar_scale_0": 0.0, "sonar_scale_2": -0.04}
    assert dims["reward.w.0-7"]["base"] == -0.02
    md = (tmp_path / "page" / "sweep.md").read_text()
    assert "**Best point** by `q_ann_retrained.spl`" in md and "sonar_scale_2 **(best)**" in md
    for f in ("dim_reward.w.0-7.png", "dim_reward.w.9.png"):
        assert (tmp_path / "page" / "figures" / f).read_bytes()[:4] == b"\x89PNG" and f"](figures/{f})" in md



@pytest.mark.slow
def test_an_optuna_study_on_the_debug_budgets(tmp_path):
    """`hydra/sweeper=optuna` as tune_qann sets it: two trials, each a job that returns the
    validation SPL; Optuna's optimization_results.yaml names the best, sweep-best turns it into a
    config, sweep-report makes the page."""
    import sys

    sweep = tmp_path / "tune"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "study=tune_qann", "experiment=debug",
                        "seeds=[0]", "hydra.sweeper.n_trials=2", f"hydra.sweep.dir={sweep}",
                        f"sweep.cache={tmp_path / 'cache'}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    assert set(res["best_params"]) == {"ann.a", "ann.lr_hidden", "ann.lr_kohonen", "retrain.lr", "retrain.epsilon",
                                       "+point/reward", "reward.time_cost", "reward.collision", "reward.goal"}
    spl = [json.loads((sweep / j / "summary.json").read_text())["q_ann_retrained.spl"] for j in ("0", "1")]
    assert res["best_value"] == pytest.approx(max(spl))
    # the warm start: trial 0 runs the defaults, the composed config's own values
    first = yaml.safe_load((sweep / "0" / ".hydra" / "config.yaml").read_text())
    plain = _cfg(["experiment=debug", "study=qann"])
    for section in ("ann", "retrain", "reward"):
        assert first[section] == plain[section], section
    out = tmp_path / "best.yaml"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep-best", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert text.startswith("# @package _global_") and "/point/reward:" in text and "ann:" in text
    from qann_pipeline.sweeps.sweep_report import sweep_report

    page = sweep_report(sweep, tmp_path / "page")
    assert page["jobs"] == 2 and page["objective"] == "q_ann_retrained.spl"



@pytest.mark.slow
def test_a_bad_job_fails_alone_with_one_line(tmp_path):
    """`qann sweep -m experiment=debug ann.a=20,4`: job 0 stops at the config check with one line
    naming the key (no traceback), job 1 completes, the sweep exits 1 and names the failure, and
    sweep-report says which job failed."""
    import sys

    sweep = tmp_path / "bad"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "experiment=debug", "ann.a=20,4",
                        f"hydra.sweep.dir={sweep}"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=600)
    out = r.stdout  # stderr merged in: the lines in the order they came
    assert r.returncode == 1, out[-3000:]
    assert f"[{sweep}/0] error: ann.a: must be in [1, 10] (eq. 1), got 20.0" in out
    # the launching process checks every job before any starts: the bad job's line comes first
    early = "[job #0: experiment=debug ann.a=20] error: ann.a: must be in [1, 10] (eq. 1), got 20.0"
    assert early in out and out.index(early) < out.index("Launching jobs")
    assert "[job #1" not in out
    assert "Traceback" not in out and "1 job(s) failed" in out
    assert json.loads((sweep / "0" / "failed.json").read_text())["error"].startswith("ann.a: must be in [1, 10]")
    assert not (sweep / "0" / "data").exists()  # nothing ran for the bad job
    assert json.loads((sweep / "1" / "summary.json").read_text())["ann.hidden_size"] == 8
    from qann_pipeline.sweeps.sweep_report import sweep_report

    md = sweep_report(sweep, tmp_path / "page")["markdown"]
    assert "1 job(s) failed and are not in the table: 0 (experiment=debug ann.a=20): ann.a: must be in [1, 10]" in md



def test_the_tuned_study_runs_both_tuned_configs_on_fresh_seeds_and_the_test_worlds():
    default = _cfg(["study=tuned", "+point/tuned=default"])
    tuned = _cfg(["study=tuned", "+point/tuned=tuned"])
    for cfg in (default, tuned):
        load_config(cfg)
        assert cfg["evaluate"]["split"] == "test" and cfg["seeds"] == [5, 6, 7, 8, 9]
        assert {"q_only", "q_ann_retrained", "dqn"} <= set(cfg["evaluate"]["methods"])
    plain = _cfg([])
    assert {k: default[k] for k in ("ann", "retrain", "reward", "dqn", "qlearning")} == {
        k: plain[k] for k in ("ann", "retrain", "reward", "dqn", "qlearning")}  # the defaults, as dvc repro runs them
    for name in ("qann", "dqn"):  # both tuned points applied, as sweep-best wrote them
        text = (ROOT / "conf" / "tuned" / f"{name}.yaml").read_text()
        assert "written by `qann sweep-best`" in text  # not typed by hand
        values = {k: v for k, v in (yaml.safe_load(text) or {}).items() if k != "defaults"}
        for section, keys in values.items():
            for key, value in keys.items():
                if isinstance(value, dict):
                    assert all(tuned[section][key][k] == v for k, v in value.items()), (section, key)
                else:
                    assert tuned[section][key] == value, (section, key)
    assert tuned["dqn"] != default["dqn"]  # tune_dqn found a better point than the defaults



def test_the_warm_start_must_be_the_defaults():
    """sweep.warm_start names each tuned key's default: a value that is not the config's own is
    refused (the first trial would not be the defaults), as is a key the study does not tune."""
    from hydra import compose, initialize_config_dir

    from qann_pipeline.sweeps.tuning import warm_start_params

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        for study in ("tune_qann", "tune_dqn"):
            c = compose("config", overrides=[f"study={study}"], return_hydra_config=True)
            ws = warm_start_params(c)
            assert set(ws) == set(c.hydra.sweeper.params)  # every tuned key starts at its default
        c = compose("config", overrides=["study=tune_qann", "ann.lr_hidden=3.0"], return_hydra_config=True)
        with pytest.raises(ConfigError, match=r"sweep\.warm_start\.ann\.lr_hidden: 1\.0 is not the config's own value 3\.0"):
            warm_start_params(c)
        c = compose("config", overrides=["study=tune_dqn", "experiment=debug"], return_hydra_config=True)
        with pytest.raises(ConfigError, match=r"dqn\.total_timesteps: 50000 is not the config's own value 600"):
            warm_start_params(c)



def test_every_study_the_report_lists_has_its_committed_page_and_file():
    from qann_pipeline.reporting.report import STUDIES

    for name, _ in STUDIES:
        assert (ROOT / "reports" / "studies" / name / "sweep.md").is_file(), name
        assert (ROOT / "reports" / "studies" / name / "README.md").is_file(), name
        assert (ROOT / "conf" / "study" / f"{name}.yaml").is_file(), name
    from qann_pipeline.reporting.report import PAGES

    for name, _ in PAGES:
        assert (ROOT / "reports" / "studies" / name / "README.md").is_file(), name
    md = (ROOT / "reports" / "report.md").read_text()
    assert "## Studies" in md and all(f"(studies/{name}/)" in md for name, _ in STUDIES + PAGES)



@pytest.mark.slow
def test_a_point_study_runs_with_its_file_and_makes_its_page(tmp_path):
    """The quantization study's own file on the debug budgets, two of its points: the glob of
    points becomes jobs, the page draws the changed dimension with the defaults ringed."""
    import sys

    from qann_pipeline.sweeps.sweep_report import sweep_report

    sweep = tmp_path / "quantization"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "study=quantization", "experiment=debug",
                        "seeds=[0]", "+point/quantization=base,sonar_edge_1.0", f"hydra.sweep.dir={sweep}",
                        f"sweep.cache={tmp_path / 'cache'}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "qlearn: the same inputs ran before" not in r.stdout + r.stderr  # the sonar edge changes the table
    edges = sorted(yaml.safe_load((sweep / j / ".hydra/config.yaml").read_text())["quantization"]["sonar_edges"][0]
                   for j in ("0", "1"))
    assert edges == [0.75, 1.0]
    res = sweep_report(sweep, tmp_path / "page")
    assert res["dimensions"] == {"quantization.sonar_edges.0": {
        "key": "quantization.sonar_edges.0", "rows": {"sonar_edge_1.0": 1.0}, "base": 0.75, "pure": True}}
    assert (tmp_path / "page" / "figures" / "dim_quantization.sonar_edges.0.png").is_file()



def test_a_failed_trial_does_not_end_a_tuning_study():
    """The sweeper's double tell of a NaN trial (hydra-optuna-sweeper 1.3 with Optuna 2.10) is
    absorbed: the trial ends FAIL, the study goes on."""
    import math

    import optuna

    from qann_pipeline.sweeps.tuning import tolerate_failed_trials

    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.RandomSampler(seed=0))
    raw = optuna.create_study(direction="maximize")
    t = raw.ask()
    with pytest.raises(ValueError):  # the plugin's first tell of a NaN: Optuna marks it FAIL and raises
        raw.tell(t, [math.nan])
    with pytest.raises(ValueError, match="Values were told"):  # its second tell: what ended the sweep
        raw.tell(t, state=optuna.trial.TrialState.FAIL, values=[math.nan])
    tolerate_failed_trials(study)
    t = study.ask()
    with pytest.raises(ValueError):
        study.tell(t, [math.nan])
    study.tell(t, state=optuna.trial.TrialState.FAIL, values=[math.nan])  # absorbed
    t2 = study.ask()
    study.tell(t2, [0.5])
    assert [s.state.name for s in study.trials] == ["FAIL", "COMPLETE"] and study.best_value == 0.5



def test_sweep_best_names_the_folder_without_this_machines_path(tmp_path, monkeypatch):
    """The point file is committed (conf/tuned/): its comment names the multirun folder relative to
    where `qann sweep-best` ran, never as an absolute path of this machine; a folder outside the
    working folder stays as given."""
    from qann_pipeline.cli import _shown

    monkeypatch.chdir(tmp_path)
    (tmp_path / "multirun" / "studies" / "x").mkdir(parents=True)
    assert _shown(tmp_path / "multirun" / "studies" / "x") == "multirun/studies/x"
    assert _shown("multirun/studies/x") == "multirun/studies/x"
    assert _shown("/elsewhere/studies/x") == "/elsewhere/studies/x"
    for f in (ROOT / "conf" / "tuned").glob("*.yaml"):
        assert str(ROOT) not in f.read_text() and "/work/" not in f.read_text(), f



STUDY = ["experiment=debug", "study=qann", "variant=base"]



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






@pytest.mark.slow
def test_two_job_joblib_sweep_and_sweep_report(tmp_path):
    sweep_dir = tmp_path / "multirun"
    r = shell([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "experiment=debug", "ann.a=1,4",
              f"hydra.sweep.dir={sweep_dir}"], ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "Launching 2 jobs locally" in r.stdout + r.stderr or "Joblib" in r.stdout + r.stderr
    metrics = sorted(sweep_dir.glob("*/reports/metrics/evaluate.json"))
    assert len(metrics) == 2
    hidden = sorted(json.loads(p.read_text())["seeds"]["0"]["hidden_size"]
                    for p in sweep_dir.glob("*/reports/metrics/train_ann.json"))
    assert hidden == [5, 8]
    r = shell([sys.executable, "-m", "qann_pipeline.cli", "sweep-report", str(sweep_dir)], ROOT)
    assert r.returncode == 0, r.stderr
    table = pd.read_csv(sweep_dir / "sweep.csv")
    assert sorted(table["ann.a"]) == [1, 4] and "q_ann_retrained.success_rate" in table
    assert (sweep_dir / "sweep.md").is_file() and (sweep_dir / "figures" / "sweep_ann.a.png").is_file()
