"""qann-pipeline: a reproducible reproduction of "Mobile Robot Path Planning Based on Q-ANN"
(Hairong Xiao, Li Liao, Fengyu Zhou).

Importing the package registers ``qann/PioneerNav-v0`` with gymnasium; without an import,
``gymnasium.make("qann_pipeline:qann/PioneerNav-v0")`` does it.
"""

__version__ = "0.1.0"

from .core.reproducible import pin_float_kernels  # noqa: E402

pin_float_kernels()  # before torch runs a kernel: the same float paths on every CPU (core/reproducible.py)

from . import envs as _envs  # noqa: E402,F401  (registers the environments)
