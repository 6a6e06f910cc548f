"""Every ``qann`` subcommand once, at toy scale, on the debug config (issue 23: `qann bench qlearn`
once raised a TypeError and no test ran it). Each case checks the exit status and what the command
should have produced (a file with the expected content, a line of output), not only that it did not
crash; :func:`test_every_subcommand_has_a_smoke_case` fails when a new subcommand has no case here.

The world, bench, evaluate and params commands run in-process on their smallest sizes. The commands
that read a finished pipeline run (sweep-report, sweep-best, power, replication, cache) share one
two-job debug sweep (:func:`sweep`), which is slow, and so are they."""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from qann_pipeline.cli import build_parser, compose_params
from qann_pipeline.cli import main as qann

ROOT = Path(__file__).resolve().parents[1]
OFFICE_WORLD = ROOT / "examples" / "worlds" / "office.json"  # 4 obstacles, 2 tasks
OFFICE_MAP = ROOT / "examples" / "maps" / "office.yaml"
PNG = b"\x89PNG"

# the leaf commands the cases below run (`qann world generate` is "world generate")
COVERED = {
    "world generate", "world validate", "world import", "world render",
    "bench env", "bench qlearn", "bench ann", "bench rollouts", "bench replay", "bench planner",
    "evaluate", "params",
    "sweep", "sweep-report", "sweep-best", "power", "replication", "cache verify", "cache prune",
}


