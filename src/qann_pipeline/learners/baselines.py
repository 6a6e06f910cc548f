"""Further deep-RL baselines: any of stable-baselines3's DQN, PPO and A2C, or sb3-contrib's QR-DQN, by config.

``baselines`` in the config maps a name to a :class:`BaselineConfig` (``conf/baseline/``, in the
manner of rl-baselines3-zoo's hyperparameter files: ``algo`` and SB3's own keyword arguments).
Each is trained once per training seed on the one training env the DQN uses
(:func:`.sb3_env.training_env`: the rollout engine's vector env, the 4 motion actions and the
observation scaled to [0, 1] as gymnasium wrappers), evaluated every ``eval_freq`` env steps on
the validation tasks on the rollout engine (greedy, through the same numpy forward pass the
evaluation runs), and the weights of the best validation success (ties: the later) are kept.
``algo: dqn`` goes through :func:`.dqn.train_dqn`, the pipeline's DQN trainer itself.

The file is SB3's zip (``model.save``, made reproducible as the DQN's is) with a ``qann_meta.json``
of plain values: the algorithm, the activation, the input scaling. :func:`load_baseline` reads only
that JSON and ``policy.pth`` (``weights_only=True``, every size checked first, by
:mod:`.sb3_models`' reader), never SB3's pickled ``data``: the file also opens with
``PPO.load`` for anyone who trusts it.
"""

from __future__ import annotations

import copy
import io
import json
import re
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core.config import require
from ..core.errors import MissingInputError
from ..core.reproducible import deterministic_torch
from ..core.safezip import ZIP_ERRORS, open_model_zip, read_member, reason
from ..core.seeds import int_seed
from ..core.selection import BestKeeper
from ..envs.config import N_MOTION_ACTIONS
from ..envs.observation import N_OBS, obs_bounds, scale
from .sb3_models import SB3PolicyController

ALGOS = ("dqn", "ppo", "a2c", "qrdqn")
LABELS = {"dqn": "DQN", "ppo": "PPO", "a2c": "A2C", "qrdqn": "QR-DQN"}
ACTIVATION = {"dqn": "relu", "ppo": "tanh", "a2c": "tanh", "qrdqn": "relu"}  # SB3's MlpPolicy defaults
META_NAME = "qann_meta.json"
META_FORMAT = "qann-sb3-baseline/1"
MAX_META = 1 << 16
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ADDRESS = re.compile(rb" at 0x[0-9a-f]+")
HOST_OS = re.compile(rb"^- OS: .*$", re.MULTILINE)
# SB3's keyword arguments a baseline may set, per algorithm (policy_kwargs: net_arch only)
ALLOWED = {
    "dqn": {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
            "gradient_steps", "target_update_interval", "exploration_fraction", "exploration_initial_eps",
            "exploration_final_eps", "max_grad_norm", "policy_kwargs"},
    "ppo": {"learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "ent_coef",
            "vf_coef", "max_grad_norm", "normalize_advantage", "target_kl", "policy_kwargs"},
    "a2c": {"learning_rate", "n_steps", "gamma", "gae_lambda", "ent_coef", "vf_coef", "max_grad_norm",
            "rms_prop_eps", "use_rms_prop", "normalize_advantage", "policy_kwargs"},
}
ALLOWED["qrdqn"] = ALLOWED["dqn"]  # sb3-contrib's QR-DQN takes DQN's, and n_quantiles in policy_kwargs
MAX_QUANTILES = 1024
MAX_LAYERS, MAX_WIDTH = 8, 4096


