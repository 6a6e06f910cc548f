"""The methods the evaluation compares: one registry for their names, labels, colours and how
each is loaded, used by the evaluation, the report and the sweep report alike.

A learned method names the ``paths`` key of the file it loads (``artefact``); its ``load``
turns that file into a :class:`~qann_pipeline.learners.controllers.Controller`. References need no file.

Methods from outside the project (docs/methods.md, "Evaluate your own method") come from two
places, and never from a config file or a model folder:

- an installed package's entry point in the group ``qann_pipeline.methods``: its name is the
  method's name, its object a factory ``(env_cfg, eval_cfg) -> Controller`` (imported only when
  the method is run); such a name may then appear in ``evaluate.methods`` like a built-in one;
- a factory named on the command line, ``qann evaluate --methods mypkg.nav:make_controller``: the
  user's explicit act, like running a script (:func:`register_factory`).

Either runs as a reference does: once, not per training seed, paired with every seed of the
learned methods. A factory's optional ``label`` and ``color`` attributes name it in tables and
figures.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import QannError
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


def _baseline(path: Path, env_cfg, eval_cfg):
    from ..learners.baselines import load_baseline

    return load_baseline(path, env_cfg.goal_radius)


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


ENTRY_POINT_GROUP = "qann_pipeline.methods"
# colours of the outside methods, in the order they are met (none of the built-ins')
OUTSIDE_COLORS = ("#bcbd22", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd", "#e6550d")
_REGISTERED: dict[str, Method] = {}  # the factories named on this process's command line
# the further SB3 baselines of this process's config (conf/baseline/): learned, one file per seed
BASELINE_COLORS = ("#aec7e8", "#ffbb78", "#98df8a", "#c5b0d5", "#c49c94", "#f7b6d2")
BASELINE_ARTEFACT = "baseline"  # their artefact: paths.baseline_file(name) of each seed
_BASELINES: dict[str, Method] = {}


class MethodError(QannError, ValueError):
    """A method that cannot be found or built: an unknown name, a factory that does not import or
    does not return a controller."""


def _outside_method(name: str, get_factory: Callable[[], Callable], label: str, color: str) -> Method:
    """A :class:`Method` for an outside factory; ``get_factory`` imports it when it is run."""

    def load(path, env_cfg, eval_cfg):
        from ..learners.controllers import Controller

        fn = get_factory()
        controller = fn(env_cfg, eval_cfg)
        if not isinstance(controller, Controller):
            raise MethodError(f"method {name!r}: its factory returned {type(controller).__name__}, not a "
                              "qann_pipeline.learners.controllers.Controller")
        return controller

    return Method(name, label, color, None, load)


@functools.cache
def installed() -> dict[str, Method]:
    """The methods of installed packages' entry points (group ``qann_pipeline.methods``), by name;
    nothing is imported until a method is run. A name that is a built-in's is left out."""
    from importlib.metadata import entry_points

    out: dict[str, Method] = {}
    for i, ep in enumerate(sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name)):
        if ep.name in BY_NAME or ep.name in out:
            continue
        out[ep.name] = _outside_method(ep.name, ep.load, ep.name, OUTSIDE_COLORS[i % len(OUTSIDE_COLORS)])
    return out


def register_factory(spec: str) -> str:
    """Import ``module:function`` (the command line's ``--methods`` entry) and register it as a
    method; returns its name (the factory's ``name`` attribute, else ``spec`` itself)."""
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise MethodError(f"{spec!r}: a factory is named module:function")
    try:
        factory = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise MethodError(f"{spec!r}: cannot import it ({exc})") from None
    if not callable(factory):
        raise MethodError(f"{spec!r} is not callable")
    name = str(getattr(factory, "name", spec))
    if name in known():
        raise MethodError(f"{spec!r}: its name {name!r} is already a method's")
    color = getattr(factory, "color", None)
    return register(name, factory, str(getattr(factory, "label", name)), None if color is None else str(color))


def register(name: str, factory: Callable, label: str | None = None, color: str | None = None) -> str:
    """Register ``factory`` ``(env_cfg, eval_cfg) -> Controller`` as the method ``name`` for this
    process (what the command line's ``module:function`` and ``--sb3`` do); returns ``name``."""
    if name in known():
        raise MethodError(f"{name!r} is already a method's name")
    k = len(installed()) + len(_REGISTERED)
    _REGISTERED[name] = _outside_method(name, lambda: factory, label or name,
                                        color or OUTSIDE_COLORS[k % len(OUTSIDE_COLORS)])
    return name


def register_baselines(algos: dict[str, str]) -> list[str]:
    """Register the config's further baselines (name -> algo, :mod:`..learners.baselines`) as
    learned methods of those names, each loading ``paths.baseline_file(name)`` of a seed; returns
    their names. They replace the ones registered before (one config's set at a time: a sweep
    process runs job after job)."""
    from ..learners.baselines import LABELS

    _BASELINES.clear()
    for k, (name, algo) in enumerate(algos.items()):
        if name in BY_NAME or name in _REGISTERED or name in installed():
            raise MethodError(f"baselines.{name}: the name is already a method's")
        _BASELINES[name] = Method(name, f"{LABELS[algo]} (SB3)" if name == algo else f"{LABELS[algo]} (SB3, {name})",
                                  BASELINE_COLORS[k % len(BASELINE_COLORS)], BASELINE_ARTEFACT, _baseline)
    return list(algos)


def baseline_names() -> list[str]:
    """The further baselines registered in this process, in their config's order."""
    return list(_BASELINES)


def known() -> dict[str, Method]:
    """Every method this process can run: the built-ins, the baselines, the installed ones, the registered ones."""
    return {m.name: m for m in METHODS} | _BASELINES | installed() | _REGISTERED


def method(name: str) -> Method:
    """The method called ``name``, built-in or outside."""
    if name in BY_NAME:
        return BY_NAME[name]
    found = known().get(name)
    if found is None:
        raise MethodError(f"unknown method {name!r} (known: {', '.join(known())})")
    return found


def ordered(names: Iterable[str]) -> list[str]:
    """``names`` in the tables' order: the built-ins in :data:`METHODS`' order, then the outside
    methods in the order given."""
    names = list(dict.fromkeys(names))
    return ([m for m in METHOD_NAMES if m in names] + [m for m in _BASELINES if m in names]
            + [m for m in names if m not in BY_NAME and m not in _BASELINES])


def label(name: str) -> str:
    m = BY_NAME.get(name) or known().get(name)
    return m.label if m is not None else name


def color(name: str) -> str:
    m = BY_NAME.get(name) or known().get(name)
    return m.color if m is not None else "#000000"
