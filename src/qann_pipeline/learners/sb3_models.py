"""Stable-Baselines3 models trained elsewhere, evaluated without unpickling anything.

``qann evaluate --sb3 model.zip --algo ppo`` reads only the zip's ``policy.pth`` (a torch state
dict) with ``weights_only=True``, after the zip's directory and every member's declared size are
within :data:`SB3_LIMITS` and ``policy.pth``'s own records are within bounds and pass their CRCs.
SB3's ``PPO.load`` would unpickle the zip's ``data`` (the spaces, the schedules, the policy's
class): nothing of it is read here.

The architecture comes from the weights: SB3's ``MlpPolicy`` stores its actor as Linear layers at
the even indices of an ``nn.Sequential`` (``mlp_extractor.policy_net.0``, ``.2``, ... then
``action_net`` for PPO and A2C; ``q_net.q_net.0``, ... for DQN), so their shapes give the layer
sizes. The activation is the algorithm's default in SB3 (tanh for PPO and A2C, ReLU for DQN)
unless ``--activation`` says otherwise: it is not in the weights.

Conventions (docs/methods.md, "Evaluate your own method"): the policy sees the observation as the
registered env ``qann/PioneerNav-v0`` gives it (10 floats in env units, no scaling), and its
discrete actions are the env's (0 forward, 1 left, 2 right, 3 rotate, 4 stop when it has 5). The
deterministic action is the argmax of the logits (PPO, A2C) or of the Q values (DQN). The stop rule is the host's, as for every method: a policy's own stop outside
the goal disk is replaced by its best motion action.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path

import numpy as np

from ..core.errors import MissingInputError, QannError
from ..core.safezip import UNPICKLE_ERRORS, ZIP_ERRORS, ZipLimits, check_torch_zip, open_model_zip, read_member, reason
from ..envs.config import N_MOTION_ACTIONS
from ..envs.observation import N_OBS
from .controllers import BatchPolicy, Controller

ALGOS = ("ppo", "a2c", "dqn", "qrdqn")
# where each algorithm's MlpPolicy keeps the layers of its greedy action (QR-DQN: sb3-contrib's)
ACTOR_PREFIX = {"ppo": "mlp_extractor.policy_net.", "a2c": "mlp_extractor.policy_net.", "dqn": "q_net.q_net.",
                "qrdqn": "quantile_net.quantile_net."}
HEAD = {"ppo": "action_net.", "a2c": "action_net."}  # the actor's last layer, apart from the extractor
DEFAULT_ACTIVATION = {"ppo": "tanh", "a2c": "tanh", "dqn": "relu", "qrdqn": "relu"}
ACTIVATIONS = ("tanh", "relu")
MAX_POLICY_BYTES = 64 << 20  # policy.pth: an MlpPolicy of millions of weights fits
SB3_LIMITS = ZipLimits(members=32, member=MAX_POLICY_BYTES, total=4 * MAX_POLICY_BYTES,
                       why=" (an SB3 MlpPolicy model zip)")
MAX_LAYERS = 16


class SB3ModelError(QannError, ValueError):
    """An SB3 model zip this reader cannot use: its file, member and reason in one line."""


def policy_state(path: Path) -> dict:
    """``policy.pth``'s tensors, read with ``weights_only=True`` once every size is within bounds."""
    import torch

    where = str(path)
    try:
        with open_model_zip(path, where, SB3_LIMITS, SB3ModelError) as zf:
            blob = read_member(zf, "policy.pth", MAX_POLICY_BYTES, where, SB3ModelError)
    except KeyError:
        raise SB3ModelError(f"{where}: no policy.pth in the zip: not a model saved by SB3's save()") from None
    except ZIP_ERRORS as exc:
        raise SB3ModelError(f"{where}: unreadable model zip, truncated or altered ({reason(exc)})") from None
    try:  # its own error (a ValueError) raised outside the handlers below, which would rewrap it
        check_torch_zip(blob, f"{where}: policy.pth", ZipLimits(4 * MAX_LAYERS + 64, MAX_POLICY_BYTES, MAX_POLICY_BYTES),
                        SB3ModelError)
    except ZIP_ERRORS as exc:
        raise SB3ModelError(f"{where}: policy.pth unreadable, truncated or altered ({reason(exc)})") from None
    try:
        return torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise SB3ModelError(f"{where}: policy.pth holds pickled objects other than weights, which are never "
                            "unpickled") from None
    except ZIP_ERRORS + UNPICKLE_ERRORS as exc:
        raise SB3ModelError(f"{where}: policy.pth unreadable, truncated or altered ({reason(exc)})") from None


