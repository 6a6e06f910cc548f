"""The DQN baseline: stable-baselines3's ``DQN("MlpPolicy")`` on the same environment.

It trains on the one training env (:func:`.learners.sb3_env.training_env`: the vector env of
``gymnasium.make_vec("qann/PioneerNav-v0")`` on the rollout engine, through SB3's ``VecEnv``
API). Same worlds, same tasks, same 4 motion actions, same stop rule (the env ends the episode at
the goal), same reward (eq. 4-5 with the configured terms); the observation is the continuous 10-d
one, scaled to [0, 1] as the Q-ANN sees it. The checkpoint kept is chosen by evaluations on the
rollout engine (all validation tasks at once) through :class:`DQNController`, the forward pass the
evaluation itself runs. Hyperparameters live in ``conf/dqn/default.yaml``
under SB3's own names, as rl-baselines3-zoo keeps them.

The model is saved as SB3's zip with a ``qann_meta.json`` inside (input scaling, network shape).
For evaluation we never unpickle it: :func:`load_policy` reads only the zip's ``policy.pth`` (a
torch state_dict, ``weights_only=True``) into a Q-network built from that JSON.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from .config import require
from .controllers import BatchPolicy, Controller
from .envs.config import N_MOTION_ACTIONS
from .errors import MissingInputError, QannError
from .observation import N_OBS, obs_bounds, scale
from .core.safezip import UNPICKLE_ERRORS, ZIP_ERRORS, ZipLimits, open_model_zip, read_member, reason, short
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
    eval_freq: int = 5_000  # env steps between the validation evaluations
    eval_tasks: int = 100  # validation tasks each evaluation runs (worlds interleaved); the best is kept
    n_envs: int = 1  # sub-envs of the training vector env (SB3 counts total_timesteps over all of them)
    hyperparams: dict[str, Any] = field(default_factory=_zoo_hyperparams)  # SB3's DQN(...) keyword arguments

    def check(self, prefix: str) -> None:
        require(self.total_timesteps >= 1, f"{prefix}.total_timesteps", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_freq >= 1, f"{prefix}.eval_freq", "must be >= 1")
        require(self.eval_tasks >= 1, f"{prefix}.eval_tasks", "must be >= 1")
        require(1 <= self.n_envs <= 256, f"{prefix}.n_envs", f"must be in [1, 256], got {self.n_envs}")
        allowed = {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
                   "gradient_steps", "target_update_interval", "exploration_fraction", "exploration_initial_eps",
                   "exploration_final_eps", "max_grad_norm", "policy_kwargs"}
        for k in self.hyperparams:
            require(k in allowed, f"{prefix}.hyperparams.{k}", f"not a DQN hyperparameter we pass (allowed: {sorted(allowed)})")
        pk = self.hyperparams.get("policy_kwargs", {}) or {}
        require(set(pk) <= {"net_arch"}, f"{prefix}.hyperparams.policy_kwargs", "only net_arch is supported")
        arch, key = pk.get("net_arch", [64, 64]), f"{prefix}.hyperparams.policy_kwargs.net_arch"
        # what load_policy accepts, so that no config trains a file the loader then refuses
        require(isinstance(arch, (list, tuple)) and 1 <= len(arch) <= MAX_LAYERS
                and all(type(u) is int and 1 <= u <= MAX_WIDTH for u in arch), key,
                f"must be 1 to {MAX_LAYERS} integers in [1, {MAX_WIDTH}], got {str(arch)[:60]}")
        require(n_params(list(arch)) <= MAX_PARAMS, key,
                f"{n_params(list(arch)):,} parameters, over the limit of {MAX_PARAMS:,}")


def net_arch(cfg: DQNConfig) -> list[int]:
    return list((cfg.hyperparams.get("policy_kwargs") or {}).get("net_arch", [64, 64]))


def train_dqn(worlds, env_cfg, reward_cfg, cfg: DQNConfig, progress: bool = False, validation=None, seed: int = 0):
    """Train SB3's DQN; every ``cfg.eval_freq`` steps the greedy policy runs on (at most
    ``cfg.eval_tasks`` of) the ``validation`` worlds' tasks (the training worlds' when None), all
    at once on the batched rollout engine, through :class:`DQNController` (the float64 forward
    pass the evaluation uses); the policy of the best success rate (ties: the later) is the one
    kept. Returns the model (the kept weights in its policy), the evaluation curve, the kept step
    and the wall time."""
    import copy

    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    from .controllers import run_episodes
    from .envs.engine import RolloutEngine
    from .learners.sb3_env import training_env

    deterministic_torch()
    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    low, high = obs_bounds(env_cfg.sonar, worlds)
    env = training_env(worlds, ecfg, reward_cfg, cfg.n_envs, low, high)
    selection = validation or worlds
    eval_tasks = task_cycle(selection)[: cfg.eval_tasks]
    engine = RolloutEngine(selection, ecfg, reward_cfg, n_slots=len(eval_tasks))
    s = ecfg.sonar
    noisy = s.noise_std > 0 or s.dropout > 0
    every = max(1, cfg.eval_freq // cfg.n_envs)  # callback calls are vector steps of n_envs env steps
    hp = dict(cfg.hyperparams)
    hp["policy_kwargs"] = {"net_arch": net_arch(cfg), "optimizer_kwargs": {"foreach": True}}
    model = DQN("MlpPolicy", env, device="cpu", seed=seed, verbose=0, **hp)
    _lean_policy_calls(model.policy)
    kept = {"success": -1.0, "timestep": cfg.total_timesteps, "state": None}  # no evaluation: the final weights
    curve: list[dict] = []

    class EngineEval(BaseCallback):
        """EvalCallback's schedule (every eval_freq calls) and figures, on the engine."""

        def _on_step(self) -> bool:
            if self.n_calls % every:
                return True
            ctl = DQNController(self.model.policy, env_cfg.goal_radius, low, high)
            seeds = [int(np.random.SeedSequence([seed, 13, len(curve), w, t]).generate_state(1)[0]) if noisy else None
                     for w, t in eval_tasks]
            res = run_episodes(engine, ctl, [(w, t, sd) for (w, t), sd in zip(eval_tasks, seeds)])
            rate = float(np.mean([r.success for r in res]))
            curve.append({"timestep": int(self.num_timesteps), "mean_reward": float(np.mean([r.reward for r in res])),
                          "mean_length": float(np.mean([r.steps for r in res])), "success_rate": rate})
            if rate >= kept["success"]:
                kept.update(success=rate, timestep=int(self.num_timesteps),
                            state=copy.deepcopy(self.model.policy.state_dict()))
            return True

    start = time.perf_counter()
    model.learn(total_timesteps=cfg.total_timesteps, callback=EngineEval(), progress_bar=progress)
    wall = time.perf_counter() - start
    if kept["state"] is not None:
        model.policy.load_state_dict(kept["state"])
    return model, curve, kept["timestep"], wall


