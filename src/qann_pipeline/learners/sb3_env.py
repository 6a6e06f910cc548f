"""The one training env for stable-baselines3: the vector env on the engine
(``gymnasium.make_vec("qann/PioneerNav-v0")``), the 4 motion actions and the observation scaling
as gymnasium vector wrappers, behind SB3's ``VecEnv`` API.

- :class:`MotionActions`: the learners choose among the 4 motion actions (``Discrete(4)``; stop
  fires by rule, the env ends the episode at the goal), passed through unchanged;
- :class:`ScaledObservation`: each observation scaled to [0, 1] by the input bounds
  (``observation.scale`` in float32, as the DQN's files record them), the final observations of
  ``SAME_STEP`` autoresets included;
- :class:`SB3VecEnv`: gymnasium's ``VectorEnv`` (``SAME_STEP`` autoreset) with SB3's conventions,
  as its ``DummyVecEnv`` has them: float32 rewards, ``terminal_observation`` and
  ``TimeLimit.truncated`` in each sub-env's info, per-sub-env seeds ``seed + i``.

:func:`training_env` builds it over a list of worlds, its sub-envs taking the worlds' tasks in
turn (``task_cycle``).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorActionWrapper, VectorWrapper
from stable_baselines3.common.vec_env import VecEnv

from ..envs.config import N_MOTION_ACTIONS
from ..envs.observation import N_OBS, scale


class MotionActions(VectorActionWrapper):
    """``Discrete(4)`` per sub-env: forward, left, right, rotate (the env's actions 0..3)."""

    def __init__(self, env):
        super().__init__(env)
        self.single_action_space = spaces.Discrete(N_MOTION_ACTIONS)
        self.action_space = spaces.MultiDiscrete([N_MOTION_ACTIONS] * env.num_envs)

    def actions(self, actions):
        a = np.asarray(actions, dtype=np.int64)
        # (the check on Python ints: two NumPy reductions cost more than the step's own overhead)
        if a.size and not all(0 <= v < N_MOTION_ACTIONS for v in a.ravel().tolist()):
            raise ValueError(f"motion actions must be in [0, {N_MOTION_ACTIONS}), got {a}")
        return a


class ScaledObservation(VectorWrapper):
    """Observations (and ``final_obs``) scaled to [0, 1]: (obs - low) / (high - low), clipped, in
    float32. (gymnasium's own VectorObservationWrapper refuses SAME_STEP autoresets, whose final
    observations it would leave unscaled.)"""

    def __init__(self, env, low, high):
        super().__init__(env)
        self.low = np.asarray(low, dtype=np.float32)
        self.span = np.asarray(high, dtype=np.float32) - self.low
        # built directly, not by batch_space, which would seed the single space from OS entropy
        # (and SB3 pickles the single space into the model's zip)
        self.single_observation_space = spaces.Box(0.0, 1.0, shape=(N_OBS,), dtype=np.float32)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(env.num_envs, N_OBS), dtype=np.float32)

    def observations(self, observations):
        return scale(observations, self.low, self.span).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self.observations(obs), infos

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if "final_obs" in infos:
            infos = dict(infos)
            infos["final_obs"] = self.observations(infos["final_obs"])
        return self.observations(obs), rewards, terms, truncs, infos


class SB3VecEnv(VecEnv):
    """A gymnasium ``VectorEnv`` with ``SAME_STEP`` autoreset as an SB3 ``VecEnv``."""

    def __init__(self, venv, reset_options: dict | None = None):
        if venv.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise ValueError("SB3VecEnv needs a vector env with autoreset_mode SAME_STEP (SB3 resets at once)")
        self.venv = venv
        self.reset_options = reset_options
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions = None

    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        opts = self._options[0] if self._options and self._options[0] else self.reset_options
        obs, _ = self.venv.reset(seed=seeds, options=opts)
        self.reset_options = None  # a task schedule is taken once; the resets that follow go on with it
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terms, truncs, infos = self.venv.step(self._actions)
        dones = terms | truncs
        # an ended episode's figures are in final_info (infos holds the next episode's start)
        success = infos["final_info"]["is_success"] if "final_info" in infos else infos["is_success"]
        out = []
        # per sub-env flags as Python values (indexing NumPy arrays one element at a time is slower)
        for i, (trunc, term, ok, done) in enumerate(zip(truncs.tolist(), terms.tolist(), np.asarray(success).tolist(),
                                                        dones.tolist())):
            info = {"TimeLimit.truncated": bool(trunc and not term), "is_success": bool(ok)}
            if done:
                info["terminal_observation"] = infos["final_obs"][i]
            out.append(info)
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.venv, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


def training_env(worlds, env_cfg, reward_cfg, n_envs: int, low, high) -> SB3VecEnv:
    """The DQN's (and any SB3 learner's) training env: ``n_envs`` sub-envs on ``worlds``, each
    reset taking the next task of ``task_cycle(worlds)``."""
    from ..envs.vector import PioneerNavVectorEnv
    from ..worlds import task_cycle

    venv = PioneerNavVectorEnv(n_envs, worlds=worlds, config=env_cfg, reward=reward_cfg,
                               autoreset_mode=AutoresetMode.SAME_STEP)
    wrapped = ScaledObservation(MotionActions(venv), low, high)
    return SB3VecEnv(wrapped, reset_options={"tasks": task_cycle(worlds)})
