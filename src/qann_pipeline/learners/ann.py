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
    c = argmin_m d_m                            the winning row (ties to the lowest index)

The ``paper`` trainer steps the hidden weights by eq. (6) and the output rows P = (W_m) by the
rule ``output_rule`` names, from the same forward pass (h before the step):

    W_ij <- W_ij - lr_hidden dE/dW_ij,  E = sum_k w_k sum_m (y_km - t_km)^2 / 2 / N   eq. (6)

(steepest descent on the weighted MSE between the scores and the targets t: one-hot on the
label, or soft with ``targets: q_values``; ``w_k`` the sample weights, 1 by default), and

    W_c <- W_c + s lr_kohonen (h - W_c)                                            eq. (7)

on one row per sample, where ``output_rule`` picks the row and the sign s:

- ``winner``: eq. (7) as printed ("if the ith neuron wins, then the ith row ... is adjusted"):
  the winning row c = argmin_m d_m, s = +1; the label never enters.
- ``target_row`` (formerly ``kohonen``): the target action's row, s = +1, so each row tracks the
  mean hidden activation of its action's samples (the winner may be another row).
- ``lvq1`` (the default; LVQ1, beyond the paper's text): the winning row c, s = +1 when c is the
  target action, -1 when it is not.
- ``eq6``: no Kohonen step; the rows take eq. (6)'s steepest-descent step on the same E too,
  P <- P - lr_hidden dE/dP, so every weight descends the MSE.

``steps`` sets what one step averages over. ``batch``: the mean over a mini-batch of
``batch_size`` samples of the shuffled epoch (N = sum_k w_k over the batch in eq. (6); each row
moves by the weighted mean of the eq. (7) steps of the samples it is picked by), so the paper's
rate 0.01 is far too small here (``lr_hidden`` 1.0 by default). ``sample``: a step after every
sample in the same shuffled order (the paper's per-sample rates), compiled
(:func:`qann_pipeline.learners.ann_rules.paper_epoch`); a sample's eq. (6) and eq. (7) steps are
scaled by r_k = w_k / mean(w) over the training rows (N = mean(w) in eq. 6; r_k = 1 without
weights), so that :func:`paper_step` on a batch of one with ``w_norm = mean(w)`` is the same
step.

The ``modern`` trainer (an ablation, never the default) treats -d as logits and trains every
weight by cross-entropy with Adam, on mini-batches whatever ``steps`` says.

What the copy can reach: with ``labels: kept`` a label is a deterministic function of the
quantized state (the kept table's greedy action at that state, or stop), not a noisy one: a
lookup on the quantized state copies them almost perfectly. What limits the network is
inferring the quantizer's hard level edges from the continuous inputs.

Reward-driven retraining (section V.B) is :class:`qann_pipeline.learners.retrain.RetrainingController`: after each action, the winner's
row moves towards h when r_t > 0 and away when r_t < 0, at a rate far below the supervised one:

    W_c <- W_c + sign(r_t) lr_retrain (h - W_c)

and, optionally, W_ij takes the gradient step of eq. (6) towards the chosen action scaled by r_t.
"""

from __future__ import annotations

import io
import math
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch import nn

from ..core.config import require
from ..core.errors import MissingInputError, QannError
from ..core.io import atomic_torch_save
from ..core.progress import progress_bar
from ..core.reproducible import deterministic_torch
from ..core.safezip import UNPICKLE_ERRORS, ZIP_ERRORS, ZipLimits, open_model_zip, reason, short
from ..core.seeds import int_seed, rng
from ..core.selection import BestKeeper
from ..envs.observation import N_OBS, transform

N_INPUTS = N_OBS
N_OUTPUTS = 5
FORMAT = "qann-ann/2"  # /2: the input map (log mask, clip) is part of the file


def hidden_size(a: float, n_inputs: int = N_INPUTS, n_outputs: int = N_OUTPUTS) -> int:
    """Eq. (1): n = sqrt(n_i + n_o) + a, rounded to the nearest integer."""
    return int(round(math.sqrt(n_inputs + n_outputs) + a))


@dataclass(frozen=True)
class DaggerConfig:
    """DAgger (Ross et al. 2011; beyond the paper): the trained network drives on the training
    tasks, the Q-table labels the observations it reaches, they join the set, training goes on."""

    rounds: int = 0  # 0: off
    epochs: int = 30  # further epochs per round (early stopping as in the first fit)
    max_steps: int = 500  # per rollout episode

    def check(self, prefix: str) -> None:
        require(self.rounds >= 0, f"{prefix}.rounds", "must be >= 0")
        require(self.epochs >= 1, f"{prefix}.epochs", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")


@dataclass(frozen=True)
class ANNConfig:
    a: float = 4.0  # eq. (1)'s constant, in [1, 10]: n = round(sqrt(15) + a); 4 gives the paper's 8
    trainer: Literal["paper", "modern"] = "paper"  # paper: SDBP + Kohonen (eq. 6-7); modern: CE + Adam
    lr_hidden: float = 1.0  # eq. (6)'s rate (eq6: the rows' too; see conf/ann/default.yaml); Adam's for modern
    lr_kohonen: float = 0.01  # eq. (7)'s rate (unused by output_rule eq6)
    score_scale: float = 5.0  # beta in y_m = exp(-beta d_m)
    epochs: int = 150  # at most; early stopping on validation accuracy
    batch_size: int = 32
    patience: int = 30  # epochs without a better validation accuracy before stopping
    val_share: float = 0.2  # without validation samples (library use): share of the states held out
    min_visits: int = 1  # samples from states with fewer table visits are dropped
    # the training set (docs/design.md section 2): observations (the continuous samples of the training
    # worlds) or states (one row per visited table state: its mean observation, weighted by visits)
    samples: Literal["observations", "states"] = "observations"
    labels: Literal["kept", "recorded"] = "kept"  # observations: the kept table's labels, or the live table's
    targets: Literal["greedy", "q_values"] = "greedy"  # one-hot greedy action, or the state's Q values
    input_scaling: Literal["minmax", "standard", "log_sonar"] = "minmax"
    class_weights: Literal["none", "balanced"] = "none"  # balanced: each action's rows weigh n / (5 n_action)
    # the output rows' rule (module docstring): winner (eq. 7 as printed: the winning row towards h,
    # no label), target_row (the target action's row towards h), lvq1 (the winner's row towards h
    # when it is the target, away when not), eq6 (eq. 6's MSE gradient on the rows, no Kohonen step).
    # "kohonen" (target_row's old name) is in the type only so that check() can say it was renamed.
    output_rule: Literal["lvq1", "winner", "target_row", "eq6", "kohonen"] = "lvq1"
    # the paper trainer's steps: batch (the mean step over mini-batches of batch_size) or sample (a
    # step after every sample, the paper's per-sample rates; compiled, learners/ann_rules.py). The
    # modern trainer always steps on mini-batches and ignores it (an arm's overlay may set it on one).
    steps: Literal["batch", "sample"] = "batch"
    dagger: DaggerConfig = DaggerConfig()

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
        require(self.samples in ("observations", "states"), f"{prefix}.samples",
                f"must be observations or states, got {self.samples!r}")
        require(self.labels in ("kept", "recorded"), f"{prefix}.labels", f"must be kept or recorded, got {self.labels!r}")
        require(self.targets in ("greedy", "q_values"), f"{prefix}.targets",
                f"must be greedy or q_values, got {self.targets!r}")
        require(self.class_weights in ("none", "balanced"), f"{prefix}.class_weights",
                f"must be none or balanced, got {self.class_weights!r}")
        require(self.output_rule != "kohonen", f"{prefix}.output_rule",
                "'kohonen' was renamed to 'target_row' (it moves the target action's row; eq. (7) as printed, "
                "the winning row, is 'winner'): write target_row")
        require(self.output_rule in OUTPUT_RULES, f"{prefix}.output_rule",
                f"must be one of {', '.join(OUTPUT_RULES)}, got {self.output_rule!r}")
        require(self.steps in STEPS, f"{prefix}.steps", f"must be one of {', '.join(STEPS)}, got {self.steps!r}")
        require(self.input_scaling in INPUT_SCALINGS, f"{prefix}.input_scaling",
                f"must be one of {', '.join(INPUT_SCALINGS)}, got {self.input_scaling!r}")


INPUT_SCALINGS = ("minmax", "standard", "log_sonar")
OUTPUT_RULES = ("winner", "target_row", "lvq1", "eq6")  # ANNConfig.output_rule (the module docstring)
STEPS = ("batch", "sample")  # ANNConfig.steps


def input_map(scaling: str, low, high, x: np.ndarray | None = None):
    """(low, high, log_mask, clip) of the Q-ANN's input map (:func:`observation.transform`):
    ``minmax`` maps the env bounds [low, high] to [0, 1]; ``log_sonar`` does so for log(range)
    on the sonars (the 0.75 m edge falls at 0.46 instead of 0.13 of a 0.1-5 m range);
    ``standard`` standardises each input by the mean and standard deviation of ``x``."""
    low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
    mask = np.zeros(N_INPUTS)
    if scaling == "minmax":
        return low, high, mask, True
    if scaling == "log_sonar":
        mask[:8] = 1.0
        lo, hi = low.copy(), high.copy()
        lo[:8], hi[:8] = np.log(np.maximum(low[:8], 1e-3)), np.log(high[:8])
        return lo, hi, mask, True
    if scaling == "standard":
        if x is None or len(x) < 2:
            raise ValueError("input_scaling standard needs the training inputs")
        mean, std = np.asarray(x, np.float64).mean(axis=0), np.asarray(x, np.float64).std(axis=0)
        std = np.where(std > 1e-6, std, 1.0)
        return mean, mean + std, mask, False
    raise ValueError(f"unknown input scaling {scaling!r}")


class QANN(nn.Module):
    """10-n-5: sigmoid hidden layer (W_ij, b), competitive output layer of rows W_m. The input map
    (buffers): log on the ``input_log`` inputs, then (x - input_low) / (input_high - input_low),
    clipped to [0, 1] when ``input_clip``."""

    def __init__(self, n_hidden: int, input_low, input_high, score_scale: float = 5.0, n_inputs: int = N_INPUTS,
                 n_outputs: int = N_OUTPUTS, input_log=None, input_clip: bool = True):
        super().__init__()
        self.hidden = nn.Linear(n_inputs, n_hidden)  # W_ij and its bias
        self.prototypes = nn.Parameter(torch.full((n_outputs, n_hidden), 0.5))  # W_m, one row per action
        self.register_buffer("input_low", torch.as_tensor(np.asarray(input_low, dtype=np.float32)))
        self.register_buffer("input_high", torch.as_tensor(np.asarray(input_high, dtype=np.float32)))
        log = np.zeros(n_inputs) if input_log is None else np.asarray(input_log)
        self.register_buffer("input_log", torch.as_tensor(log.astype(np.float32)))
        self.register_buffer("input_clip", torch.tensor(1.0 if input_clip else 0.0))
        self.register_buffer("score_scale", torch.tensor(float(score_scale)))

    @property
    def n_hidden(self) -> int:
        return self.hidden.out_features

    def scale(self, obs: torch.Tensor) -> torch.Tensor:
        """Observations (env units) to the network's inputs (the input map)."""
        return transform(obs, self.input_low, self.input_high - self.input_low, self.input_log,
                         bool(self.input_clip > 0))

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


def _unknown_rule(rule: str) -> ValueError:
    """An ``output_rule`` outside :data:`OUTPUT_RULES` (a config built without ``check``)."""
    return ValueError(f"ann.output_rule: unknown rule {rule!r}"
                      + (" ('kohonen' was renamed to 'target_row')" if rule == "kohonen" else "")
                      + f"; one of {', '.join(OUTPUT_RULES)}")


def paper_step(W: np.ndarray, b: np.ndarray, P: np.ndarray, s: np.ndarray, y: np.ndarray, w: np.ndarray,
               t: np.ndarray, cfg: ANNConfig, w_norm: float | None = None) -> float:
    """One step of the paper trainer on a batch, in place on float32 arrays: the hidden weights
    ``W`` (n, 10) and bias ``b`` take a steepest-descent step (eq. 6, rate ``lr_hidden``) on the
    weighted MSE E = sum_i w_i 0.5 ||y_i - t_i||^2 / N of the scores y_m = exp(-beta ||h - W_m||^2)
    against the targets ``t``, N = ``w_norm`` or, when None, sum_i w_i (the batch mean); then the
    output rows ``P`` move by ``cfg.output_rule`` (the module docstring), from the hidden
    activations before the step: ``winner``, ``target_row``, ``lvq1``: eq. (7) on each sample's
    row, each row by the ``w``-weighted mean of its samples' steps (the rule of tests/oracles.py's ``batch_lvq_step``;
    with ``w_norm``: by sum_i (w_i / w_norm) step_i); ``eq6``: P <- P - lr_hidden dE/dP. ``s`` are
    the scaled inputs, ``y`` the labels. Returns E (before the step). The same arithmetic as
    torch's autograd and SGD on E (a test checks it against them); on a batch of one with
    ``w_norm = mean(w)`` it is the per-sample step of ``steps: sample``
    (:func:`qann_pipeline.learners.ann_rules.paper_epoch`)."""
    rule = cfg.output_rule
    if rule not in OUTPUT_RULES:
        raise _unknown_rule(rule)
    h = _np_hidden(W, b, s)
    diff = h[:, None, :] - P[None, :, :]  # (batch, 5, n)
    dist = (diff * diff).sum(axis=2)
    scores = np.exp(-cfg.score_scale * dist)
    err = scores - t
    wsum = w.sum() if w_norm is None else np.float32(w_norm)
    loss = float((w * 0.5 * (err * err).sum(axis=1)).sum() / wsum)
    g = (w / wsum)[:, None] * err * (-cfg.score_scale * scores)  # dloss / ddist
    dz = 2.0 * (g[:, :, None] * diff).sum(axis=1) * h * (1.0 - h)  # dloss / d(pre-activation)
    W -= cfg.lr_hidden * (dz.T @ s)
    b -= cfg.lr_hidden * dz.sum(axis=0)
    if rule == "eq6":  # dloss / dP_m = sum_k g_km d(d_km)/dP_m = -2 sum_k g_km (h_k - P_m)
        P += cfg.lr_hidden * (2.0 * (g[:, :, None] * diff).sum(axis=0))
        return loss
    if rule == "lvq1":
        winners = dist.argmin(axis=1)
        signs = np.where(winners == y, 1.0, -1.0).astype(np.float32) * w
    elif rule == "winner":  # eq. (7) as printed: the row that won moves towards h, whatever the label
        winners, signs = dist.argmin(axis=1), w
    else:  # target_row: the row that should win moves towards h
        winners, signs = y, w
    onehot = np.zeros((len(y), P.shape[0]), np.float32)
    onehot[np.arange(len(y)), winners] = 1.0
    total = onehot.T @ (signs[:, None] * (h - P[winners]))
    if w_norm is None:
        count = onehot.T @ w
        P += cfg.lr_kohonen * total / np.maximum(count, 1e-12)[:, None] * (count > 0)[:, None]
    else:
        P += cfg.lr_kohonen * total / np.float32(w_norm)
    return loss


def _np_hidden(W: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The sigmoid hidden layer on scaled inputs ``s``, in numpy (as :meth:`QANN.hidden_activations`
    after the input map): the paper trainer's and its accuracy's forward pass."""
    return 1.0 / (1.0 + np.exp(-(s @ W.T + b)))


def _np_predict(W: np.ndarray, b: np.ndarray, P: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The competitive output's winner on scaled inputs ``s``: :meth:`QANN.predict` in numpy, for
    the paper trainer's per-epoch accuracies (a test checks that both pick the same actions)."""
    h = _np_hidden(W, b, s)
    return ((h[:, None, :] - P[None, :, :]) ** 2).sum(axis=2).argmin(axis=1)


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
    draw = rng(seed, "ann.validation_split")
    n_val = min(int(round(val_share * len(states))), len(states) - 1)  # keep one state for training
    val_states = draw.choice(states, size=n_val, replace=False) if n_val else np.array([], dtype=states.dtype)
    return np.isin(state_ids, val_states)


def _init_model(cfg: ANNConfig, x: np.ndarray, y: np.ndarray, input_low, input_high, seed: int) -> QANN:
    """The network as training starts it: torch's initial weights (stream ``ann.init``), the input map of
    ``cfg.input_scaling``, each output row at its action's mean hidden activation."""
    torch.manual_seed(int_seed(seed, "ann.init"))
    low, high, log_mask, clip = input_map(cfg.input_scaling, input_low, input_high, x)
    model = QANN(hidden_size(cfg.a), low, high, cfg.score_scale, input_log=log_mask, input_clip=clip)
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


def soft_targets(q: np.ndarray) -> np.ndarray:
    """``targets: q_values``: a state's four Q values min-max scaled to [0, 1] (the greedy
    action 1, the worst 0; all 1 where they tie), stop 0: (n, 5) targets for the MSE of eq. (6)."""
    q = np.asarray(q, dtype=np.float64)
    lo, hi = q.min(axis=1, keepdims=True), q.max(axis=1, keepdims=True)
    span = np.where(hi - lo > 1e-12, hi - lo, 1.0)
    t = np.where(hi - lo > 1e-12, (q - lo) / span, 1.0)
    return np.column_stack([t, np.zeros(len(q))]).astype(np.float32)


@dataclass(frozen=True)
class _Samples:
    """The training rows (inputs, labels, weights, soft targets or None) and the validation rows
    that early stopping reads."""

    xt: np.ndarray
    yt: np.ndarray
    wt: np.ndarray
    tt: np.ndarray | None
    xv: np.ndarray
    yv: np.ndarray


def _balanced(w: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``class_weights: balanced``: each action's rows reweighted to n / (n_actions present x its weight)."""
    counts = np.bincount(y, weights=w, minlength=N_OUTPUTS)
    present = counts > 0
    return w * (counts[present].sum() / (present.sum() * np.where(present, counts, 1.0)))[y].astype(np.float32)


def _samples(x, y, state_ids, cfg: ANNConfig, validation, seed: int, weights, targets) -> _Samples:
    """The training and validation rows: ``validation`` = (x, y) when given, else the held-out
    ``cfg.val_share`` of the states (:func:`split_by_state`)."""
    x = np.array(x, dtype=np.float32)  # copies: torch needs writable arrays (parquet's are read-only)
    y = np.array(y, dtype=np.int64)
    w = np.ones(len(y), np.float32) if weights is None else np.array(weights, dtype=np.float32)
    if cfg.class_weights == "balanced" and len(y):
        w = _balanced(w, y)
    t = None if targets is None else np.array(targets, dtype=np.float32)
    if len(w) != len(y) or (t is not None and t.shape != (len(y), N_OUTPUTS)):
        raise ValueError("weights and targets need one row per sample")
    if validation is not None:
        keep = np.ones(len(y), bool)
        xv, yv = np.array(validation[0], dtype=np.float32), np.array(validation[1], dtype=np.int64)
    else:
        val = split_by_state(state_ids, cfg.val_share, seed) if cfg.val_share > 0 else np.zeros(len(y), bool)
        keep = ~val
        xv, yv = x[val], y[val]
    if not keep.any():
        raise ValueError("no training samples left after the validation split")
    return _Samples(x[keep], y[keep], w[keep], None if t is None else t[keep], xv, yv)


class _PaperTrainer:
    """eq. (6)-(7) in numpy (:func:`paper_step`; torch's per-op overhead on batches of 32 was ~1 ms
    a step): on mini-batches of the epoch's permutation, or after every sample in it (``steps:
    sample``, compiled: learners/ann_rules.py; the weights enter relative to their mean)."""

    def __init__(self, model: QANN, cfg: ANNConfig, d: _Samples, tt_t: torch.Tensor):
        self.model, self.cfg, self.d = model, cfg, d
        with torch.no_grad():
            self.st, self.sv = model.scale(torch.as_tensor(d.xt)).numpy(), model.scale(torch.as_tensor(d.xv)).numpy()
        self.W = model.hidden.weight.detach().numpy().copy()
        self.b = model.hidden.bias.detach().numpy().copy()
        self.P = model.prototypes.detach().numpy().copy()
        self.tt = tt_t.numpy()
        if cfg.steps == "sample":
            from .ann_rules import RULE_CODES

            if cfg.output_rule not in RULE_CODES:
                raise _unknown_rule(cfg.output_rule)
            self.st, self.yt_c = np.ascontiguousarray(self.st), np.ascontiguousarray(d.yt)
            self.wt_c, self.tt_c = np.ascontiguousarray(d.wt), np.ascontiguousarray(self.tt)
            self.sample_args = (RULE_CODES[cfg.output_rule], float(cfg.lr_hidden), float(cfg.lr_kohonen),
                                float(cfg.score_scale), float(d.wt.mean()))

    def epoch(self, perm: torch.Tensor) -> float:
        """One epoch in ``perm``'s order; its summed loss."""
        cfg, d, W, b, P = self.cfg, self.d, self.W, self.b, self.P
        perm_np = perm.numpy()
        if cfg.steps == "sample":
            from .ann_rules import paper_epoch

            return paper_epoch(W, b, P, self.st, self.yt_c, self.wt_c, self.tt_c, perm_np, *self.sample_args)
        total_loss = 0.0
        for lo in range(0, len(d.yt), cfg.batch_size):
            idx = perm_np[lo: lo + cfg.batch_size]
            loss = paper_step(W, b, P, self.st[idx], d.yt[idx], d.wt[idx], self.tt[idx], cfg)
            total_loss += loss * len(idx)
        return total_loss

    def accuracies(self) -> tuple[float, float]:
        """(training, validation) accuracy now; the validation one is the training one without validation rows."""
        d = self.d
        tr_acc = float(np.mean(_np_predict(self.W, self.b, self.P, self.st) == d.yt))
        va_acc = float(np.mean(_np_predict(self.W, self.b, self.P, self.sv) == d.yv)) if len(d.yv) else tr_acc
        return tr_acc, va_acc

    def snapshot(self):
        return self.W.copy(), self.b.copy(), self.P.copy()

    def restore(self, state) -> None:
        """The model takes the kept (W, b, P)."""
        model = self.model
        with torch.no_grad():
            for param, value in zip((model.hidden.weight, model.hidden.bias, model.prototypes), state):
                param.copy_(torch.as_tensor(value))
        model.load_state_dict({k: v.clone() for k, v in model.state_dict().items()})


class _ModernTrainer:
    """The ``modern`` ablation: cross-entropy on the competitive layer's -d_m (soft targets
    normalised), Adam at ``lr_hidden``, on mini-batches."""

    def __init__(self, model: QANN, cfg: ANNConfig, d: _Samples, tt_t: torch.Tensor):
        self.model, self.cfg, self.d = model, cfg, d
        self.xt_t, self.wt_t, self.tt_t = torch.as_tensor(d.xt), torch.as_tensor(d.wt), tt_t
        self.opt = torch.optim.Adam(model.parameters(), lr=cfg.lr_hidden)

    def epoch(self, perm: torch.Tensor) -> float:
        """One epoch in ``perm``'s order; its summed loss."""
        model, total_loss = self.model, 0.0
        for lo in range(0, len(self.d.yt), self.cfg.batch_size):
            idx = perm[lo: lo + self.cfg.batch_size]
            xb, wb, tb = self.xt_t[idx], self.wt_t[idx], self.tt_t[idx]
            h = model.hidden_activations(xb)
            logp = torch.log_softmax(-model.distances(h), dim=1)
            soft = tb / tb.sum(dim=1, keepdim=True).clamp(min=1e-12)
            loss = (wb * -(soft * logp).sum(dim=1)).sum() / wb.sum()
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            total_loss += float(loss.detach()) * len(idx)
        return total_loss

    def accuracies(self) -> tuple[float, float]:
        """(training, validation) accuracy now; the validation one is the training one without validation rows."""
        d = self.d
        tr_acc = accuracy(self.model, d.xt, d.yt)
        return tr_acc, accuracy(self.model, d.xv, d.yv) if len(d.yv) else tr_acc

    def snapshot(self):
        return {k: v.clone() for k, v in self.model.state_dict().items()}

    def restore(self, state) -> None:
        self.model.load_state_dict(state)


def _recall(model: QANN, d: _Samples, action_names) -> dict[str, float | None]:
    """Each action's recall on the validation rows (None for an action with no such row)."""
    pred_v = model.predict(d.xv) if len(d.yv) else np.array([], dtype=np.int64)
    names = list(action_names) if action_names is not None else [str(m) for m in range(N_OUTPUTS)]
    yv = d.yv
    return {names[m]: (float(np.mean(pred_v[yv == m] == m)) if np.any(yv == m) else None) for m in range(N_OUTPUTS)}


def train_ann(x: np.ndarray, y: np.ndarray, state_ids: np.ndarray, cfg: ANNConfig, input_low, input_high,
              action_names=None, progress: bool = False, validation=None, seed: int = 0, weights=None,
              targets=None, init_model: QANN | None = None, epochs: int | None = None,
              dagger_round: int = 0) -> TrainResult:
    """Supervised training of the Q-ANN (eq. 6-7, or the `modern` ablation), early-stopped on
    the accuracy over ``validation`` = (x, y) (the pipeline: the teacher's labels on the
    validation worlds), or, when None, over the held-out ``cfg.val_share`` of the states.
    ``weights`` (n,) weigh each row's loss and Kohonen step (default 1); ``targets`` (n, 5) are
    soft targets for the MSE (default: one-hot ``y``; ``y`` stays the class the accuracy and the
    LVQ sign use). ``init_model`` continues training that network (DAgger) for ``epochs``
    (default ``cfg.epochs``). The paper trainer steps per ``cfg.steps``: on mini-batches of the
    epoch's permutation (``batch``) or after every sample in it (``sample``: the weights enter
    relative to their mean over the training rows). Deterministic for ``seed``: the initial weights
    on stream ``ann.init``, the epochs' order on ``ann.epochs`` (per ``dagger_round``)."""
    deterministic_torch()
    d = _samples(x, y, state_ids, cfg, validation, seed, weights, targets)
    model = init_model if init_model is not None else _init_model(cfg, d.xt, d.yt, input_low, input_high, seed)
    tt_t = torch.as_tensor(d.tt) if d.tt is not None else nn.functional.one_hot(torch.as_tensor(d.yt), N_OUTPUTS).float()
    gen = torch.Generator().manual_seed(int_seed(seed, "ann.epochs", dagger_round))
    trainer = (_PaperTrainer if cfg.trainer == "paper" else _ModernTrainer)(model, cfg, d, tt_t)
    best = BestKeeper(ties="earlier", score=-1.0, step=0)  # the first of equal validation accuracies
    curve = []
    epochs = range(cfg.epochs if epochs is None else epochs)
    bar = progress_bar(progress, iterable=epochs, desc=f"train_ann [{cfg.trainer}, n={model.n_hidden}]", unit="epoch")
    if bar is not None:
        epochs = bar
    for epoch in epochs:
        total_loss = trainer.epoch(torch.randperm(len(d.yt), generator=gen))
        tr_acc, va_acc = trainer.accuracies()
        curve.append({"epoch": epoch + 1, "loss": total_loss / len(d.yt), "train_accuracy": tr_acc,
                      "val_accuracy": va_acc if len(d.yv) else None})
        if bar is not None:
            bar.set_postfix(train=f"{tr_acc:.3f}", val=f"{va_acc:.3f}", refresh=False)
        if not best.offer(epoch + 1, va_acc, trainer.snapshot) and epoch + 1 - best.step >= cfg.patience:
            break
    trainer.restore(best.value)
    return TrainResult(model, curve, best.step, accuracy(model, d.xt, d.yt),
                       accuracy(model, d.xv, d.yv) if len(d.yv) else None, _recall(model, d, action_names),
                       int(len(d.yt)), int(len(d.yv)))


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


MAX_HIDDEN = 1000  # hidden units a model file may declare (eq. 1 with a <= 10 gives 14)
MAX_MODEL_FILE = 4 << 20  # [bytes] a model file (a 1000-unit model: about 70 KB; the paper's 8: 4 KB)
MODEL_LIMITS = ZipLimits(members=64, member=1 << 20, total=MAX_MODEL_FILE,  # torch's zip: 14 members
                         why=f" (a model of {MAX_HIDDEN:,} hidden units holds under 100 KB)")


def load_model(path: str | Path) -> tuple[QANN, dict]:
    """Load and check a model file (``weights_only=True``: nothing but tensors and plain data is
    ever unpickled): at most :data:`MAX_MODEL_FILE` bytes, its zip's declared sizes within
    :data:`MODEL_LIMITS` and every record's CRC good before torch reads it, then the state dict's
    keys, shapes and values against the architecture it declares. Any problem is a
    :class:`ModelFileError` naming the file and the field."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such model file")
    with open(path, "rb") as fh:
        data = fh.read(MAX_MODEL_FILE + 1)
    if len(data) > MAX_MODEL_FILE:
        raise ModelFileError(f"{path}: over the limit of {MAX_MODEL_FILE:,} bytes for a model file")
    if data[:2] != b"PK":  # torch's legacy format or another file: only a zip's sizes can be checked first
        raise ModelFileError(f"{path}: not a model saved by this project: not a zip archive (torch's format), so "
                             "it is never unpickled")
    try:
        with open_model_zip(data, str(path), MODEL_LIMITS, ModelFileError) as zf:
            for info in zf.infolist():  # torch's reader does not check the CRCs: zipfile does, on reading
                zf.read(info)
        payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except ModelFileError:
        raise
    except pickle.UnpicklingError:  # it holds objects other than weights: refused, not run
        raise ModelFileError(f"{path}: not a model saved by this project: it holds pickled objects other than "
                             "weights, which are never unpickled") from None
    except (*ZIP_ERRORS, *UNPICKLE_ERRORS) as exc:  # truncated or altered
        raise ModelFileError(f"{path}: unreadable model file, truncated or altered ({reason(exc)})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a {FORMAT} model file")
    n_hidden = _n_hidden(path, payload.get("arch"))
    sd = payload.get("state_dict")
    _check_state_dict(path, sd, n_hidden)
    meta = payload.get("meta", {})
    if not isinstance(meta, dict):
        raise ModelFileError(f"{path}: meta must be a dict, got {type(meta).__name__}")
    model = QANN(n_hidden, sd["input_low"], sd["input_high"], float(sd["score_scale"]))
    model.load_state_dict(sd, strict=True)
    return model, dict(meta)


def _n_hidden(path: Path, arch) -> int:
    """The hidden size that ``arch`` declares, once it is a 10-n-5 network with 1 <= n <= :data:`MAX_HIDDEN`."""
    if not isinstance(arch, dict):
        raise ModelFileError(f"{path}: inconsistent model file: arch must be a dict, got {type(arch).__name__}")
    for key, ok in (("n_inputs", lambda v: v == N_INPUTS), ("n_outputs", lambda v: v == N_OUTPUTS),
                    ("n_hidden", lambda v: 1 <= v <= MAX_HIDDEN)):
        value = arch.get(key)
        if not (type(value) is int and ok(value)):
            expected = {"n_inputs": N_INPUTS, "n_outputs": N_OUTPUTS}.get(key, f"an integer in [1, {MAX_HIDDEN}]")
            raise ModelFileError(f"{path}: inconsistent model file: arch.{key} is {short(value)}, expected {expected}")
    return arch["n_hidden"]


def _check_state_dict(path: Path, sd, n_hidden: int) -> None:
    """``sd`` against a ``n_hidden`` network's: the same keys and shapes, finite float tensors,
    input bounds with high > low (the input map divides by high - low), 0/1 flags, beta > 0."""
    if not isinstance(sd, dict):
        raise ModelFileError(f"{path}: inconsistent model file: state_dict must be a dict, got {type(sd).__name__}")
    blank = QANN(n_hidden, np.zeros(N_INPUTS), np.ones(N_INPUTS))
    expected = {k: tuple(v.shape) for k, v in blank.state_dict().items()}
    missing, extra = sorted(set(expected) - set(sd), key=str), sorted(set(sd) - set(expected), key=str)
    if missing or extra:
        raise ModelFileError(f"{path}: inconsistent model file: state_dict lacks {short(missing)}, has unknown "
                             f"{short(extra)}")
    for key, shape in expected.items():
        v = sd[key]
        if not (isinstance(v, torch.Tensor) and v.layout == torch.strided and v.is_floating_point()):
            raise ModelFileError(f"{path}: inconsistent model file: state_dict.{key} is not a float tensor")
        if tuple(v.shape) != shape:
            raise ModelFileError(f"{path}: inconsistent model file: state_dict.{key} has shape {tuple(v.shape)}, "
                                 f"expected {shape} for n_hidden {n_hidden}")
        bad = (~torch.isfinite(v)).nonzero()
        if len(bad):
            at = f"[{', '.join(map(str, bad[0].tolist()))}]" if v.dim() else ""
            raise ModelFileError(f"{path}: state_dict.{key}{at} holds non-finite values ({float(v[tuple(bad[0])]):g})")
    low, high = sd["input_low"].double(), sd["input_high"].double()
    for i in range(N_INPUTS):
        if not (high[i] > low[i] and torch.isfinite(sd["input_high"][i] - sd["input_low"][i])):
            raise ModelFileError(f"{path}: state_dict.input_high[{i}] = {float(high[i]):g} is not above input_low[{i}] "
                                 f"= {float(low[i]):g}: the input map divides by their difference")
    for key in ("input_log", "input_clip"):
        if not torch.all((sd[key] == 0) | (sd[key] == 1)):
            raise ModelFileError(f"{path}: state_dict.{key} must hold 0 or 1")
    if not float(sd["score_scale"]) > 0:
        raise ModelFileError(f"{path}: state_dict.score_scale must be > 0, got {float(sd['score_scale']):g}")
