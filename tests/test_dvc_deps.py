"""dvc.yaml cannot go stale: every stage depends on every project module its entry imports
(transitively, lazy imports inside functions included), and the stages run in one order."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = "qann_pipeline"


def module_file(name: str) -> Path | None:
    base = SRC / Path(*name.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def imported_modules(name: str) -> set[str]:
    """Project modules that ``name``'s source imports anywhere (top level or in a function)."""
    path = module_file(name)
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            if target.split(".")[0] != PACKAGE:
                continue
            out.add(target)
            for a in node.names:  # `from . import envs`: a submodule
                if module_file(f"{target}.{a.name}") is not None:
                    out.add(f"{target}.{a.name}")
    return {m for m in out if module_file(m) is not None}


def closure(name: str) -> set[str]:
    """``name`` and everything it imports, with every parent package (its __init__ runs too)."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        parts = m.split(".")
        todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))
        todo.extend(imported_modules(m))
    return seen


def stages() -> dict:
    """dvc.yaml's stages, a ``foreach`` stage (once per arm) as its ``do`` body."""
    return {name: st.get("do", st) for name, st in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items()}


def missing_deps(stage: dict) -> list[str]:
    entry = stage["cmd"].split("python -m ", 1)[1].split()[0]
    deps = [d for d in stage.get("deps", []) if d.startswith("src/")]
    missing = []
    for m in sorted(closure(entry)):
        rel = module_file(m).relative_to(ROOT).as_posix()
        if not any(rel == d or rel.startswith(d.rstrip("/") + "/") for d in deps):
            missing.append(rel)
    return missing


@pytest.mark.parametrize("name", list(stages()))
def test_stage_deps_cover_its_import_closure(name):
    missing = missing_deps(stages()[name])
    assert not missing, f"dvc.yaml stage {name} misses deps: {', '.join(missing)}"


def test_closure_sees_lazy_imports():
    # evaluation imports the controllers' loaders inside functions (methods.py): still deps
    c = closure("qann_pipeline.stages.evaluate")
    assert {"qann_pipeline.learners.dqn", "qann_pipeline.learners.ann", "qann_pipeline.learners.qtable", "qann_pipeline.worlds.planners"} <= c


def test_a_removed_dep_line_is_caught():
    stage = dict(stages()["qlearn"])
    stage["deps"] = [d for d in stage["deps"] if d != "src/qann_pipeline/learners/controllers.py"]
    assert "src/qann_pipeline/learners/controllers.py" in missing_deps(stage)


def test_stages_run_in_one_order():
    from qann_pipeline.core.paths import STAGES

    assert tuple(stages()) == STAGES


def test_only_evaluate_and_report_read_the_test_worlds():
    readers = {name for name, st in stages().items() if "${paths.test_worlds}" in st.get("deps", [])}
    assert readers == {"evaluate", "report"}
    writers = {name for name, st in stages().items() if "${paths.test_worlds}" in str(st.get("outs", []))}
    assert writers == {"generate_worlds"}


def test_selection_stages_read_the_validation_worlds():
    for name in ("qlearn", "export_qtable", "retrain_ann", "ann_only", "train_dqn"):
        assert "${paths.validation_worlds}" in stages()[name]["deps"], name