def _lean_policy_calls(policy) -> None:
    """SB3's per-step overhead, trimmed without changing a number: ``predict`` (one call per env
    step) goes straight to the Q-network with the same torch operations (float32 input, the
    ``Flatten`` extractor a no-op on ``[n, 10]``, the argmax), and ``set_training_mode`` skips
    the walk over every module when the mode is already set (SB3 sets it on every ``predict`` and
    every ``train``). Instance attributes only: the saved zip names SB3's own ``DQNPolicy``."""
    import torch as th

    q_net = policy.q_net
    mode = {"training": None}
    full_set = policy.set_training_mode

    def set_training_mode(training: bool) -> None:
        if mode["training"] is not training:
            full_set(training)
            mode["training"] = training

    def predict(observation, state=None, episode_start=None, deterministic=False):
        set_training_mode(False)
        obs = np.asarray(observation)
        if obs.ndim != 2 or obs.shape[1] != N_OBS:
            raise ValueError(f"the DQN expects observations [n, {N_OBS}], got shape {obs.shape}")
        with th.no_grad():
            actions = q_net.q_net(th.as_tensor(obs, dtype=th.float32)).argmax(dim=1).reshape(-1)
        return actions.numpy(), state

    policy.set_training_mode = set_training_mode
    policy.predict = predict


META_NAME = "qann_meta.json"
META_FORMAT = "qann-dqn/1"


