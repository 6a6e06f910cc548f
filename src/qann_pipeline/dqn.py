"""The DQN baseline: stable-baselines3's ``DQN("MlpPolicy")`` on the same environment.

Same worlds, same tasks, same 4 motion actions, same stop rule (the env ends the episode at the
goal), same reward (eq. 4-5 with the configured terms); the observation is the continuous 10-d
one, scaled to [0, 1] as the Q-ANN sees it. Hyperparameters live in ``conf/dqn/default.yaml``
under SB3's own names, as rl-baselines3-zoo keeps them.

The model is saved as SB3's zip with a ``qann_meta.json`` inside (input scaling, network shape).
For evaluation we never unpickle it: :func:`load_policy` reads only the zip's ``policy.pth`` (a
torch state_dict, ``weights_only=True``) into a Q-network built from that JSON.
"""

from __future__ import annotations

import io
import re
import tempfile
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import require
from .controllers import Controller
from .envs.config import N_MOTION_ACTIONS
from .errors import MissingInputError, QannError
from .observation import N_OBS, obs_bounds, scale
from .reproducible import deterministic_torch
from .worlds import task_cycle


def _zoo_hyperparams() -> dict[str, Any]:
    """conf/dqn/default.yaml's hyperparams (rl-baselines3-zoo's LunarLander entry; a test checks
    that the two agree)."""
    return {"learning_rate": 0.00063, "buffer_size": 50000, "learning_starts": 1000, "batch_size": 128,
            "gamma": 0.99, "train_freq": 4, "gradient_steps": 1, "target_update_interval": 250,
            "exploration_fraction": 0.12, "exploration_initial_eps": 1.0, "exploration_final_eps": 0.05,
            "policy_kwargs": {"net_arch": [64, 64]}}


@dataclass(frozen=True)
class DQNConfig:
    total_timesteps: int = 50_000  # env steps of training per seed (see conf/dqn/default.yaml)
    max_steps: int = 500  # per training episode (time-outs bootstrap: SB3 handles truncation)
    eval_freq: int = 5_000  # env steps between EvalCallback evaluations
    eval_tasks: int = 100  # validation tasks the EvalCallback runs (worlds interleaved); the best is kept
    hyperparams: dict[str, Any] = field(default_factory=_zoo_hyperparams)  # SB3's DQN(...) keyword arguments

    def check(self, prefix: str) -> None:
        require(self.total_timesteps >= 1, f"{prefix}.total_timesteps", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_freq >= 1, f"{prefix}.eval_freq", "must be >= 1")
        require(self.eval_tasks >= 1, f"{prefix}.eval_tasks", "must be >= 1")
        allowed = {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
                   "gradient_steps", "target_update_interval", "exploration_fraction", "exploration_initial_eps",
                   "exploration_final_eps", "max_grad_norm", "policy_kwargs"}
        for k in self.hyperparams:
            require(k in allowed, f"{prefix}.hyperparams.{k}", f"not a DQN hyperparameter we pass (allowed: {sorted(allowed)})")
        pk = self.hyperparams.get("policy_kwargs", {}) or {}
        require(set(pk) <= {"net_arch"}, f"{prefix}.hyperparams.policy_kwargs", "only net_arch is supported")


def net_arch(cfg: DQNConfig) -> list[int]:
    return list((cfg.hyperparams.get("policy_kwargs") or {}).get("net_arch", [64, 64]))


class TrainingTasksEnv(gym.Env):
    """The training worlds' tasks as one env for SB3: each reset runs the next task in a
    round-robin over worlds and tasks; 4 motion actions; observations scaled to [0, 1]."""

    metadata = {"render_modes": []}

    def __init__(self, worlds, env_cfg, reward_cfg, tasks: list[tuple[int, int]] | None = None):
        from .envs import PioneerNavEnv

        self.envs = [PioneerNavEnv(world=w, config=env_cfg, reward=reward_cfg) for w in worlds]
        self.tasks = tasks if tasks is not None else task_cycle(worlds)
        self._next = 0
        low, high = obs_bounds(env_cfg.sonar, worlds)
        self.low = np.array(low, dtype=np.float32)
        self.span = np.array(high, dtype=np.float32) - self.low
        self.observation_space = spaces.Box(0.0, 1.0, shape=(10,), dtype=np.float32)
        self.action_space = spaces.Discrete(N_MOTION_ACTIONS)
        self._env = self.envs[0]

    def _scale(self, obs):
        return scale(obs, self.low, self.span).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            for k, env in enumerate(self.envs):
                env.reset(seed=seed + k)
        w, t = self.tasks[self._next % len(self.tasks)]
        self._next += 1
        self._env = self.envs[w]
        obs, info = self._env.reset(options={"task": t})
        return self._scale(obs), info

    def step(self, action):
        obs, r, term, trunc, info = self._env.step(int(action))
        return self._scale(obs), r, term, trunc, info


