"""torch's float kernels are pinned to the paths every x86-64 CPU has (core/reproducible.py), so
that a training gives the same bits on another CPU: importing the package sets them before torch
runs, an explicit setting wins, and a training refuses to run on kernels torch chose before."""

import os
import subprocess
import sys

import pytest

from qann_pipeline.core.reproducible import FLOAT_KERNELS


def _python(code: str, **env) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in FLOAT_KERNELS}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**clean, **env})


def test_importing_the_package_pins_both_before_torch_runs():
    out = _python("import os, qann_pipeline, torch\n"
                  "torch.ones(8).sum()\n"
                  "print(os.environ['ATEN_CPU_CAPABILITY'], os.environ['MKL_CBWR'], torch.backends.cpu.get_cpu_capability())")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["default", "COMPATIBLE", "DEFAULT"]


def test_an_explicit_setting_in_the_environment_wins():
    out = _python("import os, qann_pipeline\nprint(os.environ['ATEN_CPU_CAPABILITY'], os.environ['MKL_CBWR'])",
                  ATEN_CPU_CAPABILITY="avx2", MKL_CBWR="AVX2")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["avx2", "AVX2"]


def test_a_training_refuses_kernels_torch_chose_before_the_pin():
    natural = _python("import torch\nprint(torch.backends.cpu.get_cpu_capability())")
    assert natural.returncode == 0, natural.stderr
    if natural.stdout.strip() == "DEFAULT":
        pytest.skip("this CPU's best ATen kernels are the portable ones: nothing to refuse")
    out = _python("import torch\ntorch.ones(8).sum()\n"  # torch runs a kernel before the package pins
                  "from qann_pipeline.core.reproducible import deterministic_torch\ndeterministic_torch()")
    assert out.returncode != 0
    assert "ATEN_CPU_CAPABILITY=default" in out.stderr and "import qann_pipeline before using torch" in out.stderr
    ok = _python("import qann_pipeline, torch\ntorch.ones(8).sum()\n"
                 "from qann_pipeline.core.reproducible import deterministic_torch\ndeterministic_torch()\nprint('ok')")
    assert ok.returncode == 0 and ok.stdout.strip() == "ok", ok.stderr
