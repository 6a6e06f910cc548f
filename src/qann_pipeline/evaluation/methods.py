"""The methods the evaluation compares: one registry for their names, labels, colours and how
each is loaded, used by the evaluation, the report and the sweep report alike.

A learned method names the ``paths`` key of the file it loads (``artefact``); its ``load``
turns that file into a :class:`~qann_pipeline.learners.controllers.Controller`. References need no file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..core.seeds import int_seed


def _q_only(path: Path, env_cfg, eval_cfg):
    from ..learners.controllers import QTableController
    from ..learners.qtable import load_qtable
    from ..learners.quantize import Quantizer

    t = load_qtable(path)
    q = Quantizer(t.quantization, (env_cfg.sonar.min_range, env_cfg.sonar.max_range))
    return QTableController(t.q.tolist(), t.visits, q, env_cfg.goal_radius)


def _ann(path: Path, env_cfg, eval_cfg):
    from ..learners.ann import load_model
    from ..learners.controllers import ANNController

    model, _ = load_model(path)
    return ANNController(model, env_cfg.goal_radius)


def _dqn(path: Path, env_cfg, eval_cfg):
    from ..learners.dqn import DQNController, load_policy

    policy, low, high = load_policy(path)
    return DQNController(policy, env_cfg.goal_radius, low, high)


def _straight(path, env_cfg, eval_cfg):
    from ..learners.controllers import StraightToGoalController

    s = eval_cfg.straight_to_goal
    return StraightToGoalController(env_cfg.goal_radius, s.near, s.bearing_tolerance)


def _bug2(path, env_cfg, eval_cfg):
    from ..envs.config import ACTION_NAMES
    from ..learners.controllers import Bug2Controller

    b = eval_cfg.bug2
    turns = [env_cfg.actions[n].omega * env_cfg.actions[n].duration for n in ACTION_NAMES]
    return Bug2Controller(env_cfg.goal_radius, turns, b.near, b.follow_distance, b.lost_distance,
                          b.heading_tolerance, b.mline_tolerance, b.leave_margin, b.min_follow_steps)


def _random(path, env_cfg, eval_cfg):
    from ..learners.controllers import RandomController

    return RandomController(env_cfg.goal_radius, seed=int_seed(eval_cfg.seed, "evaluate.random_policy"))


@dataclass(frozen=True)
class Method:
    name: str  # the key in every table, CSV and JSON
    label: str  # for people: tables and legends
    color: str  # in every figure
    artefact: str | None  # the paths key of the file it loads; None for a reference
    load: Callable | None  # (file, env config, evaluate config) -> Controller; None: not a controller


METHODS = (
    Method("q_only", "Q-learning only", "#d62728", "qtable", _q_only),
    Method("q_ann", "Q-ANN (supervised)", "#9467bd", "qann", _ann),
    Method("q_ann_retrained", "Q-ANN (retrained)", "#1f77b4", "qann_retrained", _ann),
    Method("ann_only", "ANN only", "#17becf", "ann_only", _ann),
    Method("dqn", "DQN (SB3)", "#ff7f0e", "dqn", _dqn),
    Method("straight_to_goal", "straight-to-goal", "#8c564b", None, _straight),
    Method("bug2", "Bug2 (no learning)", "#e377c2", None, _bug2),
    Method("random", "random", "#7f7f7f", None, _random),
)
OPTIMAL = Method("optimal", "optimal (planner)", "#2ca02c", None, None)  # in trajectories and figures only
METHOD_NAMES = tuple(m.name for m in METHODS)
BY_NAME = {m.name: m for m in (*METHODS, OPTIMAL)}
BASELINE = "q_only"
# the paired comparisons (a, b), by task within each seed: the claims' and their context
PAIRS = (("q_ann", BASELINE), ("q_ann_retrained", BASELINE), ("q_ann_retrained", "ann_only"), ("ann_only", BASELINE),
         ("dqn", BASELINE))
REFERENCE_SEED = -1  # the seed column of the methods that are not trained
MAIN = "q_ann_retrained"  # the paper's method: the verdict's subject and a sweep's objective
LEARNED = tuple(m.name for m in METHODS if m.artefact is not None)


def label(name: str) -> str:
    return BY_NAME[name].label if name in BY_NAME else name


def color(name: str) -> str:
    return BY_NAME[name].color if name in BY_NAME else "#000000"
