"""The pipeline's integrity: layers, one config, exact reruns, safe writes."""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import os
from pathlib import Path

import pytest
import yaml

from qann_pipeline.cli import compose_params
from qann_pipeline.core.config import ConfigError
from qann_pipeline.pipeline.settings import SECTIONS, PipelineConfig, load_config, section_classes

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "qann_pipeline"
# The packages by pipeline phase, bottom to top (docs/design.md section 3): a module may import its own
# package and the packages below it, never one above. The top package's own modules (cli.py, bench.py,
# __main__.py: the commands) sit above them all.
LAYERS = ("core", "worlds", "envs", "learners", "evaluation", "pipeline", "reporting", "stages", "sweeps")
TOP = ("__init__.py", "__main__.py", "cli.py", "bench.py")


def _imports(path: Path, source: str | None = None) -> set[str]:
    """Modules that ``path``'s source (or ``source``, read as that file's) imports anywhere."""
    rel = path.relative_to(PKG.parent).with_suffix("")
    package = ".".join(rel.parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text() if source is None else source)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def _layer(module: str) -> str | None:
    """The phase package of a ``qann_pipeline`` module name; "top" for the top package's own
    modules (and its names); None outside the project."""
    parts = module.split(".")
    if parts[0] != "qann_pipeline":
        return None
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else "top"


def _upward(path: Path, source: str | None = None) -> list[str]:
    """What ``path`` imports from a package above its own (or from the top package's modules)."""
    me = _layer(".".join(path.relative_to(PKG.parent).with_suffix("").parts))
    return sorted(m for m in _imports(path, source)
                  if (p := _layer(m)) is not None and p != me and m != "qann_pipeline"
                  and (p == "top" or LAYERS.index(p) > LAYERS.index(me)))


def package_modules():
    return [p for p in sorted(PKG.rglob("*.py")) if p.relative_to(PKG).as_posix() not in TOP]


