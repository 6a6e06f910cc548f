"""The Q-ANN: a 10-n-5 feed-forward network trained on the Q-table's samples.

Xiao, Liao, Zhou, section III and V.A. Inputs: the 10 observations scaled to [0, 1]. Hidden: n
sigmoid units, with

    n = sqrt(n_i + n_o) + a,  a in [1, 10]                                         eq. (1)

rounded (n_i = 10, n_o = 5, a = 4 gives the paper's n = 8). Output: a competitive layer of 5 units,
one per action; the unit whose weight row W_m is nearest the hidden activation h wins and outputs
1, the others 0.

Forward pass (both trainers):

    h = sigmoid(W_ij x + b)                     hidden activations
    d_m = ||h - W_m||^2                        squared distance to each output row W_m
    y_m = exp(-beta d_m)                        output scores in (0, 1]; the winner has the largest

The ``paper`` trainer updates the two layers by their own rules, on each mini-batch:

    W_ij <- W_ij - lr_hidden dE/dW_ij,  E = mean_k sum_m (y_m - t_m)^2 / 2         eq. (6)
    (steepest descent on the MSE between the scores and the one-hot target t; W_m held fixed)

    W_c <- W_c + s lr_kohonen (h - W_c)                                            eq. (7)
    (the Kohonen rule on the winning row c only; LVQ1's sign s = +1 when c is the target action,
    -1 when it is not; on a batch, row c moves by the mean of the steps of the samples it won)

The ``modern`` trainer (an ablation, never the default) treats -d as logits and trains every
weight by cross-entropy with Adam.

Reward-driven retraining (section V.B) is :class:`qann_pipeline.retrain.RetrainingController`: after each action, the winner's
row moves towards h when r_t > 0 and away when r_t < 0, at a rate far below the supervised one:

    W_c <- W_c + sign(r_t) lr_retrain (h - W_c)

and, optionally, W_ij takes the gradient step of eq. (6) towards the chosen action scaled by r_t.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch import nn

from .config import require
from .errors import MissingInputError, QannError
from .io import atomic_torch_save
from .observation import N_OBS, scale
from .reproducible import deterministic_torch

N_INPUTS = N_OBS
N_OUTPUTS = 5
FORMAT = "qann-ann/1"


def hidden_size(a: float, n_inputs: int = N_INPUTS, n_outputs: int = N_OUTPUTS) -> int:
    """Eq. (1): n = sqrt(n_i + n_o) + a, rounded to the nearest integer."""
    return int(round(math.sqrt(n_inputs + n_outputs) + a))


@dataclass(frozen=True)
class ANNConfig:
    a: float = 4.0  # eq. (1)'s constant, in [1, 10]: n = round(sqrt(15) + a); 4 gives the paper's 8
    trainer: Literal["paper", "modern"] = "paper"  # paper: SDBP + Kohonen (eq. 6-7); modern: CE + Adam
    lr_hidden: float = 1.0  # eq. (6)'s rate on the batch-mean MSE (see conf/ann/default.yaml); Adam's for modern
    lr_kohonen: float = 0.01  # eq. (7)'s rate
    score_scale: float = 5.0  # beta in y_m = exp(-beta d_m)
    epochs: int = 150  # at most; early stopping on validation accuracy
    batch_size: int = 32
    patience: int = 30  # epochs without a better validation accuracy before stopping
    val_share: float = 0.2  # without validation samples (library use): share of the states held out
    min_visits: int = 1  # samples from states with fewer table visits are dropped

    def check(self, prefix: str) -> None:
        require(1 <= self.a <= 10, f"{prefix}.a", f"must be in [1, 10] (eq. 1), got {self.a}")
        require(self.lr_hidden > 0, f"{prefix}.lr_hidden", "must be > 0")
        require(0 < self.lr_kohonen <= 1, f"{prefix}.lr_kohonen", "must be in (0, 1]")
        require(self.score_scale > 0, f"{prefix}.score_scale", "must be > 0")
        require(self.epochs >= 1, f"{prefix}.epochs", "must be >= 1")
        require(self.batch_size >= 1, f"{prefix}.batch_size", "must be >= 1")
        require(self.patience >= 1, f"{prefix}.patience", "must be >= 1")
        require(0 <= self.val_share < 1, f"{prefix}.val_share", "must be in [0, 1)")
        require(self.min_visits >= 0, f"{prefix}.min_visits", "must be >= 0")


class QANN(nn.Module):
    """10-n-5: sigmoid hidden layer (W_ij, b), competitive output layer of rows W_m."""

    def __init__(self, n_hidden: int, input_low, input_high, score_scale: float = 5.0, n_inputs: int = N_INPUTS,
                 n_outputs: int = N_OUTPUTS):
        super().__init__()
        self.hidden = nn.Linear(n_inputs, n_hidden)  # W_ij and its bias
        self.prototypes = nn.Parameter(torch.full((n_outputs, n_hidden), 0.5))  # W_m, one row per action
        self.register_buffer("input_low", torch.as_tensor(np.asarray(input_low, dtype=np.float32)))
        self.register_buffer("input_high", torch.as_tensor(np.asarray(input_high, dtype=np.float32)))
        self.register_buffer("score_scale", torch.tensor(float(score_scale)))

    @property
    def n_hidden(self) -> int:
        return self.hidden.out_features

    def scale(self, obs: torch.Tensor) -> torch.Tensor:
        """Observations (env units) to [0, 1]."""
        return scale(obs, self.input_low, self.input_high - self.input_low)

    def hidden_activations(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.hidden(self.scale(obs)))

    def distances(self, h: torch.Tensor, fixed_rows: bool = False) -> torch.Tensor:
        """d_m = ||h - W_m||^2 for every row, shape (batch, 5); ``fixed_rows`` keeps the rows
        out of the gradient (the paper trainer moves them by eq. (7) only)."""
        rows = self.prototypes.detach() if fixed_rows else self.prototypes
        return ((h[:, None, :] - rows[None, :, :]) ** 2).sum(dim=2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Output scores y_m = exp(-beta d_m); the competitive output is their argmax."""
        return torch.exp(-self.score_scale * self.distances(self.hidden_activations(obs)))

    def predict(self, obs) -> np.ndarray:
        """Winning action per observation (0..4)."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(-1, N_INPUTS)
            return self.distances(self.hidden_activations(x)).argmin(dim=1).numpy()


def kohonen_step(prototypes: torch.Tensor, h: torch.Tensor, winner: int, lr: float, sign: float = 1.0) -> None:
    """Eq. (7) for one sample, in place: W_c <- W_c + sign * lr * (h - W_c), winner row only."""
    with torch.no_grad():
        prototypes[winner] += sign * lr * (h - prototypes[winner])


def batch_lvq_step(prototypes: torch.Tensor, h: torch.Tensor, winners: torch.Tensor, signs: torch.Tensor,
                   lr: float) -> None:
    """Eq. (7) on a batch: each row moves by the mean of the per-sample steps of the samples it won
    (equal to :func:`kohonen_step` for a batch of one)."""
    with torch.no_grad():
        steps = signs[:, None] * (h - prototypes[winners])
        total = torch.zeros_like(prototypes).index_add_(0, winners, steps)
        count = torch.zeros(prototypes.shape[0], dtype=h.dtype).index_add_(0, winners, torch.ones_like(signs))
        prototypes += lr * total / count.clamp(min=1.0)[:, None]


@dataclass
class TrainResult:
    model: QANN
    curve: list[dict]
    best_epoch: int
    train_accuracy: float
    val_accuracy: float | None
    per_action_recall: dict[str, float | None]
    n_train: int
    n_val: int


def split_by_state(state_ids: np.ndarray, val_share: float, seed: int) -> np.ndarray:
    """Boolean mask of validation rows: all samples of a random ``val_share`` of the states."""
    states = np.unique(state_ids)
    rng = np.random.default_rng([seed, 11])
    n_val = min(int(round(val_share * len(states))), len(states) - 1)  # keep one state for training
    val_states = rng.choice(states, size=n_val, replace=False) if n_val else np.array([], dtype=states.dtype)
    return np.isin(state_ids, val_states)


def _init_model(cfg: ANNConfig, x: np.ndarray, y: np.ndarray, input_low, input_high, seed: int) -> QANN:
    torch.manual_seed(seed)
    model = QANN(hidden_size(cfg.a), input_low, input_high, cfg.score_scale)
    # LVQ initialisation: each row starts at the mean hidden activation of its action's samples
    # (rows of absent actions stay at 0.5, the middle of the sigmoid's range).
    with torch.no_grad():
        h = model.hidden_activations(torch.as_tensor(x))
        for m in range(N_OUTPUTS):
            if np.any(y == m):
                model.prototypes[m] = h[torch.as_tensor(y == m)].mean(dim=0)
    return model


def accuracy(model: QANN, x: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean(model.predict(x) == y)) if len(y) else float("nan")


def train_ann(x: np.ndarray, y: np.ndarray, state_ids: np.ndarray, cfg: ANNConfig, input_low, input_high,
              action_names=None, progress: bool = False, validation=None, seed: int = 0) -> TrainResult:
    """Supervised training of the Q-ANN (eq. 6-7, or the `modern` ablation), early-stopped on
    the accuracy over ``validation`` = (x, y) (the pipeline: the teacher's labels on the
    validation worlds), or, when None, over the held-out ``cfg.val_share`` of the states.
    Deterministic for ``seed``."""
    deterministic_torch()
    x = np.array(x, dtype=np.float32)  # copies: torch needs writable arrays (parquet's are read-only)
    y = np.array(y, dtype=np.int64)
    if validation is not None:
        xt, yt = x, y
        xv, yv = np.array(validation[0], dtype=np.float32), np.array(validation[1], dtype=np.int64)
    else:
        val = split_by_state(state_ids, cfg.val_share, seed) if cfg.val_share > 0 else np.zeros(len(y), bool)
        xt, yt, xv, yv = x[~val], y[~val], x[val], y[val]
    if len(yt) == 0:
        raise ValueError("no training samples left after the validation split")
    model = _init_model(cfg, xt, yt, input_low, input_high, seed)
    xt_t, yt_t = torch.as_tensor(xt), torch.as_tensor(yt)
    gen = torch.Generator().manual_seed(seed)
    if cfg.trainer == "paper":
        opt = torch.optim.SGD(model.hidden.parameters(), lr=cfg.lr_hidden)  # steepest descent, eq. (6)
    else:
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr_hidden)
    best = (-1.0, 0, None)
    curve = []
    epochs = range(cfg.epochs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(epochs, desc=f"train_ann [{cfg.trainer}, n={model.n_hidden}]", unit="epoch", mininterval=1.0)
        epochs = bar
    for epoch in epochs:
        perm = torch.randperm(len(yt), generator=gen)
        total_loss = 0.0
        for lo in range(0, len(yt), cfg.batch_size):
            idx = perm[lo: lo + cfg.batch_size]
            xb, yb = xt_t[idx], yt_t[idx]
            h = model.hidden_activations(xb)
            if cfg.trainer == "paper":
                dist = model.distances(h, fixed_rows=True)
                scores = torch.exp(-cfg.score_scale * dist)
                target = nn.functional.one_hot(yb, N_OUTPUTS).to(scores.dtype)
                loss = 0.5 * ((scores - target) ** 2).sum(dim=1).mean()  # the MSE of eq. (6)
                opt.zero_grad()
                loss.backward()
                opt.step()
                hd = h.detach()
                winners = dist.detach().argmin(dim=1)
                signs = torch.where(winners == yb, 1.0, -1.0)
                batch_lvq_step(model.prototypes.data, hd, winners, signs, cfg.lr_kohonen)  # eq. (7)
            else:
                loss = nn.functional.cross_entropy(-model.distances(h), yb)
                opt.zero_grad()
                loss.backward()
                opt.step()
            total_loss += float(loss.detach()) * len(idx)
        tr_acc = accuracy(model, xt, yt)
        va_acc = accuracy(model, xv, yv) if len(yv) else tr_acc
        curve.append({"epoch": epoch + 1, "loss": total_loss / len(yt), "train_accuracy": tr_acc,
                      "val_accuracy": va_acc if len(yv) else None})
        if bar is not None:
            bar.set_postfix(train=f"{tr_acc:.3f}", val=f"{va_acc:.3f}", refresh=False)
        if va_acc > best[0]:
            best = (va_acc, epoch + 1, {k: v.clone() for k, v in model.state_dict().items()})
        elif epoch + 1 - best[1] >= cfg.patience:
            break
    model.load_state_dict(best[2])
    pred_v = model.predict(xv) if len(yv) else np.array([], dtype=np.int64)
    names = list(action_names) if action_names is not None else [str(m) for m in range(N_OUTPUTS)]
    recall = {names[m]: (float(np.mean(pred_v[yv == m] == m)) if np.any(yv == m) else None) for m in range(N_OUTPUTS)}
    return TrainResult(model, curve, best[1], accuracy(model, xt, yt), accuracy(model, xv, yv) if len(yv) else None,
                       recall, int(len(yt)), int(len(yv)))


# -- the model file ------------------------------------------------------------------------------


class ModelFileError(QannError, ValueError):
    """A model file is missing, truncated, altered or of another format; the message names it."""


def save_model(model: QANN, path: str | Path, extra: dict | None = None) -> None:
    """A state_dict plus the architecture as plain data; loads with ``weights_only=True``."""
    payload = {
        "format": FORMAT,
        "arch": {"n_inputs": N_INPUTS, "n_hidden": model.n_hidden, "n_outputs": N_OUTPUTS},
        "state_dict": {k: v.detach().clone() for k, v in model.state_dict().items()},
        "meta": dict(extra or {}),
    }
    atomic_torch_save(path, payload)


def load_model(path: str | Path) -> tuple[QANN, dict]:
    """Load and check a model file (``weights_only=True``: nothing but tensors and plain data is
    ever unpickled); any problem is a :class:`ModelFileError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such model file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # it holds objects other than weights: refused, not run
        raise ModelFileError(f"{path}: not a model saved by this project: it holds pickled objects other than "
                             "weights, which are never unpickled") from None
    except (RuntimeError, EOFError, OSError, ValueError) as exc:  # truncated or altered zip
        raise ModelFileError(f"{path}: unreadable model file, truncated or altered ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0][:200]})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a {FORMAT} model file")
    try:
        arch = payload["arch"]
        n_hidden = int(arch["n_hidden"])
        if (arch["n_inputs"], arch["n_outputs"]) != (N_INPUTS, N_OUTPUTS) or not 1 <= n_hidden <= 1000:
            raise ValueError(f"architecture {arch}")
        sd = payload["state_dict"]
        model = QANN(n_hidden, sd["input_low"], sd["input_high"], float(sd["score_scale"]))
        model.load_state_dict(sd, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:  # missing keys, shapes that do not fit
        raise ModelFileError(f"{path}: inconsistent model file ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0][:200]})") from None
    if not all(torch.isfinite(v).all() for v in model.state_dict().values()):
        raise ModelFileError(f"{path}: model weights hold non-finite values")
    return model, dict(payload.get("meta", {}))
