"""The paper's arms: named overlays of the config, each trained as a full chain.

An arm (``conf/arm/<name>.yaml``, composed into ``arms.<name>`` of the config) changes only the
choices of the Q-ANN family: the sections of :data:`ARM_SECTIONS` (reward, quantization,
Q-learning, the ANN, retraining). Budgets, worlds, the env, DQN and the evaluation are shared by
every arm. ``dvc repro`` runs the Q-ANN chain (``qlearn`` -> ``export_qtable`` -> ``train_ann`` ->
``retrain_ann``, ``ann_only`` beside it) once per arm, each stage entry called with ``--arm NAME``:
the stage reads the config with the arm applied (:func:`apply_arm`) and writes under the arm's
folders (:meth:`qann_pipeline.core.paths.Paths.arm`). ``evaluate`` then scores every arm's methods on
the same test tasks beside the shared ones (DQN and the references), and the report judges each
arm's claims apart.

The arms (docs/arms.md has the table of fixed, tuned and free choices):

- ``paper_literal``: every choice as printed, the paper's own numbers;
- ``faithful``: the paper's rules as printed, eq. (7) winner-only included, the values it leaves
  open chosen on the validation worlds; nothing it never names (no exploration in retraining, no
  terminal reward terms). The primary arm;
- ``beyond``: anything goes (LVQ1, exploration, shaped terminal terms): today's default config.

A Hydra sweep (``qann sweep``) trains one chain, on the base config; to study an arm, apply it to
the base: ``qann sweep -m +arm@_global_=faithful ...``.

:func:`departures` lists, from an arm's applied config, every choice that departs from the
paper's text: computed, so the report's list cannot drift from what ran.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from .config import ConfigError

ARM_SECTIONS = ("reward", "quantization", "qlearning", "ann", "retrain")
NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")
SHARED = "all"  # the arm column of the methods every arm shares (DQN, the references)


def _merge(base: Any, over: Any) -> Any:
    if isinstance(base, dict) and isinstance(over, dict):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base.get(k), v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def check_arms(arms: Any, primary: str) -> None:
    """The shape of ``arms`` (names and sections); the values are checked by :func:`apply_arm`
    with the sections' own dataclasses."""
    if not isinstance(arms, dict):
        raise ConfigError(f"arms: expected a mapping of arm name -> overlay, got {type(arms).__name__}")
    if arms and primary not in arms:
        raise ConfigError(f"primary_arm: {primary!r} is not an arm (arms: {', '.join(arms)})")
    for name, over in arms.items():
        if not NAME.match(str(name)) or name == SHARED:
            raise ConfigError(f"arms.{name}: an arm's name must be lower-case letters, digits and _ (not {SHARED!r})")
        if over is None:
            continue
        if not isinstance(over, dict):
            raise ConfigError(f"arms.{name}: expected a mapping of sections, got {type(over).__name__}")
        for k in over:
            if k not in ARM_SECTIONS:
                raise ConfigError(f"arms.{name}.{k}: an arm may set only {', '.join(ARM_SECTIONS)} (budgets, worlds, "
                                  "the env, DQN and the evaluation are shared by every arm)")


def apply_arm(cfg: dict[str, Any], name: str) -> dict[str, Any]:
    """The config ``cfg`` (a plain mapping: params.yaml) with arm ``name``'s overlay merged into
    its sections. The values are validated with the rest of the config, before any stage runs
    (:class:`qann_pipeline.pipeline.settings.PipelineConfig`'s check: errors name ``arms.<name>.<key>``)."""
    arms = cfg.get("arms") or {}
    if name not in arms:
        raise ConfigError(f"--arm {name}: no such arm (arms: {', '.join(arms) or 'none'})")
    over = arms[name] or {}
    check_arms({name: over}, name)
    out = dict(cfg)
    for sec, value in over.items():
        out[sec] = _merge(cfg.get(sec) or {}, value)
    return out


def arm_names(cfg: Any) -> list[str]:
    """The arms of a config (a mapping or a PipelineConfig), in their order."""
    arms = cfg.get("arms") if isinstance(cfg, dict) else getattr(cfg, "arms", {})
    return list(arms or {})


def primary_arm(cfg: Any) -> str:
    """The primary arm of a config (a mapping or a PipelineConfig)."""
    return cfg.get("primary_arm", "faithful") if isinstance(cfg, dict) else cfg.primary_arm