def train_dqn(worlds, env_cfg, reward_cfg, cfg: DQNConfig, progress: bool = False, validation=None, seed: int = 0):
    """Train SB3's DQN; an EvalCallback every ``cfg.eval_freq`` steps runs the greedy policy on
    (at most ``cfg.eval_tasks`` of) the ``validation`` worlds' tasks (the training worlds' when
    None), and the policy of the best success rate (ties: the later) is the one kept. Returns the
    model (the kept weights in its policy), the evaluation curve, the kept step and the wall time."""
    import copy

    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
    from stable_baselines3.common.monitor import Monitor

    deterministic_torch()
    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    env = Monitor(TrainingTasksEnv(worlds, ecfg, reward_cfg))
    selection = validation or worlds
    eval_tasks = task_cycle(selection)[: cfg.eval_tasks]
    eval_env = Monitor(TrainingTasksEnv(selection, ecfg, reward_cfg, tasks=eval_tasks))
    eval_env.reset(seed=seed + 1)  # seeds the eval worlds' generators (sonar noise, if any)
    hp = dict(cfg.hyperparams)
    hp["policy_kwargs"] = {"net_arch": net_arch(cfg)}
    model = DQN("MlpPolicy", env, device="cpu", seed=seed, verbose=0, **hp)
    kept = {"success": -1.0, "timestep": cfg.total_timesteps, "state": None}  # no evaluation: the final weights

    class KeepBest(BaseCallback):
        def _on_step(self) -> bool:
            succ = self.parent.evaluations_successes[-1] if self.parent.evaluations_successes else []
            rate = float(np.mean(succ)) if len(succ) else -1.0
            if rate >= kept["success"]:
                kept.update(success=rate, timestep=int(self.num_timesteps),
                            state=copy.deepcopy(self.model.policy.state_dict()))
            return True

    with tempfile.TemporaryDirectory() as log_dir:  # EvalCallback keeps its history only with a log path
        callback = EvalCallback(eval_env, n_eval_episodes=len(eval_tasks), eval_freq=cfg.eval_freq,
                                deterministic=True, log_path=log_dir, best_model_save_path=None, verbose=0,
                                callback_after_eval=KeepBest())
        start = time.perf_counter()
        model.learn(total_timesteps=cfg.total_timesteps, callback=callback, progress_bar=progress)
        wall = time.perf_counter() - start
    if kept["state"] is not None:
        model.policy.load_state_dict(kept["state"])
    curve = []
    for k, ts in enumerate(callback.evaluations_timesteps):
        succ = callback.evaluations_successes[k] if k < len(callback.evaluations_successes) else []
        curve.append({"timestep": int(ts), "mean_reward": float(np.mean(callback.evaluations_results[k])),
                      "mean_length": float(np.mean(callback.evaluations_length[k])),
                      "success_rate": float(np.mean(succ)) if len(succ) else None})
    return model, curve, kept["timestep"], wall


META_NAME = "qann_meta.json"


# SB3 stores these for resuming training; they hold wall-clock times (the Monitor's episode
# times, the start time), so they are left out of the saved zip: the same training gives the
# same bytes. DQN.load still reads the zip (a later .learn() starts them afresh).
TIME_DEPENDENT = ("ep_info_buffer", "ep_success_buffer", "start_time")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ADDRESS = re.compile(rb" at 0x[0-9a-f]+")