# SB3 stores these for resuming training; they hold wall-clock times (the Monitor's episode
# times, the start time), so they are left out of the saved zip: the same training gives the
# same bytes. DQN.load still reads the zip (a later .learn() starts them afresh).
TIME_DEPENDENT = ("ep_info_buffer", "ep_success_buffer", "start_time")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ADDRESS = re.compile(rb" at 0x[0-9a-f]+")
HOST_OS = re.compile(rb"^- OS: .*$", re.MULTILINE)  # system_info.txt's kernel build: differs from host to host


def save_dqn(model, path: str | Path, input_low, input_high, arch: list[int]) -> None:
    """SB3's zip, plus ``qann_meta.json`` inside it: the input scaling and the network shape, so
    that :func:`load_policy` rebuilds the Q-network without unpickling anything. Written with
    fixed member timestamps and without SB3's wall-clock fields, so it is reproducible."""
    from .io import atomic_write_bytes

    raw = io.BytesIO()
    model.save(raw, exclude=list(TIME_DEPENDENT))
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(raw.getvalue())) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        # SB3's ``data`` JSON also holds human-readable reprs of the policy class's functions,
        # with their memory addresses ("<function ... at 0x7f...>"): informational only (loading
        # reads the ":serialized:" entries), and dropped so that the bytes do not vary.
        # And system_info.txt names the host's kernel build (the rest, the library versions, stays).
        clean = {"data": lambda b: ADDRESS.sub(b"", b), "system_info.txt": lambda b: HOST_OS.sub(b"- OS: Linux", b)}
        members = [(i.filename, clean.get(i.filename, lambda b: b)(src.read(i))) for i in src.infolist()]
        members.append((META_NAME, json.dumps({"format": META_FORMAT, "input_low": list(map(float, input_low)),
                                               "input_high": list(map(float, input_high)),
                                               "net_arch": list(arch)}).encode()))
        for name, data in members:
            dst.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data, compress_type=zipfile.ZIP_DEFLATED)
    atomic_write_bytes(path, out.getvalue())


class DQNFileError(QannError, ValueError):
    """A DQN zip is truncated, altered or does not match the configured network."""


MAX_LAYERS = 8  # hidden layers a DQN file's net_arch may declare
MAX_WIDTH = 4096  # units per hidden layer
MAX_PARAMS = 2_000_000  # weights and biases of one Q-network (the project's [64, 64]: 5,060)
MAX_META = 1 << 16  # [bytes] qann_meta.json (the project's: about 200)
PTH_OVERHEAD = 1 << 16  # [bytes] a torch file's pickle, record headers and alignment beside its tensors


def n_params(arch: list[int]) -> int:
    """Weights and biases of the 10-...-4 Q-network of hidden sizes ``arch``."""
    dims = [N_OBS, *arch, N_MOTION_ACTIONS]
    return sum(i * o + o for i, o in zip(dims, dims[1:]))


def policy_bytes(params: int) -> int:
    """[bytes] The most a ``policy.pth`` of two such networks (q_net, q_net_target) may hold: 8
    bytes a parameter (float64; SB3 saves float32) plus :data:`PTH_OVERHEAD`."""
    return 2 * params * 8 + PTH_OVERHEAD


# The zip: SB3's 6 members and ours; policy.optimizer.pth (Adam's two moments of q_net) is as large as
# policy.pth, and the rest (SB3's ``data`` JSON, versions) a few KB. Every member is checked against
# the largest architecture allowed; policy.pth then against the one qann_meta.json declares.
DQN_LIMITS = ZipLimits(members=64, member=policy_bytes(MAX_PARAMS), total=4 * policy_bytes(MAX_PARAMS) + (1 << 20),
                       why=f" (the largest net_arch a DQN file may declare: {MAX_PARAMS:,} parameters)")
# policy.pth, itself torch's zip: 2 networks x 2 tensors a layer, plus 6 records
POLICY_MEMBERS = 2 * 2 * (MAX_LAYERS + 1) + 6


