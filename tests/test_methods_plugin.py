"""Methods from outside the project (evaluation/methods.py): a factory named on the command line,
an installed package's entry point (examples/potential_field), and that every table carries them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.evaluation import methods
from qann_pipeline.learners.controllers import Controller, StraightToGoalController

ROOT = Path(__file__).resolve().parents[1]
OFFICE_WORLD = ROOT / "examples" / "worlds" / "office.json"


class _Forward(Controller):
    """Always forward: a user's controller in its simplest form (no batch form: run one at a time)."""

    name = "always_forward"

    def motion_action(self, obs) -> int:
        return 0


def always_forward(env_cfg, eval_cfg) -> Controller:
    return _Forward(env_cfg.goal_radius)


always_forward.name = "always_forward"
always_forward.label = "always forward (a test's plug-in)"


def careful(env_cfg, eval_cfg) -> Controller:
    return StraightToGoalController(env_cfg.goal_radius, near=0.8)


def not_a_controller(env_cfg, eval_cfg):
    return "forward"


@pytest.fixture
def params(tmp_path) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(compose_params(ROOT / "conf", ["experiment=debug"]), encoding="utf-8")
    return path


def _evaluate(tmp_path, params, spec, capsys):
    rc = qann(["evaluate", "--worlds", str(OFFICE_WORLD), "--methods", spec, "--out", str(tmp_path / "ev"),
               "--params", str(params), "-q"])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.slow
def test_a_factory_on_the_command_line_reaches_every_table(tmp_path, params, capsys, monkeypatch):
    """`qann evaluate --methods module:function,...`: the factory's controller runs beside the
    built-ins, once (seed -1, as a reference), and its figures carry intervals like theirs."""
    monkeypatch.setattr(methods, "_REGISTERED", {})
    rc, out, err = _evaluate(tmp_path, params, "straight_to_goal,test_methods_plugin:always_forward,"
                             "test_methods_plugin:careful", capsys)
    assert rc == 0, err
    ep = pd.read_csv(tmp_path / "ev" / "episodes.csv")
    assert set(ep["method"]) == {"straight_to_goal", "always_forward", "test_methods_plugin:careful"}
    assert set(ep.loc[ep["method"] == "always_forward", "seed"]) == {-1}
    summary = json.loads((tmp_path / "ev" / "evaluate.json").read_text())
    assert list(summary["methods"]) == ["straight_to_goal", "always_forward", "test_methods_plugin:careful"]
    for m in ("always_forward", "test_methods_plugin:careful"):
        assert summary["methods"][m]["success_rate"]["ci95"] is not None  # the same statistics
        assert f"{m} " in out  # the printed table
    figures = sorted(p.name for p in (tmp_path / "ev" / "figures").iterdir())
    assert "summary.png" in figures and any(f.startswith("trajectories_") for f in figures), figures
    assert methods.label("always_forward") == "always forward (a test's plug-in)"
    assert methods.color("always_forward") not in {m.color for m in methods.METHODS}


@pytest.mark.parametrize("spec,message", [
    ("no_such_module_xyz:make", "cannot import it"),
    ("test_methods_plugin:nothing_here", "cannot import it"),
    ("test_methods_plugin:", "a factory is named module:function"),
    ("test_methods_plugin:ROOT", "is not callable"),
])
def test_a_bad_factory_is_one_line(tmp_path, params, capsys, monkeypatch, spec, message):
    monkeypatch.setattr(methods, "_REGISTERED", {})
    rc, out, err = _evaluate(tmp_path, params, spec, capsys)
    assert rc == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "ev" / "evaluate.json").exists()


def test_a_factory_that_returns_no_controller_is_named(tmp_path, params, capsys, monkeypatch):
    monkeypatch.setattr(methods, "_REGISTERED", {})
    rc, out, err = _evaluate(tmp_path, params, "test_methods_plugin:not_a_controller", capsys)
    assert rc == 1 and "returned str, not a qann_pipeline.learners.controllers.Controller" in err
    assert not (tmp_path / "ev" / "evaluate.json").exists()


def test_a_config_names_no_code():
    """evaluate.methods in a config takes method names, never an import path."""
    from qann_pipeline.core.config import ConfigError, parse
    from qann_pipeline.evaluation.evaluation import EvaluateConfig

    with pytest.raises(ConfigError, match=r"evaluate\.methods: unknown method 'os:system'"):
        parse(EvaluateConfig, {"methods": ["q_only", "os:system"]}, "evaluate")


def test_a_users_method_is_paired_with_q_only_and_named_in_the_context_line(monkeypatch):
    """summarize pairs an outside method with Q-learning only by task (its one run against every
    seed), and the claims' context line names it beside the references."""
    import numpy as np
    import pandas as pd

    from qann_pipeline.evaluation.claims import context_lines
    from qann_pipeline.evaluation.evaluation import EvaluateConfig, summarize

    rng = np.random.default_rng(0)
    rows = []
    for method, seeds in (("q_only", (0, 1)), ("mine", (-1,)), ("bug2", (-1,))):
        for s in seeds:
            for w in range(4):
                for t in range(3):
                    ok = int(rng.random() < 0.6)
                    rows.append({"world": f"world_{w:03d}", "task": t, "method": method, "success": ok,
                                 "collision": 1 - ok, "timeout": 0, "steps": 50, "path_length": 8.0 + rng.random(),
                                 "optimal_length": 7.5, "unvisited_share": 0.1 if method == "q_only" else np.nan,
                                 "seed": s})
    ev = summarize(pd.DataFrame(rows), EvaluateConfig(bootstrap_samples=200))
    assert list(ev["methods"]) == ["q_only", "bug2", "mine"]
    pair = ev["paired"]["mine_vs_q_only"]
    assert pair["tasks"] == 24 and pair["n_seeds"] == 2  # its 12 tasks against each of the 2 seeds
    assert pair["success_rate_diff"]["ci95"][0] is not None
    line = context_lines(ev)[0]
    assert "Bug2, with no learning, reaches" in line and "; mine " in line


def test_the_tables_order_puts_built_ins_first():
    assert methods.ordered(["zeta", "bug2", "q_only", "alpha"]) == ["q_only", "bug2", "zeta", "alpha"]


@pytest.mark.slow
def test_an_installed_plugin_package_is_found_by_its_entry_point(tmp_path, params):
    """examples/potential_field installed (pip, into a folder put on the path): `qann evaluate
    --methods potential_field` finds it by its entry point, with no import path anywhere."""
    import importlib.util
    import shutil

    package = shutil.copytree(ROOT / "examples" / "potential_field", tmp_path / "potential_field",
                              ignore=shutil.ignore_patterns("build", "*.egg-info"))  # its build dirs stay out of the repo
    target = tmp_path / "site"
    # the venv's own setuptools builds it where there is one (no download); else pip's isolated build
    isolation = ["--no-build-isolation"] if importlib.util.find_spec("setuptools") else []
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", *isolation,
                        "--target", str(target), str(package)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(target), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-m", "qann_pipeline", "evaluate", "--worlds", str(OFFICE_WORLD),
                        "--methods", "potential_field,bug2", "--out", str(tmp_path / "ev"), "--params", str(params),
                        "-q"], capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "ev" / "evaluate.json").read_text())
    assert list(summary["methods"]) == ["bug2", "potential_field"]
    assert summary["methods"]["potential_field"]["n_episodes"] == 2
    assert "potential_field " in r.stdout
