"""dvc.yaml cannot go stale: every stage depends on every project module its entry imports
(transitively, lazy imports inside functions included), and the stages run in one order.
And the tiny end-to-end `dvc repro` with a remote round trip."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from shell import run as shell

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



def test_no_stage_output_holds_wall_times():
    """The wall times (``paths.timings``) are logs, not outputs: an identical rerun must leave
    dvc.lock unchanged, so no out, metric or plot of any stage may lie under them."""
    timings = yaml.safe_load((ROOT / "params.yaml").read_text())["paths"]["timings"]
    assert not timings.startswith(("reports", "data"))  # git- or DVC-tracked folders
    for name, st in stages().items():
        for key in ("outs", "metrics", "plots"):
            for item in st.get(key, []):
                raw = next(iter(item)) if isinstance(item, dict) else item
                assert "paths.timings" not in raw and "/timings/" not in raw, f"{name}.{key}: {raw}"
    assert f"/{timings.split('/')[0]}/" in (ROOT / ".gitignore").read_text().split()  # and git ignores them


def test_selection_stages_read_the_validation_worlds():
    for name in ("qlearn", "export_qtable", "retrain_ann", "ann_only", "train_dqn"):
        assert "${paths.validation_worlds}" in stages()[name]["deps"], name



def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        src = ROOT / f
        if src.is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / f)






@pytest.mark.slow
def test_tiny_dvc_repro_end_to_end_and_a_remote_round_trip(tmp_path):
    repo = tmp_path / "repo"
    _copy_repo(repo)
    for d in ("data", "reports"):
        shutil.rmtree(repo / d, ignore_errors=True)
    (repo / "dvc.lock").unlink(missing_ok=True)
    assert shell(["git", "init", "-q"], repo).returncode == 0
    r = shell([sys.executable, "-m", "qann_pipeline.cli", "params", "experiment=debug"], repo)
    assert r.returncode == 0, r.stderr
    assert shell(["git", "add", "-A"], repo).returncode == 0
    assert shell(["git", "commit", "-qm", "tiny"], repo).returncode == 0
    r = shell(["dvc", "repro"], repo)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    report = (repo / "reports" / "report.md").read_text()
    assert "| Q-ANN (retrained) |" in report and "| DQN (SB3) |" in report
    ep = pd.read_csv(repo / "reports" / "eval" / "episodes.csv")
    assert ep["method"].nunique() == 8
    # the arms' methods once per arm, the shared ones (DQN, the references) once
    assert set(ep.loc[ep["method"] == "q_only", "arm"]) == {"paper_literal", "faithful", "beyond"}
    assert set(ep.loc[ep["method"].isin(["dqn", "bug2"]), "arm"]) == {"all"}
    assert "## Arm `faithful` (primary)" in report and "## Arm `paper_literal`" in report
    r = shell(["dvc", "status"], repo)
    assert r.returncode == 0 and "up to date" in r.stdout, r.stdout
    # a collaborator's round trip through a DVC remote (a local folder here; README "Sharing results")
    remote = tmp_path / "remote"
    for cmd in (["dvc", "remote", "add", "-d", "shared", str(remote)], ["dvc", "push"], ["git", "add", "-A"],
                ["git", "commit", "-qm", "results and the remote"]):
        r = shell(cmd, repo)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-2000:])
    clone = tmp_path / "clone"
    assert shell(["git", "clone", "-q", str(repo), str(clone)], tmp_path).returncode == 0
    assert not (clone / "data" / "arms").exists()  # the data are not in git
    r = shell(["dvc", "pull"], clone)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    for arm in ("paper_literal", "faithful", "beyond"):  # every arm's chain in its own folder
        table = Path("data") / "arms" / arm / "qtable" / "seed_0" / "qtable.npz"
        assert (clone / table).read_bytes() == (repo / table).read_bytes()
    r = shell(["dvc", "status"], clone)
    assert r.returncode == 0 and "up to date" in r.stdout, r.stdout  # nothing to rerun
    r = shell(["dvc", "repro", "--dry"], clone)
    assert "Running stage" not in r.stdout, r.stdout
    # A value out of range for a late stage (train_ann's ann.a) stops dvc repro at its first stage,
    # check_config, with one line naming the key and its range: no world is generated, no table trained.
    r = shell([sys.executable, "-m", "qann_pipeline.cli", "params", "experiment=debug", "ann.a=20", "qlearning.episodes=7"],
             clone)
    assert r.returncode == 0, r.stderr
    r = shell(["dvc", "repro"], clone)
    out = r.stdout + r.stderr
    assert r.returncode != 0
    assert "config error: ann.a: must be in [1, 10] (eq. 1), got 20.0" in out, out[-3000:]
    assert "Running stage 'check_config'" in out and "Running stage 'qlearn'" not in out, out[-3000:]
    assert "Traceback" not in out