def test_every_module_lives_in_a_phase_package():
    """No module of the top package outside the phase packages but the commands."""
    loose = sorted(p.name for p in PKG.glob("*.py") if p.name not in TOP)
    assert not loose, f"modules outside the phase packages: {loose}"
    assert {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").is_file()} == set(LAYERS)


@pytest.mark.parametrize("path", package_modules(), ids=lambda p: p.relative_to(PKG).as_posix())
def test_a_package_imports_only_the_packages_below_it(path):
    bad = _upward(path)
    assert not bad, f"{path.relative_to(ROOT)} imports from above its layer: {bad}"


def test_the_layer_check_sees_a_lazy_import_and_a_lower_one_passes():
    """The check itself: reporting/report.py as it is passes; the same file with an import of the
    stage layer inside a function is caught, and so is a learner importing the evaluation; an
    import from a lower package is not."""
    f = PKG / "reporting" / "report.py"
    assert not _upward(f)
    altered = f.read_text() + "\n\ndef _bad():\n    from ..stages.common import stage_main\n"
    assert _upward(f, altered) == ["qann_pipeline.stages.common", "qann_pipeline.stages.common.stage_main"]
    g = PKG / "learners" / "qlearning.py"
    assert _upward(g, g.read_text() + "\nfrom ..evaluation import metrics\n") == [
        "qann_pipeline.evaluation", "qann_pipeline.evaluation.metrics"]
    assert not _upward(g, g.read_text() + "\nfrom ..worlds import planners\n")
    assert _upward(PKG / "core" / "io.py", "from .. import cli\n") == ["qann_pipeline.cli"]


@pytest.fixture(scope="module")
def params():
    return yaml.safe_load(compose_params(ROOT / "conf"))


# Sections the defaults check leaves out, each with its reason; every other section is compared.
NOT_COMPARED = {
    "paths": "no defaults in code (test_paths_have_no_defaults_in_code)",
    "arms": "conf/arm/ only: the code's default is one chain",
    "power": "the pilot's figures: conf/power/, written by `qann power`",
}


def _sections_unlike_conf(params) -> list[str]:
    """The sections (but :data:`NOT_COMPARED`'s) whose value in ``params`` differs from a default in
    code: PipelineConfig's field default, or, for a section that is a dataclass, that class's own
    default (what gymnasium.make and a library call without config use)."""
    cfg = load_config(params)
    defaults = PipelineConfig(paths=cfg.paths)
    classes = section_classes()
    return [name for name in SECTIONS if name not in NOT_COMPARED
            and (getattr(cfg, name) != getattr(defaults, name)
                 or (name in classes and getattr(cfg, name) != classes[name]()))]


def test_every_section_default_equals_conf(params):
    """Each config key is defined by conf/; the code's defaults must agree with it, section by
    section (:func:`_sections_unlike_conf`)."""
    assert set(params) == set(SECTIONS) and set(NOT_COMPARED) <= set(SECTIONS)
    assert _sections_unlike_conf(params) == [], "code defaults differ from conf/"
    cfg = load_config(params)
    defaults = PipelineConfig(paths=cfg.paths)
    assert list(cfg.arms) == ["paper_literal", "faithful", "beyond"] and defaults.arms == {}
    assert "C1_success_vs_q_only" in cfg.power["figures"] and defaults.power == {}


def test_the_worlds_default_radius_is_the_robots():
    """worlds/ sits below envs/, so it keeps its own default radius for its clearance checks: the
    robot's (env.robot.radius's default)."""
    from qann_pipeline.envs.config import RobotConfig
    from qann_pipeline.worlds.model import DEFAULT_ROBOT_RADIUS

    assert DEFAULT_ROBOT_RADIUS == RobotConfig().radius


# One valid change of conf/ per compared section: the defaults check must name that section alone.
CONF_CHANGES = [
    ("env", "env.max_steps", 300),
    ("reward", "reward.time_cost", 0.5),
    ("worlds", "worlds.seed", 1),
    ("quantization", "quantization.goal_distance_edges", [1.0, 4.0]),
    ("qlearning", "qlearning.gamma", 0.8),
    ("ann", "ann.a", 5.0),
    ("retrain", "retrain.episodes", 400),
    ("dqn", "dqn.hyperparams.learning_rate", 0.1),
    ("evaluate", "evaluate.max_steps", 400),
    ("seeds", "seeds", [0, 1]),
    ("jobs", "jobs", 1),
    ("sweep", "sweep.objective", "q_only.spl"),
    ("primary_arm", "primary_arm", "beyond"),
    ("baselines", "baselines", {"ppo": {"algo": "ppo"}}),
]


def _changed(params, key: str, value):
    """A deep copy of ``params`` with the dotted ``key`` set to ``value``."""
    out = yaml.safe_load(yaml.safe_dump(params))
    node = out
    *parents, last = key.split(".")
    for p in parents:
        node = node[p]
    assert last in node, key
    node[last] = value
    return out


def test_the_defaults_check_covers_every_section():
    assert sorted(s for s, _, _ in CONF_CHANGES) == sorted(set(SECTIONS) - set(NOT_COMPARED))


@pytest.mark.parametrize("section,key,value", CONF_CHANGES, ids=[c[1] for c in CONF_CHANGES])
def test_the_defaults_check_can_fail(params, section, key, value):
    """conf/ changed in one section (as a stale default in code would leave it): the check of
    :func:`test_every_section_default_equals_conf` names that section, and only it."""
    assert _sections_unlike_conf(_changed(params, key, value)) == [section]


def test_the_defaults_check_sees_a_section_class_unlike_the_pipelines_default(params, monkeypatch):
    """A section class whose own default differs from conf/ (gymnasium.make() without arguments
    unlike the pipeline), even where PipelineConfig's field default still matches conf/."""
    from qann_pipeline.envs.config import EnvConfig

    classes = section_classes()
    monkeypatch.setitem(globals(), "section_classes",
                        lambda: {**classes, "env": lambda: dataclasses.replace(EnvConfig(), max_steps=300)})
    assert _sections_unlike_conf(params) == ["env"]


def test_paths_have_no_defaults_in_code():
    from qann_pipeline.core.paths import PathsConfig

    assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(PathsConfig))


