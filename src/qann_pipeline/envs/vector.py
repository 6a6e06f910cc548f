"""``gymnasium.make_vec("qann/PioneerNav-v0", num_envs=N, ...)``: N robots on the batched rollout
engine behind gymnasium's ``VectorEnv`` API (one compiled call per step for all of them).

The same robots as N ``PioneerNavEnv`` in a ``SyncVectorEnv`` with the same seeds (a test steps
both side by side): sub-env i is seeded with ``seed + i`` at the first reset, and autoresets as
gymnasium 1.x defines it (``AutoresetMode.NEXT_STEP``: the step after an episode ends resets
that sub-env, ignores its action and returns reward 0, or ``SAME_STEP``: the final observation in
``infos["final_obs"]``).

Arguments: ``world`` (a ``qann-world/1`` file or a World, shared by every sub-env) or ``worlds`` (a
list; sub-env i starts in world i mod len), ``config``, ``reward`` as the single env. Reset
options, each for every sub-env or one per sub-env: ``world`` (index into the worlds), ``task``
(index into that world's tasks); or ``tasks``, a sequence of (world, task) that the resets and
autoresets of all sub-envs take in turn (round-robin: one vector env cycles the training worlds'
tasks). Without ``task`` or ``tasks`` a reset draws a task from the sub-env's generator, as the
single env does.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ..core.config import parse
from ..worlds import World, WorldError, load_world, world_problems
from .config import ACTION_NAMES, EnvConfig
from .engine import COLLISION, RUNNING, SUCCESS, RolloutEngine
from .reward import RewardConfig

INFO_KEYS = ("is_success", "collision", "path_length", "steps", "x", "y", "heading", "task", "world")


class PioneerNavVectorEnv(gym.vector.VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, world=None, worlds=None, config=None, reward=None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, max_episode_steps: int | None = None,
                 render_mode=None):
        if render_mode is not None:
            raise ValueError("the vector env does not render: make single envs with render_mode='rgb_array'")
        cfg: EnvConfig = parse(EnvConfig, config, "env")
        if max_episode_steps is not None:  # gymnasium's registry may pass the spec's limit
            cfg = parse(EnvConfig, {**_as_dict(config), "max_steps": int(max_episode_steps)}, "env")
        self.reward_cfg: RewardConfig = parse(RewardConfig, reward, "reward")
        if (world is None) == (worlds is None):
            raise ValueError("give exactly one of world= (a qann-world/1 file or a World) or worlds= (a list of them)")
        items = [world] if worlds is None else list(worlds)
        if not items:
            raise ValueError("worlds= is empty")
        self.worlds = [_world(w, cfg.robot.radius) for w in items]
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.cfg = cfg
        self.engine = RolloutEngine(self.worlds, cfg, self.reward_cfg, n_slots=self.num_envs, chunked_noise=False)
        s = cfg.sonar
        diag = max(math.hypot(*w.size) for w in self.worlds)
        self.single_observation_space = spaces.Box(
            low=np.array([s.min_range] * 8 + [0.0, -math.pi], dtype=np.float32),
            high=np.array([s.max_range] * 8 + [diag, math.pi], dtype=np.float32), dtype=np.float32, seed=0)
        # seeded (batch_space would seed them from OS entropy); reseed with action_space.seed(...)
        self.single_action_space = spaces.Discrete(len(ACTION_NAMES), seed=0)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._slots = np.arange(self.num_envs)
        self._world = self._slots % len(self.worlds)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._rngs = [None] * self.num_envs  # each sub-env's generator (task draws; the engine's noise)
        self._schedule: list[tuple[int, int]] | None = None
        self._next = 0
        self._fixed_task: np.ndarray | None = None

    # -- resets -----------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        seeds = self._sub_env_seeds(seed)
        tasks, world, task = _reset_options(options)
        if tasks is not None:
            if task is not None or world is not None:
                raise ValueError("options: give tasks alone, or world and task")
            self._set_schedule(tasks)
        if world is not None:
            self._set_worlds(world)
        self._fixed_task = None if task is None else np.broadcast_to(np.asarray(task), (self.num_envs,)).copy()
        for i, sd in enumerate(seeds):
            if sd is not None:
                self._rngs[i] = seeding.np_random(int(sd))[0]
        self._reset_slots(self._slots)
        self._autoreset[:] = False
        return self.engine.obs.copy(), self._infos(self._slots)

    def _sub_env_seeds(self, seed) -> list:
        """Each sub-env's seed of a reset: none, ``seed + i`` for one integer, or one each."""
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} sub-envs")
        return seeds

    def _set_schedule(self, tasks) -> None:
        """The reset option ``tasks``: the (world, task) that resets take in turn, from the first."""
        self._schedule = [self._check(int(w), int(t)) for w, t in tasks]
        if not self._schedule:
            raise ValueError("options['tasks'] is empty")
        self._next = 0

    def _set_worlds(self, world) -> None:
        """The reset option ``world``: each sub-env's world index (one for all, or one each)."""
        self._world = np.broadcast_to(np.asarray(world, dtype=np.int64), (self.num_envs,)).copy()
        for w in self._world:
            if not 0 <= w < len(self.worlds):
                raise ValueError(f"options['world'] = {w} out of range: the env holds {len(self.worlds)} worlds")

    def _check(self, w: int, t: int) -> tuple[int, int]:
        if not 0 <= w < len(self.worlds):
            raise ValueError(f"world {w} out of range: the env holds {len(self.worlds)} worlds")
        if not 0 <= t < len(self.worlds[w].tasks):
            raise ValueError(f"task {t} out of range: world {w} has {len(self.worlds[w].tasks)} tasks")
        return w, t

    def _reset_slots(self, slots) -> None:
        worlds, tasks = [], []
        for i in np.asarray(slots).tolist():
            if self._schedule is not None:
                w, t = self._schedule[self._next % len(self._schedule)]
                self._next += 1
                self._world[i] = w
            else:
                w = int(self._world[i])
                n = len(self.worlds[w].tasks)
                if n == 0:
                    raise ValueError(f"world {w} has no tasks: the vector env needs worlds with tasks")
                if self._fixed_task is not None:
                    t = self._check(w, int(self._fixed_task[i]))[1]
                else:
                    if self._rngs[i] is None:
                        raise ValueError(f"sub-env {i}: a task drawn at random needs a seed on the first reset")
                    t = int(self._rngs[i].integers(n))
            worlds.append(w)
            tasks.append(t)
        self.engine.reset(slots, worlds, tasks, rngs=[self._rngs[i] for i in np.asarray(slots).tolist()])

    # -- steps ------------------------------------------------------------------------------

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not np.issubdtype(actions.dtype, np.integer):
            raise ValueError(f"actions must be {self.num_envs} integers in [0, 5), got {actions!r}")
        e = self.engine
        rewards = np.zeros(self.num_envs)
        terms = np.zeros(self.num_envs, dtype=bool)
        truncs = np.zeros(self.num_envs, dtype=bool)
        infos: dict = {}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            reset = self._slots[self._autoreset]
            live = self._slots[~self._autoreset]
            if reset.size:
                self._reset_slots(reset)
        else:
            live = self._slots
        if live.size:
            e.step(live, actions[live])
            rewards[live] = e.reward[live]
            terms[live] = (e.outcome[live] == SUCCESS) | (e.outcome[live] == COLLISION)
            truncs[live] = e.outcome[live] == 3
        obs = e.obs.copy()
        infos = self._infos(self._slots)
        done = terms | truncs
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            ended = self._slots[done]
            infos["final_obs"] = np.where(done[:, None], obs, 0).astype(np.float32)
            infos["_final_obs"] = done.copy()
            infos["final_info"] = {k: v.copy() for k, v in infos.items() if k in INFO_KEYS}
            infos["_final_info"] = done.copy()
            self._reset_slots(ended)
            obs = e.obs.copy()
            infos.update({k: v for k, v in self._infos(self._slots).items() if k in INFO_KEYS})  # the new episodes
        self._autoreset = done
        return obs, rewards, terms, truncs, infos

    def _infos(self, slots) -> dict:
        e = self.engine
        oc = e.outcome[slots]
        out = {"is_success": oc == SUCCESS, "collision": oc == COLLISION, "path_length": e.path_length[slots],
               "steps": e.steps[slots], "x": e.x[slots], "y": e.y[slots], "heading": e.heading[slots],
               "task": e.task[slots], "world": e.world[slots]}  # fancy indexing: copies
        mask = np.ones(len(slots), dtype=bool)
        out.update({f"_{k}": mask for k in INFO_KEYS})
        return out

    def running(self) -> np.ndarray:
        """Which sub-envs are inside an episode (not waiting for their autoreset)."""
        return self.engine.outcome == RUNNING


def _reset_options(options) -> tuple:
    """(tasks, world, task) of a reset's ``options``, each None where not given; any other
    option is an error."""
    options = dict(options or {})
    tasks = options.pop("tasks", None)
    world = options.pop("world", None)
    task = options.pop("task", None)
    if options:
        raise ValueError(f"unknown reset options {sorted(options)} (known: world, task, tasks)")
    return tasks, world, task


def _as_dict(config) -> dict:
    if config is None:
        return {}
    if isinstance(config, dict):
        return dict(config)
    from ..core.config import to_dict

    return to_dict(config)


def _world(w, radius: float) -> World:
    if isinstance(w, (str, Path)):
        return load_world(w, robot_radius=radius)
    if isinstance(w, World):
        probs = world_problems(w, radius)
        if probs:
            raise WorldError("<world>", probs)
        return w
    raise TypeError(f"world must be a path or a World, got {type(w).__name__} (the vector env needs given worlds)")
