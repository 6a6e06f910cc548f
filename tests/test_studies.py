"""The named studies of conf/study/ (issue 12): every point composes and validates, the sweeper
settings are as documented, the stage cache reuses what points share, a study run again skips
what finished, and sweep-report makes a study's page."""

import json
from pathlib import Path

import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError
from qann_pipeline.pipeline.settings import load_config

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
    import shutil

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
    from test_study import _metrics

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
    import subprocess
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
    import subprocess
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
    import subprocess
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