def _reward_departures(r, beyond: list[str]) -> None:
    """The reward's terms the paper does not name (terminal terms, a time cost)."""
    if r.collision or r.goal:
        beyond.append(f"terminal reward terms (collision {r.collision:g}, goal {r.goal:g}): the paper names none")
    if r.time_cost:
        beyond.append(f"a time cost of {r.time_cost:g} per step in r_t: the paper names none")


def _trainer_departures(a, beyond: list[str], readings: list[str]) -> None:
    """The ANN's trainer: the `modern` one, or eq. (6)-(7)'s row rule, steps and rates as read."""
    if a.trainer == "modern":
        beyond.append("the `modern` trainer (softmax, cross-entropy, Adam on every weight) instead of eq. (6)-(7)")
        return
    rule = a.output_rule
    if rule != "winner":
        what = {"lvq1": "LVQ1 (the winner towards h when right, away when wrong: a supervised reading)",
                "target_row": "the target action's row towards h (not the winner's)",
                "eq6": "eq. (6)'s gradient step on the output rows (no Kohonen step)"}.get(rule, rule)
        beyond.append(f"eq. (7) read as {what}, not the winning row towards h as printed")
    if a.steps == "batch":
        readings.append(f"eq. (6)-(7) as batch-mean steps over {a.batch_size} samples (the paper's rates read as "
                        "per-sample steps)")
    if a.lr_hidden != 0.01:
        readings.append(f"eq. (6)'s rate {a.lr_hidden:g} (the paper supposes 0.01)")
    if a.lr_kohonen != 0.01:
        readings.append(f"eq. (7)'s rate {a.lr_kohonen:g} (the paper supposes 0.01)")


def _ann_data_departures(a, beyond: list[str], readings: list[str]) -> None:
    """The ANN's fit beyond its trainer: sample weights, DAgger, targets, input scaling, samples."""
    if a.class_weights != "none":
        beyond.append("class-balanced sample weights in the supervised fit")
    if a.dagger.rounds:
        beyond.append(f"DAgger ({a.dagger.rounds} rounds: the network drives, the table relabels)")
    if a.targets != "greedy":
        beyond.append("soft targets from the Q values instead of the greedy action")
    if a.input_scaling != "minmax":
        readings.append(f"input scaling `{a.input_scaling}` (the paper scales to [0, 1] without saying how)")
    if a.samples != "states":
        readings.append("the ANN trained on the observations the table's episodes saw, each labelled by its state's "
                        "greedy action (the paper: \"the state-action pairs in the Q table\")")


def _retrain_departures(t, beyond: list[str], readings: list[str]) -> None:
    """Retraining: exploration, its signal (TD error or r_t instead of R_t), moving hidden weights."""
    if t.epsilon > 0:
        beyond.append(f"exploration while retraining ({t.epsilon:g} random actions): the paper names none")
    if t.signal == "td":
        beyond.append("retraining signed by the Q-table's TD error (a critic the paper does not name)")
    elif t.signal == "r":
        readings.append("retraining signed by r_t (eq. 5, the paper's \"reinforcement signal\") instead of R_t")
    if t.hidden != "frozen":
        beyond.append("the hidden weights move while retraining (reward-scaled eq. 6)")


def departures(cfg) -> dict[str, list[str]]:
    """What ``cfg`` (a PipelineConfig, an arm applied) does that the paper's text does not say,
    in words: ``beyond``, the rules the paper does not have (or has otherwise); ``readings``,
    the values the paper leaves open or only supposes, set otherwise than its numbers. Both empty
    when every choice is as printed."""
    beyond, readings = [], []
    r, a, t, q = cfg.reward, cfg.ann, cfg.retrain, cfg.qlearning
    _reward_departures(r, beyond)
    _trainer_departures(a, beyond, readings)
    _ann_data_departures(a, beyond, readings)
    _retrain_departures(t, beyond, readings)
    if (q.epsilon.start, q.epsilon.end, q.epsilon.decay_share) != (1.0, 0.05, 0.6):
        readings.append(f"Q-learning's epsilon schedule {q.epsilon.start:g} -> {q.epsilon.end:g} over "
                        f"{q.epsilon.decay_share:.0%} of the episodes (the protocol's reading: 1 -> 0.05 over 60 %)")
    return {"beyond": beyond, "readings": readings}
