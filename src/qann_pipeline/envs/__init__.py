"""The simulated robot: the gymnasium environments of qann-pipeline on pymunk (robot, sonar cone,
observation, reward eq. (4)-(5), rendering), the compiled physics and the batched rollout engine.
Importing this module (or the package) registers the environments; registering twice is a no-op."""

from __future__ import annotations

import gymnasium as gym

ENV_ID = "qann/PioneerNav-v0"


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="qann_pipeline.envs.pioneer_nav:PioneerNavEnv",
                     vector_entry_point="qann_pipeline.envs.vector:PioneerNavVectorEnv")


register_envs()



def __getattr__(name: str):
    # PioneerNavEnv is imported on first use, so that importing envs.config (which the world
    # model and every config section need) never pulls in the simulator and its imports.
    if name == "PioneerNavEnv":
        from .pioneer_nav import PioneerNavEnv

        return PioneerNavEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ENV_ID", "PioneerNavEnv", "register_envs"]
