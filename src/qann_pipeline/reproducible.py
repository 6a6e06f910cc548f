"""Same config and seed, same outputs: what torch needs for that on one machine."""

from __future__ import annotations


def deterministic_torch(threads: int = 1) -> None:
    """A fixed thread count and deterministic kernels (``torch.use_deterministic_algorithms``):
    a seeded training then gives the same weights, bit for bit, on the same machine. Across CPUs
    the float kernels may differ (README, "Exact reruns")."""
    import torch

    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
