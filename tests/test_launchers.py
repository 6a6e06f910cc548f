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


def _sweep(args, sweep, cache):
    """The rates study's own file, two of its points on the debug budgets, into ``sweep``."""
    return subprocess.run([sys.executable, "-m", "qann_pipeline.cli", "sweep", "-m", "study=rates", "experiment=debug",
                           "seeds=[0]", "+point/rates=base,gamma_0.8", f"sweep.cache={cache}",
                           f"hydra.sweep.dir={sweep}", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def _two_jobs_and_their_page(sweep: Path, page: Path) -> None:
    """Both points ran (gamma 0.9 and 0.8), each with its summary, and sweep-report gathers them."""
    from qann_pipeline.sweeps.sweep_report import sweep_report

    gammas = sorted(yaml.safe_load((sweep / j / ".hydra/config.yaml").read_text())["qlearning"]["gamma"]
                    for j in ("0", "1"))
    assert gammas == [0.8, 0.9]
    for j in ("0", "1"):
        assert "q_ann_retrained.spl" in json.loads((sweep / j / "summary.json").read_text())
    assert sweep_report(sweep, page)["jobs"] == 2


def test_a_two_job_study_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="the ray extra is not installed")
    r = _sweep(["hydra/launcher=ray"], tmp_path / "ray", tmp_path / "cache")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    _two_jobs_and_their_page(tmp_path / "ray", tmp_path / "page")


def _slurm_idle() -> bool:
    import shutil

    if shutil.which("sinfo") is None:
        return False
    r = subprocess.run(["sinfo", "-h", "-p", "cpu", "-o", "%t"], capture_output=True, text=True)
    return r.returncode == 0 and "idle" in r.stdout.split()


@pytest.mark.slow
def test_a_two_job_study_on_slurm(tmp_path):
    """submitit_slurm on a running SLURM cluster with a partition `cpu` (.ci/run starts a one-node one
    with scripts/slurm-local.sh): both jobs' summaries, the page, no sacct warnings; and the same
    study on joblib, computed afresh, gives the same sweep.csv."""
    if not _slurm_idle():
        pytest.skip("no idle SLURM node in a partition 'cpu' (scripts/slurm-local.sh start makes one)")
    r = _sweep(["hydra/launcher=submitit_slurm", "hydra.launcher.partition=cpu", "hydra.launcher.cpus_per_task=1",
                "hydra.launcher.timeout_min=10"], tmp_path / "slurm", tmp_path / "cache")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "Bypassing sacct error" not in out
    _two_jobs_and_their_page(tmp_path / "slurm", tmp_path / "page")
    r = _sweep([], tmp_path / "joblib", tmp_path / "cache_joblib")  # its own stage cache
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"{tmp_path / 'cache'}/" not in r.stdout  # nothing copied from the SLURM run's cache
    _two_jobs_and_their_page(tmp_path / "joblib", tmp_path / "page_joblib")
    assert (tmp_path / "page_joblib" / "sweep.csv").read_text() == (tmp_path / "page" / "sweep.csv").read_text()
