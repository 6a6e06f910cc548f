"""One controller interface: observation -> action, for every method the evaluation compares.

A controller chooses among the 4 motion actions; the stop rule (d_rg < goal radius: m_s) is the
same for all and lives in one place, :meth:`Controller.act`. The environment applies the same rule
and ends the episode, so a controller's ``stop`` never competes with its motion choice.

``run_episode`` drives any controller through one task of an env and returns what the evaluation
and the training curves need.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .envs.config import N_MOTION_ACTIONS, STOP
from .observation import transform


def greedy_action(row) -> int:
    """Eq. (3): argmax_m Q(s, m); ties go to the lowest index (forward first)."""
    best, arg = row[0], 0
    for k in range(1, len(row)):
        if row[k] > best:
            best, arg = row[k], k
    return arg


class Controller:
    """Subclasses implement :meth:`motion_action` (0..3) and may keep per-episode state."""

    name = "controller"

    def __init__(self, goal_radius: float):
        self.goal_radius = goal_radius

    def reset(self) -> None:
        """Called at the start of each episode."""

    def motion_action(self, obs) -> int:
        raise NotImplementedError

    def act(self, obs) -> int:
        if obs[8] < self.goal_radius:  # the stop rule, shared by every controller
            return STOP
        return self.motion_action(obs)

    def observe(self, obs, action: int, reward: float, next_obs, done: bool) -> None:
        """Called after each step (learning controllers use it)."""


class QTableController(Controller):
    """Greedy on the table (eq. 3). Counts the steps taken in states the table never visited
    (their greedy action is the tie-break, forward)."""

    name = "q_only"

    def __init__(self, q, visits, quantizer, goal_radius: float):
        super().__init__(goal_radius)
        self.q = q
        self.visited = (np.asarray(visits).sum(axis=1) > 0).tolist()
        self.quantizer = quantizer
        self.steps = 0
        self.unvisited_steps = 0

    def reset(self) -> None:
        self.steps = 0
        self.unvisited_steps = 0

    def motion_action(self, obs) -> int:
        s = self.quantizer.state_id(obs)
        self.steps += 1
        if not self.visited[s]:
            self.unvisited_steps += 1
        return greedy_action(self.q[s])


class RandomController(Controller):
    """Uniform over the 4 motion actions, from a seeded generator."""

    name = "random"

    def __init__(self, goal_radius: float, seed: int = 0):
        super().__init__(goal_radius)
        self.rng = np.random.default_rng(seed)

    def motion_action(self, obs) -> int:
        return int(self.rng.integers(N_MOTION_ACTIONS))


@dataclass
class EpisodeResult:
    success: bool
    collision: bool
    timeout: bool
    steps: int
    path_length: float  # [m]
    unvisited_steps: int | None = None  # Q-only: steps in states the table never visited
    reward: float = 0.0
    trajectory: list[tuple[float, float]] = field(default_factory=list)


def run_episode(env, controller: Controller, task: int, record=None, keep_trajectory: bool = False,
                seed: int | None = None) -> EpisodeResult:
    """One episode of ``task`` until success, collision or the env's ``max_steps``.
    ``record(obs, obs_list)`` sees every observation the controller acted on, and the final one
    of a success (where the stop rule holds). ``seed`` reseeds the env (its sonar noise)."""
    obs, info = env.reset(seed=seed, options={"task": task})
    controller.reset()
    traj = [(info["x"], info["y"])] if keep_trajectory else []
    total = 0.0
    steps = 0
    while True:
        obs_l = obs.tolist()
        if record is not None:
            record(obs, obs_l)
        a = controller.act(obs_l)
        next_obs, r, term, trunc, info = env.step(a)
        controller.observe(obs_l, a, r, next_obs, term or trunc)
        total += r
        steps += 1
        if keep_trajectory:
            traj.append((info["x"], info["y"]))
        obs = next_obs
        if term or trunc:
            break
    if record is not None and info["is_success"]:
        record(obs, obs.tolist())
    success, collision = bool(info["is_success"]), bool(info["collision"])
    unvisited = getattr(controller, "unvisited_steps", None)
    return EpisodeResult(success, collision, not (success or collision), steps, float(info["path_length"]),
                         unvisited, total, traj)


class ANNController(Controller):
    """The Q-ANN as a controller: the competitive output's winner among the 4 motion actions
    (a ``stop`` winner where the stop rule does not hold falls to the nearest motion row).

    Inference runs on numpy copies of the weights (a step costs microseconds, not a torch call);
    :meth:`to_model` writes them back after retraining changed them.
    """

    name = "q_ann"

    def __init__(self, model, goal_radius: float):
        super().__init__(goal_radius)
        sd = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in model.state_dict().items()}
        self.w = sd["hidden.weight"]  # W_ij, (n_hidden, 10)
        self.b = sd["hidden.bias"]
        self.rows = sd["prototypes"]  # W_m, (5, n_hidden)
        self.low = sd["input_low"]
        self.span = sd["input_high"] - sd["input_low"]
        self.log_mask = sd["input_log"]
        self.clip = bool(sd["input_clip"] > 0)
        self.score_scale = float(sd["score_scale"])
        self.last_h: np.ndarray | None = None

    def hidden(self, obs) -> np.ndarray:
        return 1.0 / (1.0 + np.exp(-(self.w @ self.inputs(obs) + self.b)))

    def inputs(self, obs) -> np.ndarray:
        """The observation through the network's input map, as the network sees it."""
        return transform(np.asarray(obs, dtype=np.float64), self.low, self.span, self.log_mask, self.clip)

    def motion_action(self, obs) -> int:
        h = self.hidden(obs)
        self.last_h = h
        d = ((self.rows[:N_MOTION_ACTIONS] - h) ** 2).sum(axis=1)
        return int(np.argmin(d))

    def to_model(self, model) -> None:
        import torch

        with torch.no_grad():
            model.hidden.weight.copy_(torch.as_tensor(self.w, dtype=torch.float32))
            model.hidden.bias.copy_(torch.as_tensor(self.b, dtype=torch.float32))
            model.prototypes.copy_(torch.as_tensor(self.rows, dtype=torch.float32))


class StraightToGoalController(Controller):
    """A reactive reference: turn towards the goal, go forward, and turn away (to the side with
    more room) when a front sonar (#2..#5, within 30 deg of the heading) reads nearer than
    ``near`` [m]. No learning, no memory: it can loop, and that is part of what it shows."""

    name = "straight_to_goal"

    def __init__(self, goal_radius: float, near: float = 0.5, bearing_tolerance: float = 0.3):
        super().__init__(goal_radius)
        self.near = near
        self.tol = bearing_tolerance

    def motion_action(self, obs) -> int:
        if min(obs[2:6]) < self.near:
            return 1 if obs[0] + obs[1] > obs[6] + obs[7] else 2  # left if the left has more room
        if obs[9] > self.tol:
            return 1
        if obs[9] < -self.tol:
            return 2
        return 0
