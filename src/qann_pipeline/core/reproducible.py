"""Same config and seed, same outputs: what torch needs for that on one machine."""

from __future__ import annotations


def deterministic_torch(threads: int = 1) -> None:
    """A fixed thread count and deterministic kernels: a seeded training then gives the same
    weights, bit for bit, on the same machine. Across CPUs the float kernels may differ (README,
    "Exact reruns").

    ``torch.use_deterministic_algorithms(True)`` is this switch plus a flag in the inductor's
    config; importing ``torch._inductor`` for that flag costs 2-5 s in every process, and nothing
    here compiles with the inductor, so the switch is set directly (the same kernels are chosen:
    ``torch.are_deterministic_algorithms_enabled()`` reads True either way)."""
    import torch

    torch.set_num_threads(threads)
    torch._C._set_deterministic_algorithms(True, warn_only=False)
