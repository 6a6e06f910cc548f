"""Gymnasium environments of qann-pipeline. Importing this module (or the package) registers
them; registering twice is a no-op."""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "qann/PioneerNav-v0"


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="qann_pipeline.envs.pioneer_nav:PioneerNavEnv")


register_envs()

from .pioneer_nav import PioneerNavEnv  # noqa: E402

__all__ = ["ENV_ID", "PioneerNavEnv", "register_envs"]