@dataclass(frozen=True)
class BaselineConfig:
    """One baseline: an SB3 algorithm, its budget and selection schedule, its hyperparameters."""

    algo: str = "ppo"  # dqn | ppo | a2c (SB3's MlpPolicy) | qrdqn (sb3-contrib's)
    total_timesteps: int = 100_000  # env steps of training per seed
    max_steps: int = 500  # per training episode
    eval_freq: int = 5_000  # env steps between the validation evaluations (the best is kept)
    eval_tasks: int = 100  # validation tasks each evaluation runs (worlds interleaved)
    n_envs: int = 1  # sub-envs of the training vector env (SB3 counts total_timesteps over all of them)
    hyperparams: dict[str, Any] = field(default_factory=dict)  # SB3's <ALGO>(...) keyword arguments

    def check(self, prefix: str) -> None:
        require(self.algo in ALGOS, f"{prefix}.algo", f"one of {', '.join(ALGOS)}, got {self.algo!r}")
        require(self.total_timesteps >= 1, f"{prefix}.total_timesteps", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_freq >= 1, f"{prefix}.eval_freq", "must be >= 1")
        require(self.eval_tasks >= 1, f"{prefix}.eval_tasks", "must be >= 1")
        require(1 <= self.n_envs <= 256, f"{prefix}.n_envs", f"must be in [1, 256], got {self.n_envs}")
        allowed = ALLOWED[self.algo]
        for k in self.hyperparams:
            require(k in allowed, f"{prefix}.hyperparams.{k}",
                    f"not a {self.algo.upper()} hyperparameter we pass (allowed: {sorted(allowed)})")
        pk = self.hyperparams.get("policy_kwargs", {}) or {}
        keys = {"net_arch", "n_quantiles"} if self.algo == "qrdqn" else {"net_arch"}
        require(isinstance(pk, dict) and set(pk) <= keys, f"{prefix}.hyperparams.policy_kwargs",
                f"only {' and '.join(sorted(keys))} supported")
        q = pk.get("n_quantiles", 200)
        require(type(q) is int and 1 <= q <= MAX_QUANTILES, f"{prefix}.hyperparams.policy_kwargs.n_quantiles",
                f"must be an integer in [1, {MAX_QUANTILES}], got {q!r}")
        arch = pk.get("net_arch", [64, 64])
        require(isinstance(arch, (list, tuple)) and 1 <= len(arch) <= MAX_LAYERS
                and all(type(u) is int and 1 <= u <= MAX_WIDTH for u in arch),
                f"{prefix}.hyperparams.policy_kwargs.net_arch",
                f"must be 1 to {MAX_LAYERS} integers in [1, {MAX_WIDTH}], got {str(arch)[:60]}")
        if self.algo in ("ppo", "a2c"):
            n_steps = int(self.hyperparams.get("n_steps", 2048 if self.algo == "ppo" else 5))
            least = 2 if self.algo == "ppo" else 1  # PPO's advantage normalisation needs two steps
            require(n_steps >= least, f"{prefix}.hyperparams.n_steps", f"must be >= {least}")
            if self.algo == "ppo" and "batch_size" in self.hyperparams:
                require(1 < int(self.hyperparams["batch_size"]) <= n_steps * self.n_envs,
                        f"{prefix}.hyperparams.batch_size", f"must be in [2, n_steps x n_envs = {n_steps * self.n_envs}]")


def check_baselines(baselines: dict, taken) -> dict[str, BaselineConfig]:
    """``baselines`` (name -> mapping) as validated configs; a name must be a plain identifier and
    not a method's or a model folder's (``taken``)."""
    from ..core.config import ConfigError, from_mapping

    if not isinstance(baselines, dict):
        raise ConfigError(f"baselines: expected a mapping of name -> baseline, got {type(baselines).__name__}")
    out = {}
    for name, value in baselines.items():
        if not (isinstance(name, str) and re.fullmatch(r"[a-z][a-z0-9_]{0,31}", name)):
            raise ConfigError(f"baselines.{name}: a baseline's name is lower-case letters, digits and _ (at most 32)")
        if name in taken:
            raise ConfigError(f"baselines.{name}: the name is a built-in method's or model folder's; choose another")
        out[name] = value if isinstance(value, BaselineConfig) else from_mapping(BaselineConfig, value or {},
                                                                                 f"baselines.{name}")
    return out


def baselines_section(cfg) -> dict:
    """The ``baselines`` section of a config mapping or a validated PipelineConfig ({} when none)."""
    raw = cfg.get("baselines") if isinstance(cfg, dict) else getattr(cfg, "baselines", None)
    return raw or {}


def net_arch(cfg: BaselineConfig) -> list[int]:
    return list((cfg.hyperparams.get("policy_kwargs") or {}).get("net_arch", [64, 64]))


# -- training ---------------------------------------------------------------------------------


def train_baseline(worlds, env_cfg, reward_cfg, cfg: BaselineConfig, validation=None, seed: int = 0,
                   progress: bool = False, label: str | None = None):
    """Train baseline ``cfg`` on ``worlds``' tasks; returns (the SB3 model with the kept weights
    in its policy, the validation curve, the kept step, the wall time [s]). ``progress``: SB3's
    bar; ``label``: a progress line per validation evaluation instead."""
    if cfg.algo == "dqn":
        from .dqn import DQNConfig, train_dqn

        d = DQNConfig(total_timesteps=cfg.total_timesteps, max_steps=cfg.max_steps, eval_freq=cfg.eval_freq,
                      eval_tasks=cfg.eval_tasks, n_envs=cfg.n_envs,
                      hyperparams={"policy_kwargs": {"net_arch": net_arch(cfg)}, **cfg.hyperparams})
        return train_dqn(worlds, env_cfg, reward_cfg, d, progress=progress, validation=validation, seed=seed,
                         label=label)
    return _train_sb3(worlds, env_cfg, reward_cfg, cfg, validation, seed, progress, label)