def _leaves(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()) -> set[str]:
    """The full names of the parser's leaf commands ("world generate", "evaluate", ...)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return {" ".join(prefix)}
    return {leaf for a in subs for name, p in a.choices.items() for leaf in _leaves(p, (*prefix, name))}


def test_every_subcommand_has_a_smoke_case():
    assert _leaves(build_parser()) == COVERED


@pytest.fixture(scope="module")
def debug_params(tmp_path_factory) -> Path:
    """params.yaml of the debug experiment, in a folder of its own (loaded once here: a config error
    fails in this setup, and the learners' modules it imports are not charged to the first case)."""
    from qann_pipeline.core.config import load_params
    from qann_pipeline.pipeline.settings import load_config

    path = tmp_path_factory.mktemp("params") / "params.yaml"
    path.write_text(compose_params(ROOT / "conf", ["experiment=debug"]), encoding="utf-8")
    assert load_config(load_params(path)).worlds.train.n_worlds == 2
    return path


@pytest.fixture
def run(tmp_path, monkeypatch, capsys, debug_params):
    """``run("world", "generate", ...)``: ``qann ...`` in-process in ``tmp_path``; its exit status,
    stdout and stderr (after :func:`debug_params`, whose imports no case's duration then carries)."""
    monkeypatch.chdir(tmp_path)

    def go(*args):
        capsys.readouterr()
        rc = qann([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err
    return go


# -- world ------------------------------------------------------------------------------------------

def test_world_generate_writes_a_world_with_the_asked_tasks(run, tmp_path, debug_params):
    rc, out, err = run("world", "generate", "--seed", 3, "--goals", 2, "--starts-per-goal", 1,
                       "--out", "w.json", "--params", debug_params)
    assert rc == 0, err
    world = json.loads((tmp_path / "w.json").read_text())
    assert world["schema"] == "qann-world/1" and len(world["tasks"]) == 2 and world["obstacles"]
    assert out.strip() == f"w.json: {len(world['obstacles'])} obstacles, 2 tasks (seed 3)"


def test_world_validate_says_ok_per_file(run, debug_params):
    rc, out, err = run("world", "validate", OFFICE_WORLD, "--params", debug_params)
    assert rc == 0, err
    assert out.strip() == f"{OFFICE_WORLD}: ok (4 obstacles, 2 tasks)"
    assert "1 of 1 world files valid (robot radius 0.25 m)" in err


def test_world_import_samples_the_asked_tasks(run, tmp_path, debug_params):
    rc, out, err = run("world", "import", OFFICE_MAP, "--out", "office.json", "--tasks", 2, "--seed", 0,
                       "--params", debug_params)
    assert rc == 0, err
    world = json.loads((tmp_path / "office.json").read_text())
    assert world["schema"] == "qann-world/1" and len(world["tasks"]) == 2 and world["obstacles"]
    assert out.startswith("office.json: ") and "2 tasks (seed 0); valid for robot radius 0.25 m" in out


def test_world_render_writes_a_png(run, tmp_path, debug_params):
    rc, out, err = run("world", "render", OFFICE_WORLD, "--out", "office.png", "--params", debug_params)
    assert rc == 0, err
    assert (tmp_path / "office.png").read_bytes()[:4] == PNG and out.strip() == "wrote office.png"


# -- bench: each on its smallest sizes -------------------------------------------------------------------

N, R = r"[\d,]+", r"[\d.]+"  # a count with thousands commas; a decimal
BENCH = [
    pytest.param(["env", "--steps", "1", "--repeats", "1"],
                 [r"^world: default generator, seed 0, \d+ obstacles; 1 steps x 1 repeats",
                  rf"^env, exact cone \(unwrapped\)\s+:\s+{N} steps/s$", rf"^raw pymunk reference\s+:\s+{N} steps/s",
                  rf"^ratio env / reference\s+: {R}"], id="env"),
    pytest.param(["qlearn", "--episodes", "1", "--repeats", "1"],
                 [r"^Q-learning \[paper\] on a default world with \d+ starts: 1 episodes, \d+ steps x 1 repeats",
                  rf"^learning \(eq\. 2 updates\)\s+:\s+{N} steps/s$", rf"^env alone \(random actions\):\s+{N} steps/s$",
                  rf"^ratio learning / env\s+: {R}$"], id="qlearn"),
    pytest.param(["ann", "--steps", "1", "--repeats", "1"],
                 [r"^Q-ANN 10-8-5 inference, 1 observations x 1 repeats", rf"^controller \(numpy\)\s+:\s+{R} us/step$",
                  rf"^torch forward\s+:\s+{R} us/step$", rf"^controller / env\s+:\s+{R}$"], id="ann"),
    pytest.param(["rollouts", "--slots", "1", "--worlds", "1:10", "--max-steps", "1", "--episodes", "1",
                  "--repeats", "1"],
                 [r"\(episodes of at most 1 steps, at least 1 per figure, median of 1\)",
                  *(rf"^{c}\s+1 obstacles, 10 m\s+{N}\s+{N}$"
                    for c in ("q_only", "q_ann", "dqn", "straight_to_goal", "bug2", "random")),
                  rf"^  1 obstacles, 10 m\s+: engine\s+{N} robot-steps/s\s+env\s+{N} steps/s$"],
                 id="rollouts", marks=pytest.mark.slow),  # 5-14 s on 2 busy cores
    pytest.param(["replay", "--tables", "1", "--repeats", "1", "--max-steps", "1"],
                 [r"\(at most 1 steps\)",  # the same episodes with the replay on and off: True
                  *(rf"^{c}\s+100\s+\d+\s+{R}s\s+{R}s\s+{R}x\s+{R}%\s+True$" for c in ("random table 0", "straight_to_goal"))],
                 id="replay"),
    pytest.param(["planner", "--sizes", "1", "--repeats", "1"],
                 [r"^\| obstacles \| vertices \| tasks reachable \|", rf"^\| 1 \| \d+ \| \d+/\d+ \| {R} \|"],
                 id="planner"),  # a fresh interpreter per size: 2-6 s with the load
]


@pytest.mark.parametrize(("args", "patterns"), BENCH)
def test_bench_prints_its_table(run, args, patterns):
    rc, out, err = run("bench", *args)
    assert rc == 0, err
    for pattern in patterns:
        assert re.search(pattern, out, re.MULTILINE), (pattern, out)


# -- evaluate and params ----------------------------------------------------------------------------

def test_evaluate_writes_episodes_and_summary(run, tmp_path, debug_params):
    rc, out, err = run("evaluate", "--worlds", OFFICE_WORLD, "--methods", "straight_to_goal,random",
                       "--perturb", "noise=0.05", "--out", "ev", "--params", debug_params, "-q")
    assert rc == 0, err
    ep = pd.read_csv(tmp_path / "ev" / "episodes.csv")
    assert set(ep["method"]) == {"straight_to_goal", "random"} and set(ep["world"]) == {"office"}
    summary = json.loads((tmp_path / "ev" / "evaluate.json").read_text())
    assert set(summary["methods"]) == {"straight_to_goal", "random"} and summary["worlds"] == 1
    assert (tmp_path / "ev" / "robustness.csv").is_file() and (tmp_path / "ev" / "trajectories.csv").is_file()
    assert out.splitlines()[0].startswith("straight_to_goal   success ")
    assert "under noise=0.05: straight_to_goal " in out and "(1 worlds, 0 skipped)" in out


def test_params_writes_then_checks_the_composition(run, tmp_path, debug_params):
    conf = ROOT / "conf"
    rc, out, err = run("params", "experiment=debug", "--config-dir", conf, "--out", "p.yaml")
    assert rc == 0, err
    assert (tmp_path / "p.yaml").read_text(encoding="utf-8") == debug_params.read_text(encoding="utf-8")
    assert out.strip() == f"wrote p.yaml from {conf}/"
    rc, out, err = run("params", "experiment=debug", "--config-dir", conf, "--out", "p.yaml", "--check")
    assert rc == 0 and out.strip() == "p.yaml is up to date", err


# -- a finished debug sweep and the commands that read one ------------------------------------------------

SEED_SETS = ([0, 1], [2, 3])  # two jobs on disjoint seed sets: a replication; two seeds each: a power analysis


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """``qann sweep -m experiment=debug`` as two jobs (seeds 0-1 and 2-3) with a stage cache, judged as
    a pilot is (the three methods of the power analysis on the validation worlds, so the report and
    DQN are skipped): the sweep folder, the cache and the sweep's output."""
    tmp = tmp_path_factory.mktemp("sweep")
    sweep_dir, cache = tmp / "multirun", tmp / "cache"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "experiment=debug",
                        "seeds=" + ",".join(str(s).replace(" ", "") for s in SEED_SETS),
                        "evaluate.split=validation", "evaluate.methods=[q_only,q_ann_retrained,ann_only]",
                        "evaluate.perturbations=[]", "evaluate.trajectory_worlds=0", "evaluate.families=[]",
                        f"sweep.cache={cache}", f"hydra.sweep.dir={sweep_dir}"],
                       cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return sweep_dir, cache, r.stdout + r.stderr


@pytest.mark.slow
def test_sweep_runs_every_job_to_its_summary(sweep):
    sweep_dir, cache, log = sweep
    for job, seeds in zip("01", SEED_SETS):
        assert f"[{sweep_dir / job}] done: q_ann_retrained.spl " in log
        summary = json.loads((sweep_dir / job / "summary.json").read_text())
        assert summary["seeds"] == len(seeds) and summary["evaluate.split"] == "validation"
        ev = json.loads((sweep_dir / job / "reports" / "metrics" / "evaluate.json").read_text())
        assert ev["seeds"] == seeds and set(ev["methods"]) == {"q_only", "q_ann_retrained", "ann_only"}
    assert "train_dqn skipped: dqn is not in evaluate.methods" in log
    assert (cache / ".qann-stage-cache").is_file() and (cache / "qlearn").is_dir()


@pytest.mark.slow
def test_sweep_report_writes_the_table_and_page(run, sweep, tmp_path):
    sweep_dir, _, _ = sweep
    rc, out, err = run("sweep-report", sweep_dir, "--out", "page", "--sort", "q_only.success_rate")
    assert rc == 0, err
    table = pd.read_csv(tmp_path / "page" / "sweep.csv")
    assert len(table) == 2 and sorted(table["job"].astype(str)) == ["0", "1"]
    assert "q_ann_retrained.spl" in table and (tmp_path / "page" / "sweep_summary.csv").is_file()
    md = (tmp_path / "page" / "sweep.md").read_text()
    assert md.startswith(f"# Sweep {sweep_dir}") and "**Best point** by `q_ann_retrained.spl`" in md
    assert out.startswith("2 jobs, swept ") and "wrote page/sweep.csv, sweep_summary.csv, sweep.md" in out


@pytest.mark.slow
def test_sweep_best_writes_the_best_point_as_a_config(run, sweep, tmp_path):
    sweep_dir, _, _ = sweep
    rc, out, err = run("sweep-best", sweep_dir, "--out", "best.yaml")
    assert rc == 0, err
    text = (tmp_path / "best.yaml").read_text()
    assert text.startswith("# @package _global_") and "written by `qann sweep-best`" in text
    point = yaml.safe_load(text)
    assert point["seeds"] in SEED_SETS and point["evaluate"]["split"] == "validation"
    assert out.startswith(f"{sweep_dir}: best q_ann_retrained.spl ") and out.strip().endswith("wrote best.yaml")


@pytest.mark.slow
def test_power_sizes_the_figures_from_a_job(run, sweep, tmp_path):
    sweep_dir, _, _ = sweep
    rc, out, err = run("power", sweep_dir / "0", "--test-worlds", 10, "--out", "power", "--conf", "power.yaml")
    assert rc == 0, err
    pilot = json.loads((tmp_path / "power" / "pilot.json").read_text())
    conf = yaml.safe_load((tmp_path / "power.yaml").read_text())
    assert conf["pilot"]["seeds"] == SEED_SETS[0] and conf["pilot"]["split"] == "validation"
    assert "C1_success_vs_q_only" in conf["figures"] and set(conf["figures"]) <= set(pilot["figures"])
    page = (tmp_path / "power" / "README.md").read_text()
    assert out == page + "\n" and page.startswith("# Power analysis") and "| C1_success_vs_q_only (primary) |" in page


@pytest.mark.slow
def test_replication_sets_the_two_jobs_side_by_side(run, sweep, tmp_path):
    sweep_dir, _, _ = sweep
    rc, out, err = run("replication", sweep_dir / "0", sweep_dir / "1", "--out", "rep")
    assert rc == 0, err
    verdicts = json.loads((tmp_path / "rep" / "verdicts.json").read_text())
    assert verdicts["a"]["seeds"] == SEED_SETS[0] and verdicts["b"]["seeds"] == SEED_SETS[1]
    assert {r["claim"] for r in verdicts["rows"]} == {"C1", "C2", "C3"}
    assert f"Seeds A: {SEED_SETS[0]}; seeds B: {SEED_SETS[1]}" in out
    assert "contradictions in 3 claim verdicts" in (tmp_path / "rep" / "README.md").read_text()


@pytest.mark.slow
def test_cache_verify_finds_every_entry_intact(run, sweep):
    _, cache, _ = sweep
    rc, out, err = run("cache", "verify", cache)
    assert rc == 0, err
    stages = {"generate_worlds", "qlearn", "export_qtable", "train_ann", "retrain_ann", "ann_only", "evaluate"}
    assert stages <= {p.name for p in cache.iterdir()}
    n = sum(1 for s in stages for e in (cache / s).iterdir() if (e / "entry.json").is_file())
    assert out == "" and err.startswith(f"{n} entries, 0 bad (0 dropped), 0 unfinished")


@pytest.mark.slow
def test_cache_prune_removes_entries_beyond_the_size(run, sweep, tmp_path):
    _, cache, _ = sweep
    copy = tmp_path / "cache"
    shutil.copytree(cache, copy)  # the other cases read the sweep's own cache
    rc, out, err = run("cache", "prune", copy, "--unused-days", 1)  # all used just now: none removed
    assert rc == 0 and out == "" and err.startswith("0 entries removed (0.0 MB), "), err
    kept = int(err.split(", ")[1].split()[0])
    rc, out, err = run("cache", "prune", copy, "--max-size", 0)
    assert rc == 0, err
    assert len(out.splitlines()) == kept and all(line.startswith(f"removed {copy}/") for line in out.splitlines())
    assert err.startswith(f"{kept} entries removed (") and err.rstrip().endswith(", 0 kept")
    assert (copy / ".qann-stage-cache").is_file()  # still a cache, now empty
