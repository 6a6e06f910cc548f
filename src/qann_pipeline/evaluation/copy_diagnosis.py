"""Why the supervised Q-ANN copies its Q-table weakly on most training seeds (a study, not a stage).

``python -m qann_pipeline.evaluation.copy_diagnosis --export data/export --models data/models/qann
--qtables data/qtable --seeds 0-4 --out reports/studies/weak_copies``

Per seed it measures the trained copy on disk (``<models>/seed_<s>/qann.pt``) against the labels
it learnt from (``<export>/seed_<s>/samples.parquet``, the training set; ``validation_samples.parquet``,
the teacher's labels on the validation worlds, which the stage's early stopping reads):

- label class shares (training and validation);
- validation copy accuracy (the stage's 5-way winner), per-action recall, the confusion matrix,
  the prediction histogram;
- accuracy near obstacles (the smallest *front* sonar below the quantizer's near edge) and far;
  on the near samples the share of "missed turns" (the teacher turns, the copy goes forward);
- the hidden layer: the share of activations h near 0 or 1 (saturation), units that hardly vary
  (dead), and the output rows' spread: pairwise distances between the rows W_m relative to the
  spread of h (its RMS distance from its mean), and how far the rows sit outside the hidden
  layer's range [0, 1]^n (a row outside it can never be matched by a sigmoid activation);
- the training curve's best epoch (``--curve``, the stage's CSV);
- closed loop on the VALIDATION worlds (the rollout engine, as :class:`.retrain.TaskEvaluator`):
  success, collision, timeout, and along the copy's own trajectories its agreement with the
  table's label (on-policy accuracy, near and far) and the action it took at the step before each
  collision; the teacher's (the Q-table's) own success on the same tasks for reference.

Then it tests causes by intervention: ``train_ann`` (the stage's code path, seeded, on the same
data and validation labels) with ONE change to the config the model on disk was trained with
(its file's ``meta.ann``), each measured as above. The epochs are capped (``--epochs``, default
100: the stage's validation accuracy has plateaued by then) so a ``baseline`` arm is retrained
under the same cap. The test worlds are never read.

``--extra`` adds two-change arms (:func:`extra_arms`: fresh init draws of the arms that matter and
the paper's own output rules with one of the project's readings); ``--arm NAME:key=value,...`` any
other; ``--replot`` redraws the figures and the CSV from an existing ``diagnosis.json``. The
(seed, arm) jobs run on ``--jobs`` worker processes.

Writes (atomically) ``diagnosis.json``, ``diagnosis.csv`` (one row per seed and arm; arm ``disk``:
the model on disk) and ``figures/*.png`` under ``--out``; a study's page is its README.md there.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
import typing
from functools import partial
from pathlib import Path

import numpy as np

N_ACTIONS = 5
FORWARD = 0
SAT_EPS = 0.05  # h below this or above 1 - this counts as saturated
DEAD_STD = 0.02  # a hidden unit whose std over the validation samples is below this carries ~nothing
VANISHED_LOSS = 0.499  # a one-hot target's MSE/2 when every score is ~0: the rows have left every h
FRONT_DEG = 45.0  # sonars within +-45 deg of the heading are the front ones (30, 10, -10, -30 deg)


# -- the measurements (pure numpy; tests/test_copy_diagnosis.py checks them) -----------------------


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,2,5-6"`` -> [0, 2, 5, 6]."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    if not out or len(set(out)) != len(out) or min(out) < 0:
        raise ValueError(f"--seeds: expected distinct seeds >= 0 such as 0-4, got {text!r}")
    return out


def class_shares(y, n: int = N_ACTIONS) -> np.ndarray:
    """Share of each class 0..n-1 in ``y`` (zeros for an empty ``y``)."""
    y = np.asarray(y, dtype=np.int64)
    counts = np.bincount(y, minlength=n)[:n].astype(np.float64)
    return counts / max(len(y), 1)


def confusion_matrix(y_true, y_pred, n: int = N_ACTIONS) -> np.ndarray:
    """(n, n) counts: row = the label (the teacher's action), column = the copy's prediction."""
    y_true, y_pred = np.asarray(y_true, dtype=np.int64), np.asarray(y_pred, dtype=np.int64)
    if y_true.shape != y_pred.shape:
        raise ValueError("labels and predictions differ in length")
    cm = np.zeros((n, n), dtype=np.int64)
    np.add.at(cm, (y_true, y_pred), 1)
    return cm


def recalls(cm: np.ndarray) -> np.ndarray:
    """Per-class recall from a confusion matrix (NaN for a class without labels)."""
    cm = np.asarray(cm, dtype=np.float64)
    rows = cm.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(rows > 0, np.diag(cm) / np.where(rows > 0, rows, 1.0), np.nan)


def front_sonars(angles_deg, within: float = FRONT_DEG) -> list[int]:
    """Indices of the sonars whose angle lies within +-``within`` degrees of the heading."""
    return [k for k, a in enumerate(angles_deg) if abs(float(a)) <= within]


def near_mask(x, sonar_idx, edge: float) -> np.ndarray:
    """Rows of ``x`` (n, 10; sonar ranges in m) whose smallest sonar among ``sonar_idx`` is below
    ``edge`` (the quantizer's near/far edge)."""
    x = np.asarray(x, dtype=np.float64)
    return x[:, list(sonar_idx)].min(axis=1) < edge


def split_accuracy(y, pred, mask) -> dict:
    """Accuracy on the rows where ``mask`` holds (``near``) and where it does not (``far``), with
    counts; and, on each side, the share of rows whose label is not forward that the copy
    predicts forward ("missed turns") and the forward share of labels and predictions."""
    y, pred, mask = np.asarray(y), np.asarray(pred), np.asarray(mask, dtype=bool)
    out: dict = {}
    for name, m in (("near", mask), ("far", ~mask)):
        yy, pp = y[m], pred[m]
        turn = yy != FORWARD
        out[name] = {
            "n": int(m.sum()),
            "accuracy": float(np.mean(yy == pp)) if len(yy) else None,
            "missed_turns": float(np.mean(pp[turn] == FORWARD)) if turn.any() else None,
            "label_forward_share": float(np.mean(yy == FORWARD)) if len(yy) else None,
            "pred_forward_share": float(np.mean(pp == FORWARD)) if len(yy) else None,
        }
    out["near_share"] = float(mask.mean()) if len(mask) else None
    return out


def saturation(h, eps: float = SAT_EPS, dead_std: float = DEAD_STD) -> dict:
    """The hidden activations ``h`` (n, n_hidden): shares of entries below ``eps`` and above
    ``1 - eps``, their sum, each unit's std and the number of units whose std is below
    ``dead_std`` (they give every input nearly the same value)."""
    h = np.asarray(h, dtype=np.float64)
    low, high = float(np.mean(h < eps)), float(np.mean(h > 1 - eps))
    std = h.std(axis=0)
    return {"low": low, "high": high, "saturated": low + high, "unit_std": std.tolist(),
            "dead_units": int(np.sum(std < dead_std)), "n_hidden": int(h.shape[1])}


def pairwise_distances(rows) -> np.ndarray:
    """(m, m) Euclidean distances between the rows of ``rows``."""
    r = np.asarray(rows, dtype=np.float64)
    return np.sqrt(((r[:, None, :] - r[None, :, :]) ** 2).sum(axis=2))


def row_spread(rows, h, motion: int = 4) -> dict:
    """The output rows against the hidden activations: pairwise row distances (all rows; min and
    mean over the ``motion`` rows the controller chooses among), the spread of h (the RMS distance
    of h from its mean), their ratio, each row's distance to the nearest h and to the hypercube
    [0, 1]^n (how far it sits outside the range any sigmoid activation can reach)."""
    rows = np.asarray(rows, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    d = pairwise_distances(rows)
    iu = np.triu_indices(motion, k=1)
    dm = d[:motion, :motion][iu]
    spread = float(np.sqrt(((h - h.mean(axis=0)) ** 2).sum(axis=1).mean())) if len(h) else float("nan")
    to_h = np.sqrt(((rows[:, None, :] - h[None, :, :]) ** 2).sum(axis=2)).min(axis=1) if len(h) else \
        np.full(len(rows), np.nan)
    outside = np.sqrt((np.clip(rows, None, 0.0) ** 2 + np.clip(rows - 1.0, 0.0, None) ** 2).sum(axis=1))
    mean_d = float(dm.mean()) if dm.size else float("nan")
    return {"pairwise": d.tolist(), "min_motion_distance": float(dm.min()) if dm.size else float("nan"),
            "mean_motion_distance": mean_d, "h_spread": spread,
            "ratio": mean_d / spread if spread > 0 else float("inf"),
            "row_to_nearest_h": to_h.tolist(), "row_outside_unit_cube": outside.tolist(),
            "max_abs_row": float(np.abs(rows).max())}


def best_epoch(curve_rows) -> dict:
    """The best epoch (the first with the highest validation accuracy, as the stage's early
    stopping keeps it), the epochs run and the accuracies at the best epoch, from curve rows
    (dicts with epoch, train_accuracy, val_accuracy)."""
    rows = [r for r in curve_rows if r.get("val_accuracy") is not None]
    if not rows:
        return {"best_epoch": None, "epochs_run": len(curve_rows)}
    best = rows[0]
    for r in rows[1:]:
        if r["val_accuracy"] > best["val_accuracy"]:
            best = r
    first = rows[0]
    out = {"best_epoch": int(best["epoch"]), "epochs_run": len(curve_rows),
           "val_accuracy_best": float(best["val_accuracy"]), "train_accuracy_best": float(best["train_accuracy"]),
           "val_accuracy_epoch1": float(first["val_accuracy"])}
    losses = [float(r["loss"]) for r in curve_rows if r.get("loss") is not None]
    if losses:  # 0.5: every score exp(-beta d) has vanished (rows far from every h): eq. (6) has no gradient
        out.update({"final_loss": losses[-1], "max_loss": max(losses),
                    "vanished_epochs": int(sum(v > VANISHED_LOSS for v in losses))})
    return out


def onpolicy_summary(obs, actions, labels, episode, outcome, near, n: int = N_ACTIONS) -> dict:
    """Along the copy's own trajectories: ``obs`` (k, 10) the observations it acted on, ``actions``
    its actions, ``labels`` the table's action there, ``episode`` each step's episode, ``outcome``
    per episode (0 success, 1 collision, 2 timeout), ``near`` (k,) bool. Returns its agreement with
    the table (all, near, far), the share of steps near obstacles, and, over the collisions, the
    copy's action and the table's label at the last step before the crash."""
    actions, labels = np.asarray(actions, dtype=np.int64), np.asarray(labels, dtype=np.int64)
    episode, near = np.asarray(episode, dtype=np.int64), np.asarray(near, dtype=bool)
    outcome = np.asarray(outcome, dtype=np.int64)
    agree = actions == labels

    def mean(m):
        return float(agree[m].mean()) if m.any() else None

    last_act, last_lab = [], []
    for e in np.flatnonzero(outcome == 1):
        steps = np.flatnonzero(episode == e)
        if steps.size:
            last_act.append(actions[steps[-1]])
            last_lab.append(labels[steps[-1]])
    last_act, last_lab = np.array(last_act, dtype=np.int64), np.array(last_lab, dtype=np.int64)
    return {
        "steps": int(len(actions)),
        "agreement": mean(np.ones(len(actions), bool)),
        "agreement_near": mean(near),
        "agreement_far": mean(~near),
        "near_share": float(near.mean()) if len(near) else None,
        "pred_shares": class_shares(actions, n).tolist(),
        "label_shares": class_shares(labels, n).tolist(),
        "collisions": int(len(last_act)),
        "crash_action_shares": class_shares(last_act, n).tolist() if len(last_act) else None,
        "crash_label_shares": class_shares(last_lab, n).tolist() if len(last_lab) else None,
        "crash_disagree": float(np.mean(last_act != last_lab)) if len(last_act) else None,
    }


# -- the network -------------------------------------------------------------------------------


def hidden_and_predictions(model, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, the 5-way winner (the stage's accuracy), the winner among the 4 motion rows (the
    controller's choice where the stop rule does not hold))."""
    import torch

    with torch.no_grad():
        h = model.hidden_activations(torch.as_tensor(np.array(x, dtype=np.float32))).numpy().astype(np.float64)
    rows = model.prototypes.detach().numpy().astype(np.float64)
    d = ((h[:, None, :] - rows[None, :, :]) ** 2).sum(axis=2)
    return h, d.argmin(axis=1), d[:, :4].argmin(axis=1)


def measure_copy(model, x, y, near, names) -> dict:
    """Every offline measurement of one copy on the validation samples (x, y)."""
    h, pred, _ = hidden_and_predictions(model, x)
    cm = confusion_matrix(y, pred)
    rec = recalls(cm)
    rows = model.prototypes.detach().numpy().astype(np.float64)
    return {
        "accuracy": float(np.mean(pred == y)),
        "recall": {names[m]: (None if np.isnan(rec[m]) else float(rec[m])) for m in range(N_ACTIONS)},
        "confusion": cm.tolist(),
        "pred_shares": class_shares(pred).tolist(),
        "label_shares": class_shares(y).tolist(),
        "near_far": split_accuracy(y, pred, near),
        "hidden": saturation(h),
        "rows": row_spread(rows, h),
    }


# -- closed loop on the validation worlds ------------------------------------------------------


def _recording_controller(model, goal_radius: float, log: dict):
    """An :class:`~qann_pipeline.learners.controllers.ANNController` whose batch form records every step
    (episode, observation, action) into ``log``. ``run_episodes`` resets the slots in episode
    order, so the k-th reset starts episode k."""
    from ..learners.controllers import ANNBatch, ANNController, BatchPolicy

    class Recorder(BatchPolicy):
        def __init__(self, inner):
            self.inner = inner
            self.slot_episode: dict[int, int] = {}
            self.count = 0

        def reset(self, slot: int) -> None:
            self.slot_episode[slot] = self.count
            self.count += 1

        def motion_actions(self, obs, slots):
            return self.inner.motion_actions(obs, slots)

        def observe(self, slots, obs, actions, rewards, next_obs, dones):
            log["episode"].append(np.array([self.slot_episode[s] for s in slots.tolist()], dtype=np.int64))
            log["obs"].append(np.array(obs, dtype=np.float64))
            log["action"].append(np.array(actions, dtype=np.int64))

    class RecordingANN(ANNController):
        def batch(self, n_slots: int):
            return Recorder(ANNBatch(self))

    return RecordingANN(model, goal_radius)


class ClosedLoop:
    """The copy (or the table) on every task of the validation worlds, on the batched engine as
    :class:`~qann_pipeline.learners.retrain.TaskEvaluator` runs it (no sensor noise here: every episode is
    deterministic); labels the copy's steps by the table."""

    def __init__(self, worlds, env_cfg, reward_cfg, table, quantizer, front, edge: float):
        from ..learners.retrain import TaskEvaluator

        self.ev = TaskEvaluator(worlds, env_cfg, reward_cfg, 0)
        self.env_cfg = env_cfg
        self.table, self.quantizer = table, quantizer
        self.front, self.edge = front, edge

    def teacher(self) -> dict:
        from ..learners.controllers import QTableController

        return self.ev(QTableController(self.table.q, self.table.visits, self.quantizer, self.env_cfg.goal_radius))

    def __call__(self, model) -> dict:
        from ..learners.controllers import run_episodes
        from ..learners.export import label_observations

        log: dict = {"episode": [], "obs": [], "action": []}
        ctl = _recording_controller(model, self.env_cfg.goal_radius, log)
        res = run_episodes(self.ev.engine, ctl, [(w, t, None) for w, t in self.ev.jobs])
        outcome = np.array([0 if r.success else (1 if r.collision else 2) for r in res], dtype=np.int64)
        obs = np.concatenate(log["obs"]) if log["obs"] else np.zeros((0, 10))
        act = np.concatenate(log["action"]) if log["action"] else np.zeros(0, np.int64)
        ep = np.concatenate(log["episode"]) if log["episode"] else np.zeros(0, np.int64)
        _, labels = label_observations(obs.astype(np.float32), self.table.q, self.quantizer, self.env_cfg.goal_radius)
        ok = [r for r in res if r.success]
        return {
            "success_rate": float(np.mean(outcome == 0)), "collision_rate": float(np.mean(outcome == 1)),
            "timeout_rate": float(np.mean(outcome == 2)), "episodes": len(res),
            "mean_path_length": float(np.mean([r.path_length for r in ok])) if ok else None,
            "onpolicy": onpolicy_summary(obs, act, labels, ep, outcome, near_mask(obs, self.front, self.edge)),
        }


# -- interventions ----------------------------------------------------------------------------


def output_rules() -> tuple[str, ...]:
    """The values ``ANNConfig.output_rule`` accepts in the code as it is now (read from the type)."""
    from ..learners.ann import ANNConfig

    hint = typing.get_type_hints(ANNConfig)["output_rule"]
    return tuple(str(v) for v in typing.get_args(hint))


def init_measure(cfg, x, y, low, high, seed: int, xv, yv) -> dict | None:
    """The network as ``train_ann`` starts it (each row at its action's mean hidden activation):
    its validation accuracy, forward share and row spread. None where ``ann`` has no such helper."""
    from ..learners import ann

    make = getattr(ann, "_init_model", None)
    if make is None:
        return None
    try:
        model = make(cfg, np.array(x, dtype=np.float32), np.array(y, dtype=np.int64), low, high, seed)
    except Exception:  # noqa: BLE001 - a changed private helper: no init measurement
        return None
    h, pred, _ = hidden_and_predictions(model, xv)
    rw = row_spread(model.prototypes.detach().numpy(), h)
    return {"accuracy": float(np.mean(pred == yv)), "pred_forward": float(np.mean(pred == FORWARD)),
            "row_ratio": rw["ratio"], "min_motion_distance": rw["min_motion_distance"], "h_spread": rw["h_spread"],
            "saturated": saturation(h)["saturated"]}


def default_arms(base) -> list[tuple[str, dict, int]]:
    """(name, ANNConfig changes, torch seed offset): ONE change each against ``base``."""
    arms: list[tuple[str, dict, int]] = [("baseline", {}, 0)]
    for scaling in ("standard", "log_sonar"):
        if scaling != base.input_scaling:
            arms.append((f"input_{scaling}", {"input_scaling": scaling}, 0))
    arms.append(("balanced" if base.class_weights != "balanced" else "unweighted",
                 {"class_weights": "none" if base.class_weights == "balanced" else "balanced"}, 0))
    arms.append(("init_seed+100", {}, 100))
    for rule in output_rules():
        if rule == base.output_rule:
            continue
        try:  # a value kept in the type only to be refused (e.g. a renamed rule) is no arm
            dataclasses.replace(base, output_rule=rule).check("ann")
        except Exception:  # noqa: BLE001
            continue
        arms.append((f"rule_{rule}", {"output_rule": rule}, 0))
    return arms


def extra_arms() -> list[tuple[str, dict, int]]:
    """``--extra``: the variance of a fresh init draw for the arms that matter, and the paper's own
    output rules combined with ONE of the project's readings (input scaling, class balance): two
    changes against the default, to ask whether a fix exists within the paper's rules."""
    arms: list[tuple[str, dict, int]] = [("baseline_init+200", {}, 200),
                                         ("input_log_sonar_init+100", {"input_scaling": "log_sonar"}, 100)]
    rules = output_rules()
    if "eq6" in rules:
        arms.append(("rule_eq6_init+100", {"output_rule": "eq6"}, 100))
    if "winner" in rules:
        arms += [("rule_winner_init+100", {"output_rule": "winner"}, 100),
                 ("winner+log_sonar", {"output_rule": "winner", "input_scaling": "log_sonar"}, 0),
                 ("winner+standard", {"output_rule": "winner", "input_scaling": "standard"}, 0),
                 ("winner+balanced", {"output_rule": "winner", "class_weights": "balanced"}, 0)]
    if "target_row" in rules:
        arms.append(("target_row+standard", {"output_rule": "target_row", "input_scaling": "standard"}, 0))
    return arms


def parse_arm(text: str) -> tuple[str, dict, int]:
    """``name:key=value,key=value`` (``seed_offset=N`` moves the torch seed) -> an arm."""
    name, _, spec = text.partition(":")
    changes: dict = {}
    offset = 0
    for item in filter(None, (s.strip() for s in spec.split(","))):
        key, _, value = item.partition("=")
        if key == "seed_offset":
            offset = int(value)
            continue
        for cast in (int, float):
            try:
                value = cast(value)
                break
            except ValueError:
                pass
        changes[key] = value
    return name.strip(), changes, offset


# -- one seed ---------------------------------------------------------------------------------


def _prepare(seed: int, ctx: dict) -> dict:
    """One seed's inputs: its training set (the stage's :func:`~qann_pipeline.learners.ann_data.training_set`
    under the config its model on disk was trained with), validation labels, model, table, and
    the closed-loop evaluator on the validation worlds."""
    import pandas as pd

    from ..core.config import parse
    from ..learners.ann import ANNConfig, load_model
    from ..learners.ann_data import training_set
    from ..learners.export import OBS_COLUMNS, quantizer_for
    from ..learners.qtable import load_qtable

    sd = Path(ctx["export"]) / f"seed_{seed}"
    samples = pd.read_parquet(sd / "samples.parquet")
    tables = pd.read_parquet(sd / "tables.parquet")
    val = pd.read_parquet(sd / "validation_samples.parquet")
    model, meta = load_model(Path(ctx["models"]) / f"seed_{seed}" / "qann.pt")
    a_cfg = parse(ANNConfig, meta.get("ann", ctx["ann_params"]), "ann")
    table = load_qtable(Path(ctx["qtables"]) / f"seed_{seed}" / "qtable.npz")
    quantizer = quantizer_for(table, ctx["env"], ctx["train_worlds"])
    edge = float(table.quantization.sonar_edges[0])
    data = training_set(samples, tables, a_cfg, where=str(sd))
    xv, yv = val[OBS_COLUMNS].to_numpy(np.float64), val["label"].to_numpy().astype(np.int64)
    loop = ClosedLoop(ctx["val_worlds"], ctx["env"], ctx["reward"], table, quantizer, ctx["front"], edge)
    return {"model": model, "a_cfg": a_cfg, "data": data, "xv": xv, "yv": yv, "edge": edge, "loop": loop,
            "near_v": near_mask(xv, ctx["front"], edge)}


def _job(item: tuple[int, int | None], ctx: dict) -> dict:
    """One (seed, arm) of the study (runs in a worker process): arm None measures the copy on
    disk (and the labels and the teacher), arm k retrains ``ctx["arms"][k]`` and measures it."""
    from ..core.reproducible import deterministic_torch
    from ..envs.config import ACTION_NAMES
    from ..learners.ann import train_ann

    deterministic_torch()
    seed, k = item
    t0 = time.perf_counter()
    names = list(ACTION_NAMES)
    log = ctx["log"]
    p = _prepare(seed, ctx)
    a_cfg, data, xv, yv, near_v, loop = p["a_cfg"], p["data"], p["xv"], p["yv"], p["near_v"], p["loop"]
    low, high = ctx["low"], ctx["high"]
    if k is None:
        out: dict = {"seed": seed, "ann": dataclasses.asdict(a_cfg), "near_edge": p["edge"],
                     "labels": {"train_shares": class_shares(data.y).tolist(),
                                "val_shares": class_shares(yv).tolist(),
                                "n_train": int(len(data.y)), "n_val": int(len(yv)),
                                "train_near_share": float(near_mask(data.x, ctx["front"], p["edge"]).mean()),
                                "val_near_share": float(near_v.mean()),
                                "train_near_label_shares": class_shares(
                                    data.y[near_mask(data.x, ctx["front"], p["edge"])]).tolist(),
                                "val_near_label_shares": class_shares(yv[near_v]).tolist()}}
        out["teacher"] = loop.teacher()
        disk = measure_copy(p["model"], xv, yv, near_v, names)
        disk["curve"] = best_epoch(ctx["curves"].get(seed, []))
        disk["closed_loop"] = loop(p["model"])
        disk["init"] = init_measure(a_cfg, data.x, data.y, low, high, seed, xv, yv)
        out["disk"] = disk
        out["wall_s"] = time.perf_counter() - t0
        log(f"seed {seed}: disk copy accuracy {disk['accuracy']:.3f}, validation success "
            f"{disk['closed_loop']['success_rate']:.2f} (teacher {out['teacher']['success_rate']:.2f})")
        return out
    name, changes, offset = ctx["arms"][k]
    try:
        cfg = dataclasses.replace(a_cfg, **changes, epochs=min(ctx["epochs"], a_cfg.epochs))
        cfg.check("ann")
    except Exception as exc:  # noqa: BLE001 - an arm the code does not support is reported, not fatal
        log(f"seed {seed}: arm {name} skipped ({exc})")
        return {"changes": changes, "seed_offset": offset, "error": f"{type(exc).__name__}: {exc}"}
    res = train_ann(data.x, data.y, data.state_ids, cfg, low, high, action_names=names,
                    validation=(xv.astype(np.float32), yv), seed=seed + offset, weights=data.weights,
                    targets=data.targets)
    m = measure_copy(res.model, xv, yv, near_v, names)
    m["curve"] = best_epoch(res.curve)
    m["init"] = init_measure(cfg, data.x, data.y, low, high, seed + offset, xv, yv)
    m["val_accuracy_train_ann"] = res.val_accuracy
    m["closed_loop"] = loop(res.model)
    m.update({"changes": changes, "seed_offset": offset, "wall_s": time.perf_counter() - t0})
    log(f"seed {seed}: arm {name:<20} accuracy {m['accuracy']:.3f}, forward predicted "
        f"{m['pred_shares'][FORWARD]:.2f}, validation success {m['closed_loop']['success_rate']:.2f} "
        f"({m['curve']['epochs_run']} epochs, {m['wall_s']:.0f} s)")
    return m


def run_study(seeds, ctx: dict, jobs: int) -> list[dict]:
    """Every (seed, arm) job on ``jobs`` worker processes; one result per seed with its ``arms``."""
    from ..core.seeds import per_seed

    items = [(s, None) for s in seeds] + [(s, k) for k in range(len(ctx["arms"])) for s in seeds]
    outs = per_seed(partial(_job, ctx=ctx), items, jobs, "copy_diagnosis", progress=False)
    by_item = dict(zip(items, outs))
    results = []
    for s in seeds:
        r = by_item[(s, None)]
        r["arms"] = {ctx["arms"][k][0]: by_item[(s, k)] for k in range(len(ctx["arms"]))}
        r["wall_s"] += sum(a.get("wall_s", 0.0) for a in r["arms"].values())
        results.append(r)
    return results


def _print(msg: str) -> None:
    print(msg, flush=True)


# -- the table and the figures ------------------------------------------------------------------


def flat_rows(results: list[dict], names) -> list[dict]:
    """One CSV row per seed and arm (``disk``: the model on disk)."""
    rows = []
    for r in results:
        for arm, m in [("disk", r["disk"])] + list(r["arms"].items()):
            if "error" in m:
                rows.append({"seed": r["seed"], "arm": arm, "error": m["error"]})
                continue
            cl, nf, hid, rw = m["closed_loop"], m["near_far"], m["hidden"], m["rows"]
            op = cl["onpolicy"]
            row = {"seed": r["seed"], "arm": arm, "val_accuracy": m["accuracy"],
                   "acc_near": nf["near"]["accuracy"], "acc_far": nf["far"]["accuracy"],
                   "missed_turns_near": nf["near"]["missed_turns"], "pred_forward": m["pred_shares"][FORWARD],
                   "label_forward": m["label_shares"][FORWARD]}
            row.update({f"recall_{n}": m["recall"][n] for n in names})
            row.update({"saturated": hid["saturated"], "dead_units": hid["dead_units"],
                        "row_ratio": rw["ratio"], "min_row_distance": rw["min_motion_distance"],
                        "h_spread": rw["h_spread"], "max_abs_row": rw["max_abs_row"],
                        "init_accuracy": (m.get("init") or {}).get("accuracy"),
                        "init_row_ratio": (m.get("init") or {}).get("row_ratio"),
                        "final_loss": m["curve"].get("final_loss"),
                        "vanished_epochs": m["curve"].get("vanished_epochs"),
                        "best_epoch": m["curve"].get("best_epoch"), "epochs_run": m["curve"].get("epochs_run"),
                        "val_success": cl["success_rate"], "val_collision": cl["collision_rate"],
                        "val_timeout": cl["timeout_rate"], "onpolicy_agreement": op["agreement"],
                        "onpolicy_agreement_near": op["agreement_near"],
                        "onpolicy_near_share": op["near_share"],
                        "crash_forward_share": (op["crash_action_shares"] or [None])[0],
                        "teacher_val_success": r["teacher"]["success_rate"]})
            rows.append(row)
    return rows


def spearman(a, b) -> float | None:
    """Spearman's rank correlation of two sequences (average ranks for ties; pairs with a None
    dropped); None with fewer than 3 pairs or a constant side."""
    pairs = [(float(x), float(y)) for x, y in zip(a, b) if x is not None and y is not None
             and np.isfinite(float(x)) and np.isfinite(float(y))]
    if len(pairs) < 3:
        return None

    def ranks(v):
        v = np.asarray(v)
        order = np.argsort(v, kind="mergesort")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for val in np.unique(v):  # ties share their mean rank
            m = v == val
            r[m] = r[m].mean()
        return r

    ra, rb = ranks([p[0] for p in pairs]), ranks([p[1] for p in pairs])
    if ra.std() == 0 or rb.std() == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])


ASSOCIATED = ("val_accuracy", "acc_near", "acc_far", "missed_turns_near", "pred_forward", "recall_left",
              "recall_right", "saturated", "row_ratio", "onpolicy_agreement", "onpolicy_agreement_near",
              "crash_forward_share")


def association(rows: list[dict], target: str = "val_success") -> dict:
    """Spearman's correlation of ``target`` with each offline measurement over every copy
    (``rows`` of :func:`flat_rows`; the ``disk`` rows left out: they repeat a baseline)."""
    rows = [r for r in rows if r.get("arm") != "disk" and "error" not in r]
    return {"n_copies": len(rows),
            **{k: spearman([r.get(k) for r in rows], [r.get(target) for r in rows]) for k in ASSOCIATED}}


def arm_summary(rows: list[dict]) -> list[dict]:
    """Per arm, over the seeds: mean validation accuracy, forward share, accuracy near obstacles,
    missed turns near, validation success, and on how many seeds the success reaches 0.3."""
    out = []
    arms = []
    for r in rows:
        if r["arm"] not in arms:
            arms.append(r["arm"])
    for a in arms:
        rs = [r for r in rows if r["arm"] == a and "error" not in r]
        if not rs:
            continue

        def mean(k, rs=rs):
            v = [r[k] for r in rs if r.get(k) is not None]
            return float(np.mean(v)) if v else None

        out.append({"arm": a, "seeds": len(rs), "val_accuracy": mean("val_accuracy"),
                    "pred_forward": mean("pred_forward"), "acc_near": mean("acc_near"),
                    "missed_turns_near": mean("missed_turns_near"), "val_success": mean("val_success"),
                    "min_success": float(min(r["val_success"] for r in rs)),
                    "seeds_success_0.3": int(sum(r["val_success"] >= 0.3 for r in rs))})
    return out


def _save(fig, path: Path) -> None:
    """A figure written to a temporary sibling and renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp.png")
    os.close(fd)
    try:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def figures(results: list[dict], curves: dict, names, out: Path) -> list[str]:
    """Every figure of the study under ``out/figures``, in order; returns their paths relative to ``out``."""
    import matplotlib

    matplotlib.use("Agg")

    short = [n[:3] for n in names]
    written: list[str] = []

    def save(fig, name):
        _save(fig, out / "figures" / name)
        written.append(f"figures/{name}")

    _figure_confusion(results, short, save)
    _figure_predictions(results, short, save)
    _figure_near_far(results, save)
    _figure_onpolicy(results, names, save)
    _figure_hidden_rows(results, save)
    if curves:
        _figure_curves([r["seed"] for r in results], curves, save)
    arm_names = _arm_names(results)
    if arm_names:
        _figure_interventions(results, arm_names, save)
    _figure_success_vs_offline(results, names, save)
    return written


def _figure_confusion(results: list[dict], short: list[str], save) -> None:
    """Figure 1: the validation confusion matrices of the copies on disk (row-normalised: each row
    is one teacher action)."""
    from matplotlib.figure import Figure

    k = len(results)
    fig = Figure(figsize=(3.1 * k, 3.3))
    for i, r in enumerate(results):
        ax = fig.add_subplot(1, k, i + 1)
        cm = np.array(r["disk"]["confusion"], dtype=float)
        norm = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
        ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
        for a in range(N_ACTIONS):
            for b in range(N_ACTIONS):
                ax.text(b, a, f"{norm[a, b]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if norm[a, b] > 0.6 else "black")
        ax.set_xticks(range(N_ACTIONS), short)
        ax.set_yticks(range(N_ACTIONS), short)
        ax.set_title(f"seed {r['seed']}: acc {r['disk']['accuracy']:.2f}, "
                     f"succ {r['disk']['closed_loop']['success_rate']:.2f}", fontsize=9)
        ax.set_xlabel("copy's prediction")
        if i == 0:
            ax.set_ylabel("teacher's label")
    fig.suptitle("Validation confusion matrices of the copies on disk (row-normalised)", fontsize=10)
    save(fig, "confusion.png")


def _figure_predictions(results: list[dict], short: list[str], save) -> None:
    """Figure 2: the teacher's label shares against the copy's prediction shares, per seed."""
    from matplotlib.figure import Figure

    k = len(results)
    fig = Figure(figsize=(3.1 * k, 3.0))
    for i, r in enumerate(results):
        ax = fig.add_subplot(1, k, i + 1, sharey=fig.axes[0] if i else None)
        xs = np.arange(N_ACTIONS)
        ax.bar(xs - 0.2, r["disk"]["label_shares"], 0.4, label="teacher's labels")
        ax.bar(xs + 0.2, r["disk"]["pred_shares"], 0.4, label="copy's predictions")
        ax.set_xticks(xs, short)
        ax.set_title(f"seed {r['seed']}", fontsize=9)
        if i == 0:
            ax.set_ylabel("share of validation samples")
            ax.legend(fontsize=7)
    save(fig, "predictions.png")


def _figure_near_far(results: list[dict], save) -> None:
    """Figure 3: accuracy near obstacles and far, missed turns, and validation success against the
    teacher's."""
    from matplotlib.figure import Figure

    seeds = [r["seed"] for r in results]
    fig = Figure(figsize=(11, 3.2))
    xs = np.arange(len(results))
    panels = (
        ([r["disk"]["near_far"]["near"]["accuracy"] for r in results], "near (front < edge)",
         [r["disk"]["near_far"]["far"]["accuracy"] for r in results], "far", "copy accuracy on validation samples"),
        ([r["disk"]["near_far"]["near"]["missed_turns"] for r in results], "near",
         [r["disk"]["near_far"]["far"]["missed_turns"] for r in results], "far",
         "missed turns: teacher turns, copy goes forward"),
        ([r["disk"]["closed_loop"]["success_rate"] for r in results], "copy",
         [r["teacher"]["success_rate"] for r in results], "its Q-table", "success on the validation worlds"),
    )
    for i, (left, left_label, right, right_label, title) in enumerate(panels, start=1):
        ax = fig.add_subplot(1, 3, i)
        ax.bar(xs - 0.2, left, 0.4, label=left_label)
        ax.bar(xs + 0.2, right, 0.4, label=right_label)
        ax.set_xticks(xs, [str(s) for s in seeds])
        ax.set_xlabel("seed")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    save(fig, "near_far.png")


def _figure_onpolicy(results: list[dict], names, save) -> None:
    """Figure 4: on-policy agreement along the copy's own trajectories, and the action before each
    crash."""
    from matplotlib.figure import Figure

    seeds = [r["seed"] for r in results]
    k = len(results)
    xs = np.arange(k)
    fig = Figure(figsize=(11, 3.2))
    ax = fig.add_subplot(1, 2, 1)
    op = [r["disk"]["closed_loop"]["onpolicy"] for r in results]
    w = 0.27
    ax.bar(xs - w, [o["agreement"] for o in op], w, label="all steps")
    ax.bar(xs, [o["agreement_near"] for o in op], w, label="near obstacles")
    ax.bar(xs + w, [o["agreement_far"] for o in op], w, label="far")
    ax.set_xticks(xs, [str(s) for s in seeds])
    ax.set_xlabel("seed")
    ax.set_title("on-policy agreement with the table (copy's own rollouts)", fontsize=9)
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 2, 2)
    bottom = np.zeros(k)
    for a in range(4):
        vals = np.array([(o["crash_action_shares"] or [0] * N_ACTIONS)[a] for o in op])
        ax.bar(xs, vals, 0.6, bottom=bottom, label=names[a])
        bottom += vals
    for i, o in enumerate(op):
        ax.text(i, 1.02, f"{o['collisions']}", ha="center", fontsize=7)
    ax.set_xticks(xs, [str(s) for s in seeds])
    ax.set_ylim(0, 1.12)
    ax.set_xlabel("seed (number above: collisions of 100)")
    ax.set_title("copy's action at the step before each collision", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    save(fig, "onpolicy.png")


def _figure_hidden_rows(results: list[dict], save) -> None:
    """Figure 5: the hidden layer's saturation, the motion rows' spread against h's, dead units and
    how far the rows sit outside [0, 1]^n."""
    from matplotlib.figure import Figure

    seeds = [r["seed"] for r in results]
    xs = np.arange(len(results))
    fig = Figure(figsize=(11, 3.2))
    ax = fig.add_subplot(1, 3, 1)
    ax.bar(xs - 0.2, [r["disk"]["hidden"]["low"] for r in results], 0.4, label="h < 0.05")
    ax.bar(xs + 0.2, [r["disk"]["hidden"]["high"] for r in results], 0.4, label="h > 0.95")
    ax.set_xticks(xs, [str(s) for s in seeds])
    ax.set_xlabel("seed")
    ax.set_title("hidden saturation (validation samples)", fontsize=9)
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 3, 2)
    ax.bar(xs, [r["disk"]["rows"]["ratio"] for r in results], 0.6)
    ax.set_yscale("log")
    ax.set_xticks(xs, [str(s) for s in seeds])
    ax.set_xlabel("seed")
    ax.set_title("mean motion-row distance / spread of h", fontsize=9)
    ax = fig.add_subplot(1, 3, 3)
    ax.bar(xs - 0.2, [r["disk"]["hidden"]["dead_units"] for r in results], 0.4, label="dead units (std < 0.02)")
    ax.bar(xs + 0.2, [max(r["disk"]["rows"]["row_outside_unit_cube"]) for r in results], 0.4,
           label="max row distance outside [0,1]^n")
    ax.set_yscale("symlog")
    ax.set_xticks(xs, [str(s) for s in seeds])
    ax.set_xlabel("seed")
    ax.legend(fontsize=7)
    save(fig, "hidden_rows.png")


def _figure_curves(seeds: list[int], curves: dict, save) -> None:
    """Figure 6: the stage's training curves (accuracy with the kept epoch, and the eq. (6) loss)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 3.4))
    ax = fig.add_subplot(1, 2, 2)
    for s in seeds:
        c = [row for row in curves.get(s, []) if row.get("loss") is not None]
        if c:
            ax.plot([row["epoch"] for row in c], [row["loss"] for row in c], label=f"seed {s}")
    ax.axhline(0.5, color="grey", ls="--", lw=0.8)
    ax.set_xlabel("epoch")
    ax.set_ylabel("eq. (6) loss (0.5: every score exp(-beta d) ~ 0)")
    ax.set_title("training loss: 0.5 means the rows left every h (no gradient)", fontsize=9)
    ax = fig.add_subplot(1, 2, 1)
    for s in seeds:
        c = curves.get(s)
        if not c:
            continue
        ep = [row["epoch"] for row in c]
        line, = ax.plot(ep, [row["val_accuracy"] for row in c], label=f"seed {s}")
        ax.plot(ep, [row["train_accuracy"] for row in c], ls=":", color=line.get_color())
        b = best_epoch(c)
        if b["best_epoch"]:
            ax.plot([b["best_epoch"]], [b["val_accuracy_best"]], "o", color=line.get_color())
    ax.set_xlabel("epoch")
    ax.set_ylabel("accuracy (solid: validation, dotted: training)")
    ax.set_title("the stage's training curves (dot: the kept epoch)", fontsize=9)
    ax.legend(fontsize=7)
    save(fig, "curves.png")


def _arm_names(results: list[dict]) -> list[str]:
    """Every arm's name over the seeds, in first-seen order."""
    arm_names = []
    for r in results:
        for a in r["arms"]:
            if a not in arm_names:
                arm_names.append(a)
    return arm_names


def _intervention_grid(results: list[dict], arm_names: list[str], get) -> np.ndarray:
    """One metric (``get``) as a (copy on disk + arms, seeds) grid; NaN where missing or failed."""
    grid = np.full((1 + len(arm_names), len(results)), np.nan)
    for i, r in enumerate(results):
        ms = [r["disk"]] + [r["arms"].get(a) for a in arm_names]
        for row, m in enumerate(ms):
            if m is not None and "error" not in m:
                v = get(m)
                grid[row, i] = np.nan if v is None else v
    return grid


def _figure_interventions(results: list[dict], arm_names: list[str], save) -> None:
    """Figure 7: the interventions as heatmaps (rows: the copy on disk, then every arm; columns:
    seeds)."""
    from matplotlib.figure import Figure

    seeds = [r["seed"] for r in results]
    k = len(results)
    labels = ["disk (the stage)"] + arm_names
    metrics = [("validation copy accuracy", lambda m: m["accuracy"], "Greens", (0.3, 0.7)),
               ("forward prediction share", lambda m: m["pred_shares"][FORWARD], "Oranges", (0, 1)),
               ("missed turns near obstacles", lambda m: m["near_far"]["near"]["missed_turns"], "Reds", (0, 1)),
               ("success on the validation worlds", lambda m: m["closed_loop"]["success_rate"], "Blues", (0, 0.8))]
    fig = Figure(figsize=(4.0 * len(metrics), 0.34 * len(labels) + 1.6))
    for j, (title, get, cmap, (vlo, vhi)) in enumerate(metrics):
        ax = fig.add_subplot(1, len(metrics), j + 1)
        grid = _intervention_grid(results, arm_names, get)
        ax.imshow(grid, vmin=vlo, vmax=vhi, cmap=cmap, aspect="auto")
        for a in range(grid.shape[0]):
            for b in range(grid.shape[1]):
                if np.isfinite(grid[a, b]):
                    ax.text(b, a, f"{grid[a, b]:.2f}", ha="center", va="center", fontsize=7,
                            color="white" if grid[a, b] > vlo + 0.65 * (vhi - vlo) else "black")
        ax.set_xticks(range(k), [str(sd) for sd in seeds])
        ax.set_xlabel("seed")
        ax.set_yticks(range(len(labels)), labels if j == 0 else [""] * len(labels), fontsize=7)
        ax.set_title(title, fontsize=9)
    fig.suptitle("train_ann retrained per arm (epochs capped; the same data and validation labels)",
                 fontsize=10, y=1.0 + 0.25 / fig.get_figheight())
    save(fig, "interventions.png")


def _figure_success_vs_offline(results: list[dict], names, save) -> None:
    """Figure 8: what predicts closed-loop success: every copy (disk and arms), coloured by seed."""
    from matplotlib.figure import Figure

    seeds = [r["seed"] for r in results]
    rows = [row for row in flat_rows(results, names) if "error" not in row]
    fig = Figure(figsize=(13, 3.4))
    for j, key in enumerate(("val_accuracy", "acc_near", "missed_turns_near", "pred_forward")):
        ax = fig.add_subplot(1, 4, j + 1)
        for i, sd in enumerate(seeds):
            pts = [(row[key], row["val_success"]) for row in rows if row["seed"] == sd and row.get(key) is not None]
            if pts:
                ax.scatter(*zip(*pts), s=14, label=f"seed {sd}", color=f"C{i}")
            dk = [row for row in rows if row["seed"] == sd and row["arm"] == "disk"]
            if dk and dk[0].get(key) is not None:
                ax.scatter([dk[0][key]], [dk[0]["val_success"]], s=70, facecolors="none", edgecolors=f"C{i}")
        rho = spearman([row.get(key) for row in rows if row["arm"] != "disk"],
                       [row["val_success"] for row in rows if row["arm"] != "disk"])
        ax.set_xlabel(key)
        ax.set_title(f"Spearman {rho:.2f}" if rho is not None else key, fontsize=9)
        if j == 0:
            ax.set_ylabel("validation success")
            ax.legend(fontsize=6)
    fig.suptitle("every retrained copy (circles: the copy on disk): which offline measure tracks success", fontsize=10)
    save(fig, "success_vs_offline.png")


# -- main --------------------------------------------------------------------------------------


def _curves(path: Path) -> dict[int, list[dict]]:
    """The stage's curve CSV (round 0 only) per seed, or {} when absent."""
    if not path.is_file():
        return {}
    import pandas as pd

    df = pd.read_csv(path)
    if "round" in df:
        df = df[df["round"] == 0]
    out = {}
    for s, g in df.groupby("seed"):
        loss = g["loss"] if "loss" in g else [None] * len(g)
        out[int(s)] = [{"epoch": int(e), "train_accuracy": float(t), "val_accuracy": float(v),
                        "loss": None if ls is None else float(ls)}
                       for e, t, v, ls in zip(g["epoch"], g["train_accuracy"], g["val_accuracy"], loss)]
    return out


def _clean(obj):
    """NaN and inf to None (strict JSON), numpy scalars to Python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _parser() -> argparse.ArgumentParser:
    """The study's command line (see the module's docstring)."""
    p = argparse.ArgumentParser(prog="python -m qann_pipeline.evaluation.copy_diagnosis", description=__doc__.split("\n")[0])
    p.add_argument("--export", default="data/export")
    p.add_argument("--models", default="data/models/qann")
    p.add_argument("--qtables", default="data/qtable")
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--out", default="reports/studies/weak_copies")
    p.add_argument("--params", default="params.yaml")
    p.add_argument("--curve", default=None, help="the stage's curve CSV (default: paths.train_ann_curve)")
    p.add_argument("--epochs", type=int, default=100, help="epoch cap of the intervention arms")
    p.add_argument("--jobs", type=int, default=2, help="seeds in parallel (worker processes)")
    p.add_argument("--no-default-arms", action="store_true", help="only the --arm arms")
    p.add_argument("--extra", action="store_true",
                   help="also the init-variance and paper-rule combination arms (extra_arms)")
    p.add_argument("--replot", action="store_true",
                   help="redraw the figures and the CSV from --out/diagnosis.json (no training)")
    p.add_argument("--arm", action="append", default=[],
                   help="an extra arm NAME:key=value,... (ANNConfig fields; seed_offset=N)")
    return p


def _replot(args, cfg, names, out: Path) -> None:
    """``--replot``: the figures, the CSV and diagnosis.json redrawn from ``out/diagnosis.json``."""
    import json

    from ..core.io import atomic_write_csv, atomic_write_json
    from ..core.paths import Paths

    doc = json.loads((out / "diagnosis.json").read_text(encoding="utf-8"))
    results = doc["results"]
    curves = _curves(Path(args.curve) if args.curve else Paths(cfg).train_ann_curve)
    _finish(doc, results, curves, names, out, atomic_write_json, atomic_write_csv)
    print(f"copy_diagnosis: redrew {out} from diagnosis.json", flush=True)


def _study_context(args, cfg) -> dict:
    """What every (seed, arm) job reads (:func:`_job`): the configs, the worlds, the observation
    bounds, the stage's curves, the arms and the front sonars."""
    from ..core.config import section
    from ..core.paths import Paths
    from ..envs.config import EnvConfig
    from ..envs.observation import obs_bounds
    from ..envs.reward import RewardConfig
    from ..learners.ann import ANNConfig
    from ..worlds import load_split

    paths = Paths(cfg)
    env = section(cfg, "env", EnvConfig)
    reward = section(cfg, "reward", RewardConfig)
    ann_params = section(cfg, "ann", ANNConfig)
    train_worlds = load_split(paths.train_worlds, env.robot.radius)
    val_worlds = load_split(paths.validation_worlds, env.robot.radius)
    low, high = obs_bounds(env.sonar, train_worlds)
    curves = _curves(Path(args.curve) if args.curve else paths.train_ann_curve)
    arms = [] if args.no_default_arms else default_arms(ann_params)
    if args.extra:
        arms += extra_arms()
    arms += [parse_arm(a) for a in args.arm]
    front = front_sonars(env.sonar.angles_deg)
    return {"env": env, "reward": reward, "train_worlds": train_worlds, "val_worlds": val_worlds, "low": low,
            "high": high, "export": args.export, "models": args.models, "qtables": args.qtables,
            "ann_params": dataclasses.asdict(ann_params), "front": front, "curves": curves, "arms": arms,
            "epochs": args.epochs, "log": _print}


def _print_arm_summary(arm_summary: list[dict]) -> None:
    """One progress line per arm: its mean accuracy, forward share, missed turns and success."""
    for row in arm_summary:
        missed = row["missed_turns_near"]
        print(f"  {row['arm']:<26} accuracy {row['val_accuracy']:.3f}  forward {row['pred_forward']:.2f}  "
              f"missed turns near {'n/a' if missed is None else f'{missed:.2f}'}"
              f"  success {row['val_success']:.3f} (min {row['min_success']:.2f}, >= 0.3 on "
              f"{row['seeds_success_0.3']}/{row['seeds']})", flush=True)


def main(argv=None) -> int:
    """Run the study (or ``--replot``) and write diagnosis.json, diagnosis.csv and the figures."""
    args = _parser().parse_args(argv)
    start = time.perf_counter()
    from ..core.config import load_params
    from ..core.io import atomic_write_csv, atomic_write_json
    from ..envs.config import ACTION_NAMES

    names = list(ACTION_NAMES)
    out = Path(args.out)
    cfg = load_params(args.params)
    if args.replot:
        _replot(args, cfg, names, out)
        return 0
    seeds = parse_seeds(args.seeds)
    ctx = _study_context(args, cfg)
    arms, front, curves = ctx["arms"], ctx["front"], ctx["curves"]
    print(f"copy_diagnosis: seeds {seeds}, {len(arms)} arms ({', '.join(a[0] for a in arms)}), epochs capped at "
          f"{args.epochs}, output rules in ANNConfig: {', '.join(output_rules())}; front sonars {front}; "
          f"{len(ctx['val_worlds'])} validation worlds", flush=True)
    results = _clean(run_study(seeds, ctx, args.jobs))
    wall = time.perf_counter() - start
    doc = {"command": "python -m qann_pipeline.evaluation.copy_diagnosis " + " ".join(sys.argv[1:] if argv is None else argv),
           "seeds": seeds, "epochs_cap": args.epochs, "jobs": args.jobs, "front_sonars": front,
           "output_rules_available": list(output_rules()),
           "arms": [{"name": n, "changes": c, "seed_offset": o} for n, c, o in arms],
           "actions": names, "compute_wall_s": wall}
    _finish(doc, results, {s: curves.get(s, []) for s in seeds}, names, out, atomic_write_json, atomic_write_csv)
    doc["wall_s"] = time.perf_counter() - start
    atomic_write_json(out / "diagnosis.json", _clean(doc))
    _print_arm_summary(doc["arm_summary"])
    print(f"copy_diagnosis: wrote {out}/diagnosis.json, diagnosis.csv and {len(doc['figures'])} figures in "
          f"{doc['wall_s']:.0f} s", flush=True)
    return 0


def _finish(doc, results, curves, names, out: Path, write_json, write_csv) -> None:
    """Figures, the CSV, the association and the per-arm summary; ``doc`` written as diagnosis.json."""
    rows = flat_rows(results, names)
    doc["figures"] = figures(results, curves, names, out)
    doc["association_with_val_success"] = association(rows)
    # among the copies that learnt something (accuracy >= 0.55: no collapse onto one or two actions)
    doc["association_with_val_success_accuracy_0.55_up"] = association(
        [r for r in rows if (r.get("val_accuracy") or 0) >= 0.55])
    doc["arm_summary"] = arm_summary(rows)
    doc["results"] = results
    write_json(out / "diagnosis.json", _clean(doc))
    write_csv(out / "diagnosis.csv", rows)


if __name__ == "__main__":
    sys.exit(main())