@pytest.mark.parametrize("key,value,pattern", [
    ("ann.a", 20, r"ann\.a: must be in \[1, 10\]"),
    ("env.sonar.max_range", -1.0, r"env\.sonar\.min_range"),
    ("evaluate.methods", ["q_only", "bug9"], r"evaluate\.methods: unknown method 'bug9'"),
    ("qlearning.nope", 1, r"qlearning\.nope: unknown key"),
])
def test_a_bad_value_fails_before_any_work(tmp_path, params, key, value, pattern):
    from qann_pipeline.sweeps.sweep import run_pipeline

    cfg = yaml.safe_load(yaml.safe_dump(params))
    node = cfg
    *parents, last = key.split(".")
    for p in parents:
        node = node[p]
    node[last] = value
    with pytest.raises(ConfigError, match=pattern):
        run_pipeline(cfg, tmp_path / "job")
    assert not (tmp_path / "job").exists()


def _hashes(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_the_debug_pipeline_reruns_byte_for_byte(tmp_path):
    """Same config and seed, same bytes in every output but the timings."""
    import subprocess
    import sys

    from qann_pipeline.sweeps.sweep import run_pipeline

    cfg = yaml.safe_load(compose_params(ROOT / "conf", ["experiment=debug"]))
    run_pipeline(cfg, tmp_path / "0")
    # the second run in another process with another hash seed: set and dict orders of strings
    # differ there, so an output that depends on them shows up
    (tmp_path / "cfg.yaml").write_text(yaml.safe_dump(cfg))
    code = ("import sys, yaml; from pathlib import Path; from qann_pipeline.sweeps.sweep import run_pipeline; "
            "run_pipeline(yaml.safe_load(Path(sys.argv[1]).read_text()), Path(sys.argv[2]))")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "cfg.yaml"), str(tmp_path / "1")], env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    runs = [_hashes(tmp_path / "0"), _hashes(tmp_path / "1")]
    timings = {f for f in runs[0] if f.startswith(cfg["paths"]["timings"] + "/") or f == "timings.json"}
    assert timings and set(runs[0]) == set(runs[1])
    differ = sorted(f for f in runs[0] if runs[0][f] != runs[1][f] and f not in timings)
    assert not differ, f"outputs differ between two runs of one config: {differ}"
    for artefact in ("qtable", "qann", "qann_retrained", "ann_only", "dqn"):
        for s in cfg["seeds"]:
            p = Path(cfg["paths"][artefact])
            assert (p.parent / f"seed_{s}" / p.name).as_posix() in runs[0]
    for artefact in ("episodes", "report", "learning_speed"):
        assert cfg["paths"][artefact] in runs[0]


def test_atomic_writes_keep_the_usual_permissions(tmp_path):
    from qann_pipeline.core.io import (
        atomic_path,
        atomic_save_npz,
        atomic_write_dir,
        atomic_write_json,
    )

    old = os.umask(0o022)
    try:
        atomic_write_json(tmp_path / "a.json", {"x": 1})
        atomic_save_npz(tmp_path / "b.npz", x=[1, 2])
        with atomic_path(tmp_path / "c.bin") as tmp:
            tmp.write_bytes(b"c")
        atomic_write_dir(tmp_path / "d", lambda d: (d / "e.txt").write_text("e"))
    finally:
        os.umask(old)
    for name in ("a.json", "b.npz", "c.bin", "d/e.txt"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644, name
    assert (tmp_path / "d").stat().st_mode & 0o777 == 0o755
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind


def test_atomic_write_fsyncs_before_the_rename(tmp_path, monkeypatch):
    from qann_pipeline.core import io

    calls = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(io.os, "fsync", lambda fd: (calls.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(io.os, "replace", lambda a, b: (calls.append("replace"), real_replace(a, b))[1])
    io.atomic_write_text(tmp_path / "f.txt", "x")
    assert calls == ["fsync", "replace"]