def n_quantiles(cfg_or_algo, hyperparams: dict | None = None) -> int:
    """QR-DQN's quantiles per action (sb3-contrib's default 200); 1 for the other algorithms."""
    algo = cfg_or_algo.algo if isinstance(cfg_or_algo, BaselineConfig) else cfg_or_algo
    hp = cfg_or_algo.hyperparams if isinstance(cfg_or_algo, BaselineConfig) else (hyperparams or {})
    return int((hp.get("policy_kwargs") or {}).get("n_quantiles", 200)) if algo == "qrdqn" else 1


def _train_sb3(worlds, env_cfg, reward_cfg, cfg: BaselineConfig, validation, seed: int, progress: bool,
               label: str | None = None):
    """PPO, A2C (SB3's) or QR-DQN (sb3-contrib's), unchanged, with the engine's validation
    evaluations as a callback."""
    from sb3_contrib import QRDQN
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from .dqn import EngineValidation
    from .sb3_env import training_env

    deterministic_torch()
    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    low, high = obs_bounds(env_cfg.sonar, worlds)
    env = training_env(worlds, ecfg, reward_cfg, cfg.n_envs, low, high)
    evals = EngineValidation.build(validation or worlds, ecfg, reward_cfg, cfg.eval_tasks, seed, "baselines.eval_noise")
    q = n_quantiles(cfg)
    every = max(1, cfg.eval_freq // cfg.n_envs)
    hp = dict(cfg.hyperparams)
    hp["policy_kwargs"] = {"net_arch": net_arch(cfg)}
    if cfg.algo == "qrdqn":
        hp["policy_kwargs"]["n_quantiles"] = n_quantiles(cfg)
    model = {"ppo": PPO, "a2c": A2C, "qrdqn": QRDQN}[cfg.algo]("MlpPolicy", env, device="cpu", verbose=0,
                                                               seed=int_seed(seed, "baselines.train"), **hp)
    kept = BestKeeper(ties="later", score=-1.0, step=cfg.total_timesteps, value=None)
    curve: list[dict] = []

    class EngineEval(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % every:
                return True
            state = self.model.policy.state_dict()
            ctl = BaselineController(motion_layers(state, cfg.algo, "the policy in training", q), ACTIVATION[cfg.algo],
                                     low, high, env_cfg.goal_radius)
            row = evals.evaluate(ctl, len(curve), int(self.num_timesteps))
            curve.append(row)
            kept.offer(int(self.num_timesteps), row["success_rate"], lambda: copy.deepcopy(state))
            evals.line(label, row, cfg.total_timesteps, start)
            return True

    start = time.perf_counter()
    model.learn(total_timesteps=cfg.total_timesteps, callback=EngineEval(), progress_bar=progress)
    wall = time.perf_counter() - start
    if kept.value is not None:
        model.policy.load_state_dict(kept.value)
    return model, curve, kept.step, wall


# -- the file ---------------------------------------------------------------------------------


def save_baseline(model, path: str | Path, algo: str, input_low, input_high, quantiles: int = 1) -> None:
    """SB3's zip with ``qann_meta.json`` inside, its member timestamps fixed and its wall-clock
    and host fields dropped (as the DQN's file: :func:`.dqn.save_dqn`), written atomically."""
    from ..core.io import atomic_write_bytes
    from .dqn import TIME_DEPENDENT

    raw = io.BytesIO()
    model.save(raw, exclude=list(TIME_DEPENDENT))
    out = io.BytesIO()
    meta = {"format": META_FORMAT, "algo": algo, "activation": ACTIVATION[algo], "quantiles": int(quantiles),
            "input_low": list(map(float, input_low)), "input_high": list(map(float, input_high))}
    with zipfile.ZipFile(io.BytesIO(raw.getvalue())) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        clean = {"data": lambda b: ADDRESS.sub(b"", b), "system_info.txt": lambda b: HOST_OS.sub(b"- OS: Linux", b)}
        members = [(i.filename, clean.get(i.filename, lambda b: b)(src.read(i))) for i in src.infolist()]
        members.append((META_NAME, json.dumps(meta).encode()))
        for name, data in members:
            dst.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data, compress_type=zipfile.ZIP_DEFLATED)
    atomic_write_bytes(path, out.getvalue())


def _read_meta(path: Path, raw: bytes) -> dict:
    from .sb3_models import SB3ModelError

    try:
        meta = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise SB3ModelError(f"{path}: {META_NAME} is not JSON ({str(exc)[:80]})") from None
    if not isinstance(meta, dict) or meta.get("format") != META_FORMAT:
        raise SB3ModelError(f"{path}: {META_NAME} is not a baseline's (format {META_FORMAT!r} expected)")
    if meta.get("algo") not in ALGOS or meta.get("activation") not in ("tanh", "relu"):
        raise SB3ModelError(f"{path}: {META_NAME}: algo must be one of {', '.join(ALGOS)} and activation tanh or relu")
    for key in ("input_low", "input_high"):
        v = meta.get(key)
        if not (isinstance(v, list) and len(v) == N_OBS and all(isinstance(x, (int, float)) and np.isfinite(x)
                                                                 for x in v)):
            raise SB3ModelError(f"{path}: {META_NAME}: {key} must be {N_OBS} finite numbers")
    q = meta.get("quantiles", 1)
    if not (type(q) is int and 1 <= q <= MAX_QUANTILES and (q == 1 or meta["algo"] == "qrdqn")):
        raise SB3ModelError(f"{path}: {META_NAME}: quantiles must be 1, or in [1, {MAX_QUANTILES}] for qrdqn")
    if not all(h > lo for lo, h in zip(meta["input_low"], meta["input_high"])):
        raise SB3ModelError(f"{path}: {META_NAME}: input_high must exceed input_low everywhere")
    return meta


def load_baseline(path: str | Path, goal_radius: float) -> BaselineController:
    """The greedy controller of a baseline's zip, reading only ``qann_meta.json`` and
    ``policy.pth`` (``weights_only=True``); any problem is one line naming the file."""
    from .sb3_models import SB3_LIMITS, SB3ModelError, policy_state

    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such baseline model file")
    try:
        with open_model_zip(path, str(path), SB3_LIMITS, SB3ModelError) as zf:
            meta = _read_meta(path, read_member(zf, META_NAME, MAX_META, str(path), SB3ModelError))
    except KeyError:
        raise SB3ModelError(f"{path}: no {META_NAME} in the zip: not a baseline saved by this project "
                            "(a zip from elsewhere: qann evaluate --sb3)") from None
    except ZIP_ERRORS as exc:
        raise SB3ModelError(f"{path}: unreadable baseline zip, truncated or altered ({reason(exc)})") from None
    q = meta.get("quantiles", 1)
    layers = motion_layers(policy_state(path), meta["algo"], str(path), q)
    return BaselineController(layers, meta["activation"], meta["input_low"], meta["input_high"], goal_radius)


def motion_layers(state: dict, algo: str, where: str, quantiles: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """The greedy actor's (weight, bias) layers of an SB3 MlpPolicy state dict, on 10 inputs and 4
    actions (QR-DQN: 4 x ``quantiles`` outputs)."""
    from .sb3_models import SB3ModelError, actor_layers

    layers = actor_layers(Path(where), state, algo)
    if layers[-1][0].shape[0] != N_MOTION_ACTIONS * quantiles:
        raise SB3ModelError(f"{where}: the policy has {layers[-1][0].shape[0]} outputs; a baseline has the "
                            f"{N_MOTION_ACTIONS} motion actions" + (f" x {quantiles} quantiles" if quantiles > 1 else ""))
    return layers


class BaselineController(SB3PolicyController):
    """Greedy on a baseline's actor (numpy forward pass on the scaled observation): the argmax of
    the logits (PPO, A2C), Q values (DQN) or mean quantiles (QR-DQN) over the 4 motion actions."""

    name = "baseline"

    def __init__(self, layers, activation: str, input_low, input_high, goal_radius: float):
        super().__init__(goal_radius, layers, activation, N_MOTION_ACTIONS)
        # the training wrapper's scaling (sb3_env.ScaledObservation), in float32 as it is there
        self.low = np.asarray(input_low, dtype=np.float32)
        self.span = np.asarray(input_high, dtype=np.float32) - self.low

    def motion_actions(self, obs: np.ndarray) -> np.ndarray:
        """The greedy motion actions for observations ``obs`` (n, 10) in env units."""
        return super().motion_actions(scale(np.asarray(obs, dtype=np.float32), self.low, self.span).astype(np.float32))
