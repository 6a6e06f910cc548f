"""The launchers beyond joblib, each on a study's own file at the debug budgets. The ray launcher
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
