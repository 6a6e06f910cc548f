"""Same config and seed, same outputs: what torch needs for that, on one machine and across CPUs.

torch picks its float kernels by the CPU it runs on: ATen's vectorised loops by the instruction set
(``ATEN_CPU_CAPABILITY``: AVX-512, AVX2 or the portable ``default``), and MKL's matrix products by
the processor's vendor and instruction set (``MKL_CBWR``, MKL's conditional numerical
reproducibility). Two paths round differently in the last bit, and the ANN's training, with its
competitive output and early stopping, turns a one-ulp difference into another run: on one AMD
machine the six combinations of three MKL paths and two ATen paths gave six different
``train_ann`` results from one config (stopped after 75 to 150 epochs). :func:`pin_float_kernels`
fixes both to the paths every x86-64 CPU has: ATen's ``default`` loops and MKL's ``COMPATIBLE``
code, so that another CPU chooses the same kernels. The package sets them on import, before torch
is loaded.
"""

from __future__ import annotations

import os

# the float kernels every x86-64 CPU runs the same way (an explicit setting in the environment wins)
FLOAT_KERNELS = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}


def pin_float_kernels() -> None:
    """Ask torch for :data:`FLOAT_KERNELS` (each only where the environment does not set it).
    Both are read once, when torch first runs a kernel: call this before that (the package's
    ``__init__`` does)."""
    for key, value in FLOAT_KERNELS.items():
        os.environ.setdefault(key, value)


def check_float_kernels(torch) -> None:
    """Fail where torch runs other ATen kernels than the environment asks for: it ran a kernel
    before :func:`pin_float_kernels` (torch used before ``qann_pipeline`` was imported), and a
    training would then not give the same bits on another CPU."""
    want = os.environ.get("ATEN_CPU_CAPABILITY", "").lower()
    got = str(torch.backends.cpu.get_cpu_capability()).lower()
    if want == FLOAT_KERNELS["ATEN_CPU_CAPABILITY"] and got != want:
        raise RuntimeError(
            f"torch runs its {got} kernels although ATEN_CPU_CAPABILITY={want}: torch ran before "
            "qann_pipeline pinned its float kernels; import qann_pipeline before using torch, or export "
            "ATEN_CPU_CAPABILITY=default MKL_CBWR=COMPATIBLE before starting Python")


def deterministic_torch(threads: int = 1) -> None:
    """A fixed thread count, deterministic kernels and the pinned float kernels
    (:func:`check_float_kernels`): a seeded training then gives the same weights, bit for bit.

    ``torch.use_deterministic_algorithms(True)`` is this switch plus a flag in the inductor's
    config; importing ``torch._inductor`` for that flag costs 2-5 s in every process, and nothing
    here compiles with the inductor, so the switch is set directly (the same kernels are chosen:
    ``torch.are_deterministic_algorithms_enabled()`` reads True either way)."""
    import torch

    check_float_kernels(torch)
    torch.set_num_threads(threads)
    torch._C._set_deterministic_algorithms(True, warn_only=False)