def actor_layers(path: Path, state: dict, algo: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The actor's (weight, bias) pairs in order, their shapes chained from the 10 inputs."""
    prefix = ACTOR_PREFIX[algo]
    if not isinstance(state, dict):
        raise SB3ModelError(f"{path}: policy.pth is not a state dict")
    idx = sorted({int(k[len(prefix):].split(".")[0]) for k in state if k.startswith(prefix)
                  and k[len(prefix):].split(".")[0].isdigit()})
    names = [f"{prefix}{i}." for i in idx] + ([HEAD[algo]] if algo in HEAD else [])
    if not idx and algo not in HEAD or len(names) > MAX_LAYERS:
        raise SB3ModelError(f"{path}: no {prefix}* layers in policy.pth (is --algo {algo} the model's algorithm?)"
                            if not idx else f"{path}: more than {MAX_LAYERS} layers")
    out, n_in = [], N_OBS
    for name in names:
        w, b = state.get(name + "weight"), state.get(name + "bias")
        if w is None or b is None:
            raise SB3ModelError(f"{path}: policy.pth has no {name}weight/bias (is --algo {algo} the model's algorithm?)")
        w, b = w.detach().double().numpy(), b.detach().double().numpy()
        if w.ndim != 2 or b.shape != (w.shape[0],) or w.shape[1] != n_in:
            raise SB3ModelError(f"{path}: {name}weight has shape {tuple(w.shape)}, expected (n, {n_in}) "
                                f"(a policy on the env's {N_OBS} observations)")
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise SB3ModelError(f"{path}: {name} holds non-finite weights")
        out.append((w, b))
        n_in = w.shape[0]
    return out


def load_sb3_policy(path: str | Path, algo: str, activation: str | None = None):
    """The actor of an SB3 ``MlpPolicy`` zip as numpy layers: (layers, activation, number of actions)."""
    path = Path(path)
    if algo not in ALGOS:
        raise SB3ModelError(f"--algo: one of {', '.join(ALGOS)}, got {algo!r}")
    act = activation or DEFAULT_ACTIVATION[algo]
    if act not in ACTIVATIONS:
        raise SB3ModelError(f"--activation: one of {', '.join(ACTIVATIONS)}, got {act!r}")
    if not path.is_file():
        raise MissingInputError(path, "no such SB3 model file")
    layers = actor_layers(path, policy_state(path), algo)
    n_actions = layers[-1][0].shape[0]
    if algo == "qrdqn":  # quantiles x the registered env's 5 actions (the quantile count is not in the weights)
        if n_actions % 5:
            raise SB3ModelError(f"{path}: the quantile layer has {n_actions} outputs, not a multiple of the "
                                "registered env's 5 actions")
        return layers, act, 5
    if n_actions not in (4, 5):
        raise SB3ModelError(f"{path}: the policy has {n_actions} actions; the env has 4 motion actions and stop")
    return layers, act, n_actions


def sb3_scores(layers, activation: str, n_actions: int, obs: np.ndarray, quantiles: int = 1) -> np.ndarray:
    """Each action's score (logit or Q value) for observations ``obs`` (n, 10); with
    ``quantiles`` > 1 (QR-DQN, whose last layer is quantiles x actions) the mean over quantiles."""
    h = np.asarray(obs, dtype=np.float64)
    f = np.tanh if activation == "tanh" else (lambda z: np.maximum(z, 0.0))
    for k, (w, b) in enumerate(layers):
        h = h @ w.T + b
        if k < len(layers) - 1:
            h = f(h)
    return h if quantiles == 1 else h.reshape(len(h), quantiles, n_actions).mean(axis=1)


class _BatchRows(Controller):
    """A controller whose :meth:`motion_actions` takes rows of observations: one observation is a
    batch of one, and its batch form is that same call."""

    def motion_actions(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def motion_action(self, obs) -> int:
        return int(self.motion_actions(np.asarray(obs, dtype=np.float64)[None, :])[0])

    def batch(self, n_slots: int) -> BatchPolicy:
        return _SB3Batch(self)


class _SB3Batch(BatchPolicy):
    def __init__(self, c: _BatchRows):
        self.c = c

    def motion_actions(self, obs, slots):
        return self.c.motion_actions(obs)


class SB3PolicyController(_BatchRows):
    """An SB3 policy's greedy motion action: the best of the first 4 scores (its stop, when it
    has one, is the host's rule)."""

    name = "sb3"

    def __init__(self, goal_radius: float, layers, activation: str, n_actions: int):
        super().__init__(goal_radius)
        self.layers, self.activation, self.n_actions = layers, activation, n_actions
        self.quantiles = layers[-1][0].shape[0] // n_actions  # 1 but for QR-DQN

    def motion_actions(self, obs: np.ndarray) -> np.ndarray:
        scores = sb3_scores(self.layers, self.activation, self.n_actions, obs, self.quantiles)
        return scores[:, :N_MOTION_ACTIONS].argmax(axis=1)


# -- --trust-pickle: SB3's own loader, on the user's explicit word ------------------------------


def load_trusted(path: str | Path, algo: str):
    """The SB3 model of ``path`` through ``<ALGO>.load`` (device cpu), which unpickles the zip:
    only behind ``qann evaluate --trust-pickle``. Its observation space must be the env's 10
    values and its action space discrete with 4 or 5 actions."""
    from gymnasium import spaces

    path = Path(path)
    if algo not in ALGOS:
        raise SB3ModelError(f"--algo: one of {', '.join(ALGOS)}, got {algo!r}")
    if not path.is_file():
        raise MissingInputError(path, "no such SB3 model file")
    from sb3_contrib import QRDQN
    from stable_baselines3 import A2C, DQN, PPO

    try:
        model = {"ppo": PPO, "a2c": A2C, "dqn": DQN, "qrdqn": QRDQN}[algo].load(path, device="cpu")
    except Exception as exc:  # SB3's loader raises whatever the zip's pickles raise
        raise SB3ModelError(f"{path}: SB3's {algo.upper()}.load failed ({type(exc).__name__}: {str(exc)[:120]})") from None
    obs, act = model.observation_space, model.action_space
    if not (isinstance(obs, spaces.Box) and obs.shape == (N_OBS,)):
        raise SB3ModelError(f"{path}: the policy observes {obs}, not the env's {N_OBS} values")
    if not (isinstance(act, spaces.Discrete) and int(act.n) in (4, 5)):
        raise SB3ModelError(f"{path}: the policy acts in {act}; the env has 4 motion actions and stop")
    return model


class TrustedSB3Controller(_BatchRows):
    """An SB3 model loaded by SB3 itself: the best of its first 4 action scores (the Q values of a
    DQN, the action probabilities of PPO or A2C) on the env's observation as it is given."""

    name = "sb3_trusted"

    def __init__(self, goal_radius: float, model):
        super().__init__(goal_radius)
        self.model = model

    def motion_actions(self, obs: np.ndarray) -> np.ndarray:
        import torch

        policy = self.model.policy
        with torch.no_grad():
            x, _ = policy.obs_to_tensor(np.asarray(obs, dtype=np.float32))
            if hasattr(policy, "q_net"):
                scores = policy.q_net(x)
            elif hasattr(policy, "quantile_net"):
                scores = policy.quantile_net(x).mean(dim=1)
            else:
                scores = policy.get_distribution(x).distribution.probs
        return scores[:, :N_MOTION_ACTIONS].argmax(dim=1).cpu().numpy()