def load_policy(path: str | Path):
    """The trained Q-network and its input bounds from the zip, reading only ``qann_meta.json``
    and ``policy.pth`` (a torch state_dict, ``weights_only=True``); SB3's ``DQN.load`` would
    unpickle the zip's ``data``. Each is read only once its declared size is within bounds: the
    zip's directory and members within :data:`DQN_LIMITS`, the JSON (checked field by field) at
    most :data:`MAX_META` bytes, ``policy.pth`` at most the size of the architecture it declares;
    its tensors' shapes are checked against that architecture before the policy is built. Any
    problem is a :class:`DQNFileError` naming the file and the field or limit."""
    from stable_baselines3.dqn.policies import DQNPolicy

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such DQN model file")
    where = str(path)
    try:
        with open_model_zip(path, where, DQN_LIMITS, DQNFileError) as zf:
            arch, low, high = _read_meta(path, read_member(zf, META_NAME, MAX_META, where, DQNFileError))
            params = n_params(arch)
            limit = policy_bytes(params)
            blob = read_member(zf, "policy.pth", limit, where, DQNFileError,
                               f" for net_arch {arch} (2 x {params:,} parameters x 8 bytes + {PTH_OVERHEAD:,})")
        state = _read_state(path, blob, limit)
    except KeyError as exc:  # a member is missing
        raise DQNFileError(f"{path}: not a DQN zip saved by this project ({str(exc.args[0])[:100]})") from None
    except ZIP_ERRORS as exc:
        raise DQNFileError(f"{path}: unreadable DQN model file, truncated or altered ({reason(exc)})") from None
    _check_state(path, state, arch)
    policy = DQNPolicy(spaces.Box(0.0, 1.0, shape=(N_OBS,), dtype=np.float32), spaces.Discrete(N_MOTION_ACTIONS),
                       lr_schedule=lambda _: 0.0, net_arch=arch)
    policy.load_state_dict(state)
    policy.set_training_mode(False)
    return policy, low, high


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``json.loads``'s object hook: a key given twice is an error (json would keep the last)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {short(k)}")
        out[k] = v
    return out


def _read_meta(path: Path, raw: bytes) -> tuple[list[int], list[float], list[float]]:
    """(net_arch, input_low, input_high) of ``qann_meta.json``, every field checked: its format,
    1 to :data:`MAX_WIDTH` units in at most :data:`MAX_LAYERS` layers and :data:`MAX_PARAMS`
    parameters, and 10 finite bounds a side with high > low (the input scaling divides by
    high - low)."""
    where = f"{path}: {META_NAME}"
    try:
        meta = json.loads(raw, object_pairs_hook=_no_duplicates)
    except (ValueError, RecursionError) as exc:  # not JSON, not UTF-8, a 5000-digit number, nested too deep
        raise DQNFileError(f"{where}: not valid JSON ({reason(exc)})") from None
    if not isinstance(meta, dict):
        raise DQNFileError(f"{where}: must be a JSON object, got {type(meta).__name__}")
    if meta.get("format") != META_FORMAT:
        raise DQNFileError(f"{where}: format is {short(meta.get('format'))}, expected {META_FORMAT!r}")
    arch = meta.get("net_arch")
    if not isinstance(arch, list) or len(arch) > MAX_LAYERS:
        raise DQNFileError(f"{where}: net_arch must be a list of at most {MAX_LAYERS} layer sizes, got {short(arch)}")
    for k, units in enumerate(arch):
        if type(units) is not int or not 1 <= units <= MAX_WIDTH:
            raise DQNFileError(f"{where}: net_arch[{k}] is {short(units)}, expected an integer in [1, {MAX_WIDTH}]")
    params = n_params(arch)
    if params > MAX_PARAMS:
        raise DQNFileError(f"{where}: net_arch {arch} has {params:,} parameters, over the limit of {MAX_PARAMS:,}")
    low, high = (_bounds(where, meta.get(key), key) for key in ("input_low", "input_high"))
    for i in range(N_OBS):
        if not (high[i] > low[i] and math.isfinite(high[i] - low[i])):
            raise DQNFileError(f"{where}: input_high[{i}] = {high[i]:g} is not above input_low[{i}] = {low[i]:g}: "
                               "the input scaling divides by their difference")
    return arch, low, high


