"""The launchers beyond joblib, each on a study's own file at the debug budgets. SLURM: the test runs
where a SLURM cluster answers (.ci/run starts a one-node one, scripts/slurm-local.sh). The ray launcher
is an optional extra (`pip install -c constraints-ray.txt -e ".[dev,ray]"`): its test runs where
it is installed (CI installs it in a second venv and runs this file there)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _sweep(args, tmp_path):
    return subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "study=rates", "experiment=debug",
                           "seeds=[0]", "+point/rates=base,gamma_0.8", f"sweep.cache={tmp_path / 'cache'}", *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_a_two_job_study_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="the ray extra is not installed")
    sweep = tmp_path / "ray"
    r = _sweep(["hydra/launcher=ray", f"hydra.sweep.dir={sweep}"], tmp_path)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    gammas = sorted(yaml.safe_load((sweep / j / ".hydra/config.yaml").read_text())["qlearning"]["gamma"]
                    for j in ("0", "1"))
    assert gammas == [0.8, 0.9]
    for j in ("0", "1"):
        assert "q_ann_retrained.spl" in json.loads((sweep / j / "summary.json").read_text())
    from qann_pipeline.sweep_report import sweep_report

    assert sweep_report(sweep, tmp_path / "page")["jobs"] == 2


def _slurm_idle() -> bool:
    import shutil

    if shutil.which("sinfo") is None:
        return False
    r = subprocess.run(["sinfo", "-h", "-p", "cpu", "-o", "%t"], capture_output=True, text=True)
    return r.returncode == 0 and "idle" in r.stdout.split()


def test_a_two_job_study_on_slurm(tmp_path):
    """submitit_slurm on a running SLURM cluster with a partition `cpu` (.ci/run starts a one-node one
    with scripts/slurm-local.sh): both jobs' summaries, the page, and no sacct warnings."""
    if not _slurm_idle():
        pytest.skip("no idle SLURM node in a partition 'cpu' (scripts/slurm-local.sh start makes one)")
    sweep = tmp_path / "slurm"
    r = _sweep(["hydra/launcher=submitit_slurm", "hydra.launcher.partition=cpu", "hydra.launcher.cpus_per_task=1",
                "hydra.launcher.timeout_min=10", f"hydra.sweep.dir={sweep}"], tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "Bypassing sacct error" not in out
    gammas = sorted(yaml.safe_load((sweep / j / ".hydra/config.yaml").read_text())["qlearning"]["gamma"]
                    for j in ("0", "1"))
    assert gammas == [0.8, 0.9]
    for j in ("0", "1"):
        assert "q_ann_retrained.spl" in json.loads((sweep / j / "summary.json").read_text())
    from qann_pipeline.sweep_report import sweep_report

    assert sweep_report(sweep, tmp_path / "page")["jobs"] == 2
    # the same study on joblib, computed afresh (its own stage cache): the same rows, figure for figure
    local = tmp_path / "joblib"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "study=rates", "experiment=debug",
                        "seeds=[0]", "+point/rates=base,gamma_0.8", f"sweep.cache={tmp_path / 'cache_joblib'}",
                        f"hydra.sweep.dir={local}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"{tmp_path / 'cache'}/" not in r.stdout  # nothing copied from the SLURM run's cache
    assert sweep_report(local, tmp_path / "page_joblib")["jobs"] == 2
    assert (tmp_path / "page_joblib" / "sweep.csv").read_text() == (tmp_path / "page" / "sweep.csv").read_text()