def save_dqn(model, path: str | Path, input_low, input_high, arch: list[int]) -> None:
    """SB3's zip, plus ``qann_meta.json`` inside it: the input scaling and the network shape, so
    that :func:`load_policy` rebuilds the Q-network without unpickling anything. Written with
    fixed member timestamps and without SB3's wall-clock fields, so it is reproducible."""
    import json

    from .io import atomic_write_bytes

    raw = io.BytesIO()
    model.save(raw, exclude=list(TIME_DEPENDENT))
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(raw.getvalue())) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        # SB3's ``data`` JSON also holds human-readable reprs of the policy class's functions,
        # with their memory addresses ("<function ... at 0x7f...>"): informational only (loading
        # reads the ":serialized:" entries), and dropped so that the bytes do not vary.
        members = [(i.filename, ADDRESS.sub(b"", src.read(i)) if i.filename == "data" else src.read(i))
                   for i in src.infolist()]
        members.append((META_NAME, json.dumps({"format": "qann-dqn/1", "input_low": list(map(float, input_low)),
                                               "input_high": list(map(float, input_high)),
                                               "net_arch": list(arch)}).encode()))
        for name, data in members:
            dst.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data, compress_type=zipfile.ZIP_DEFLATED)
    atomic_write_bytes(path, out.getvalue())


class DQNFileError(QannError, ValueError):
    """A DQN zip is truncated, altered or does not match the configured network."""


def load_policy(path: str | Path):
    """The trained Q-network and its input bounds from the zip, reading only ``policy.pth``
    (a torch state_dict, ``weights_only=True``) and ``qann_meta.json``; SB3's ``DQN.load`` would
    unpickle the zip's ``data``."""
    import json
    import pickle

    import torch
    from stable_baselines3.dqn.policies import DQNPolicy

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such DQN model file")
    try:
        with zipfile.ZipFile(path) as zf:
            blob = zf.read("policy.pth")
            meta = json.loads(zf.read(META_NAME))
        state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise DQNFileError(f"{path}: not a DQN saved by this project: its policy.pth holds pickled objects other "
                           "than weights, which are never unpickled") from None
    except KeyError as exc:  # a member is missing
        raise DQNFileError(f"{path}: not a DQN zip saved by this project ({exc.args[0]})") from None
    except (zipfile.BadZipFile, json.JSONDecodeError, RuntimeError, EOFError, OSError, ValueError) as exc:
        raise DQNFileError(f"{path}: unreadable DQN model file, truncated or altered ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from None
    try:
        arch = [int(n) for n in meta["net_arch"]]
        low, high = [float(v) for v in meta["input_low"]], [float(v) for v in meta["input_high"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise DQNFileError(f"{path}: {META_NAME} is malformed ({type(exc).__name__}: {exc})") from None
    if len(low) != N_OBS or len(high) != N_OBS:
        raise DQNFileError(f"{path}: {META_NAME}: input bounds must have {N_OBS} values")
    policy = DQNPolicy(spaces.Box(0.0, 1.0, shape=(N_OBS,), dtype=np.float32), spaces.Discrete(N_MOTION_ACTIONS),
                       lr_schedule=lambda _: 0.0, net_arch=arch)
    try:
        policy.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError) as exc:
        raise DQNFileError(f"{path}: policy.pth does not match net_arch {arch} ({type(exc).__name__})") from None
    policy.set_training_mode(False)
    return policy, low, high


class DQNController(Controller):
    """Greedy on the DQN's Q-network (numpy forward pass), observations scaled as in training."""

    name = "dqn"

    def __init__(self, policy, goal_radius: float, input_low, input_high):
        """``policy``, ``input_low``, ``input_high`` as :func:`load_policy` returns them."""
        super().__init__(goal_radius)
        layers = [m for m in policy.q_net.q_net if hasattr(m, "weight")]
        self.weights = [(m.weight.detach().numpy().astype(np.float64), m.bias.detach().numpy().astype(np.float64))
                        for m in layers]
        self.low = np.asarray(input_low, dtype=np.float64)
        self.span = np.asarray(input_high, dtype=np.float64) - self.low

    def q_values(self, obs) -> np.ndarray:
        x = scale(np.asarray(obs, dtype=np.float64), self.low, self.span)
        for k, (w, b) in enumerate(self.weights):
            x = w @ x + b
            if k < len(self.weights) - 1:
                x = np.maximum(x, 0.0)  # SB3's default activation: ReLU
        return x

    def motion_action(self, obs) -> int:
        return int(np.argmax(self.q_values(obs)))