def _bounds(where: str, values, key: str) -> list[float]:
    """An input bound: a list of :data:`N_OBS` finite numbers."""
    if not isinstance(values, list) or len(values) != N_OBS:
        raise DQNFileError(f"{where}: {key} must be a list of {N_OBS} numbers, got {short(values)}")
    for i, v in enumerate(values):
        if not _finite(v):
            raise DQNFileError(f"{where}: {key}[{i}] is {short(v)}, expected a finite number")
    return [float(v) for v in values]


def _finite(value) -> bool:
    """A JSON number that a float holds finite (not a bool, not an integer of 400 digits)."""
    try:
        return type(value) in (int, float) and math.isfinite(value)
    except OverflowError:  # an integer beyond a float's range
        return False


def _read_state(path: Path, blob: bytes, limit: int) -> dict:
    """``policy.pth``'s state dict: torch's zip, its declared sizes within ``limit`` [bytes] and
    every record's CRC good, before torch reads it with ``weights_only=True``."""
    import torch

    where = f"{path}: policy.pth"
    if blob[:2] != b"PK":  # torch's legacy format or another file: only a zip's sizes can be checked first
        raise DQNFileError(f"{where}: not a zip archive (torch's format), so it is never unpickled")
    with open_model_zip(blob, where, ZipLimits(POLICY_MEMBERS, limit, limit), DQNFileError) as zf:
        for info in zf.infolist():  # torch's reader does not check the CRCs: zipfile does, on reading
            zf.read(info)
    try:
        return torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise DQNFileError(f"{path}: not a DQN saved by this project: its policy.pth holds pickled objects other "
                           "than weights, which are never unpickled") from None
    except UNPICKLE_ERRORS as exc:
        raise DQNFileError(f"{where}: unreadable, truncated or altered ({reason(exc)})") from None


def _check_state(path: Path, state, arch: list[int]) -> None:
    """``state`` against the state dict of ``DQNPolicy(net_arch=arch)``: q_net and q_net_target,
    each SB3's ``nn.Sequential`` of Linear layers (at 0, 2, 4 ...) and ReLUs; finite float tensors."""
    import torch

    where = f"{path}: policy.pth"
    if not isinstance(state, dict):
        raise DQNFileError(f"{where}: not a state dict ({type(state).__name__})")
    dims = [N_OBS, *arch, N_MOTION_ACTIONS]
    expected = {}
    for net in ("q_net", "q_net_target"):
        for k, (n_in, n_out) in enumerate(zip(dims, dims[1:])):
            expected[f"{net}.q_net.{2 * k}.weight"] = (n_out, n_in)
            expected[f"{net}.q_net.{2 * k}.bias"] = (n_out,)
    missing, extra = sorted(set(expected) - set(state), key=str), sorted(set(state) - set(expected), key=str)
    if missing or extra:
        raise DQNFileError(f"{where}: does not match net_arch {arch}: lacks {short(missing)}, has unknown "
                           f"{short(extra)}")
    for key, shape in expected.items():
        v = state[key]
        if not (isinstance(v, torch.Tensor) and v.layout == torch.strided and v.is_floating_point()):
            raise DQNFileError(f"{where}: {key} is not a float tensor")
        if tuple(v.shape) != shape:
            raise DQNFileError(f"{where}: {key} has shape {tuple(v.shape)}, expected {shape} for net_arch {arch}")
        bad = (~torch.isfinite(v)).nonzero()
        if len(bad):
            raise DQNFileError(f"{where}: {key}[{', '.join(map(str, bad[0].tolist()))}] holds non-finite values "
                               f"({float(v[tuple(bad[0])]):g})")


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

    def batch(self, n_slots: int) -> "DQNBatch":
        return DQNBatch(self)


class DQNBatch(BatchPolicy):
    """The Q-network on a batch (matrix products; their sums round in another order than the
    one-at-a-time forward pass, so an exact near-tie of two Q-values can go the other way)."""

    def __init__(self, ctl: DQNController):
        self.c = ctl

    def motion_actions(self, obs, slots):
        x = scale(obs, self.c.low, self.c.span)
        for k, (w, b) in enumerate(self.c.weights):
            x = x @ w.T + b
            if k < len(self.c.weights) - 1:
                x = np.maximum(x, 0.0)
        return np.argmax(x, axis=1)
