"""One controller interface: observation -> action, for every method the evaluation compares.

A controller chooses among the 4 motion actions; the stop rule (d_rg < goal radius: m_s) is the
same for all and lives in one place, :meth:`Controller.act`. The environment applies the same rule
and ends the episode, so a controller's ``stop`` never competes with its motion choice.

``run_episode`` drives any controller through one task of an env and returns what the evaluation
and the training curves need; ``run_episodes`` drives it through many tasks at once on the batched
rollout engine (:mod:`.envs.engine`), through the controller's batch form.

The batch form, defined here once: :meth:`Controller.batch` returns a :class:`BatchPolicy` for N
slots (per-slot ``reset(slot)``, ``motion_actions(obs[n, 10], slots[n]) -> actions[n]``, per-slot
``observe``), or None, and then the engine runs that controller one episode at a time through
``act`` and ``observe``, so a controller written for one robot needs no change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..envs.config import ACTION_NAMES, N_MOTION_ACTIONS, STOP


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

    def batch(self, n_slots: int) -> "BatchPolicy | None":
        """The batch form of this controller for ``n_slots`` robots, or None: the engine then
        runs it one episode at a time."""
        return None


class BatchPolicy:
    """A controller's batch form: ``n_slots`` robots at once, each slot one episode at a time.

    - ``reset(slot)``: a new episode starts in ``slot``;
    - ``motion_actions(obs, slots)``: ``obs`` (n, 10) float64 (the env's float32 observation,
      widened, as ``Controller.act`` sees it through ``tolist()``), ``slots`` (n,) the slots they
      belong to; returns (n,) motion actions 0..3. The stop rule is applied before: a slot whose
      d_rg is within the goal radius gets ``stop`` and is not asked;
    - ``observe(slots, obs, actions, rewards, next_obs, dones)``: after each step of ``slots``;
    - ``unvisited_steps(slot)``: Q-only's count of steps in unvisited states, else None.
    """

    def reset(self, slot: int) -> None:
        pass

    def motion_actions(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def observe(self, slots: np.ndarray, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
                next_obs: np.ndarray, dones: np.ndarray) -> None:
        pass

    def unvisited_steps(self, slot: int) -> int | None:
        return None

    def actions(self, obs: np.ndarray, slots: np.ndarray, goal_radius: float) -> np.ndarray:
        """The stop rule, then :meth:`motion_actions` for the others (what the engine calls)."""
        out = np.full(len(slots), STOP, dtype=np.int64)
        go = ~(obs[:, 8] < goal_radius)
        if go.any():
            m = np.asarray(self.motion_actions(obs[go], slots[go]))
            if m.shape != (int(go.sum()),) or not np.issubdtype(m.dtype, np.integer):
                raise ValueError(f"{type(self).__name__}.motion_actions returned {m.dtype} {m.shape}, expected "
                                 f"({int(go.sum())},) integers")
            if m.size and (m.min() < 0 or m.max() >= N_MOTION_ACTIONS):
                raise ValueError(f"{type(self).__name__}.motion_actions returned actions outside 0..{N_MOTION_ACTIONS - 1}")
            out[go] = m
        return out


class OneAtATime(BatchPolicy):
    """A controller without a batch form, on one slot: ``act`` and ``observe`` as ``run_episode``
    calls them."""

    def __init__(self, controller: Controller):
        self.c = controller

    def reset(self, slot: int) -> None:
        self.c.reset()

    def actions(self, obs, slots, goal_radius):
        return np.array([self.c.act(obs[0].tolist())], dtype=np.int64)

    def observe(self, slots, obs, actions, rewards, next_obs, dones):
        self.c.observe(obs[0].tolist(), int(actions[0]), float(rewards[0]), next_obs[0], bool(dones[0]))

    def unvisited_steps(self, slot: int) -> int | None:
        return getattr(self.c, "unvisited_steps", None)


class PerSlot(BatchPolicy):
    """The batch form of a controller with per-episode state: one copy of it per slot, each
    driven as ``run_episode`` drives one (Python per robot and step)."""

    def __init__(self, controller: Controller, n_slots: int):
        import copy

        self.copies = [copy.deepcopy(controller) for _ in range(n_slots)]

    def reset(self, slot: int) -> None:
        self.copies[slot].reset()

    def motion_actions(self, obs, slots):
        return np.array([self.copies[s].motion_action(o) for s, o in zip(slots.tolist(), obs.tolist())],
                        dtype=np.int64)

    def observe(self, slots, obs, actions, rewards, next_obs, dones):
        for k, s in enumerate(slots.tolist()):
            self.copies[s].observe(obs[k].tolist(), int(actions[k]), float(rewards[k]), next_obs[k], bool(dones[k]))

    def unvisited_steps(self, slot: int) -> int | None:
        return getattr(self.copies[slot], "unvisited_steps", None)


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

    def batch(self, n_slots: int) -> BatchPolicy:
        return QTableBatch(self, n_slots)


class QTableBatch(BatchPolicy):
    """Eq. (3) on a batch: the quantizer's vectorised state ids, argmax of the rows (ties to the
    lowest index, as :func:`greedy_action`), per-slot counts of unvisited steps."""

    def __init__(self, ctl: QTableController, n_slots: int):
        self.q = np.asarray(ctl.q, dtype=np.float64)
        self.visited = np.asarray(ctl.visited, dtype=bool)
        self.quantizer = ctl.quantizer
        self.steps = np.zeros(n_slots, dtype=np.int64)
        self.unvisited = np.zeros(n_slots, dtype=np.int64)

    def reset(self, slot: int) -> None:
        self.steps[slot] = 0
        self.unvisited[slot] = 0

    def motion_actions(self, obs, slots):
        s = self.quantizer.state_ids(obs)
        self.steps[slots] += 1
        self.unvisited[slots] += ~self.visited[s]
        return np.argmax(self.q[s], axis=1)

    def unvisited_steps(self, slot: int) -> int | None:
        return int(self.unvisited[slot])


class RandomController(Controller):
    """Uniform over the 4 motion actions, from a seeded generator."""

    name = "random"

    def __init__(self, goal_radius: float, seed: int = 0):
        super().__init__(goal_radius)
        self.rng = np.random.default_rng(seed)

    def motion_action(self, obs) -> int:
        return int(self.rng.integers(N_MOTION_ACTIONS))

    def batch(self, n_slots: int) -> BatchPolicy:
        return RandomBatch(self)


class RandomBatch(BatchPolicy):
    """The same generator, drawn for the slots of each step together (so in another order than
    one episode after the other: the episodes differ, not their distribution)."""

    def __init__(self, ctl: RandomController):
        self.rng = ctl.rng

    def motion_actions(self, obs, slots):
        return self.rng.integers(N_MOTION_ACTIONS, size=len(slots))


class ConstantController(Controller):
    """One motion action held for every step (the stop rule as every controller's): the
    no-learning reference that a degenerate learner (one action everywhere) is no better than."""

    def __init__(self, goal_radius: float, action: int):
        super().__init__(goal_radius)
        if not 0 <= int(action) < N_MOTION_ACTIONS:
            raise ValueError(f"a constant controller holds a motion action 0..{N_MOTION_ACTIONS - 1}, got {action}")
        self.action = int(action)
        self.name = f"constant_{ACTION_NAMES[self.action]}"

    def motion_action(self, obs) -> int:
        return self.action

    def batch(self, n_slots: int) -> BatchPolicy:
        return ConstantBatch(self)


class ConstantBatch(BatchPolicy):
    """:class:`ConstantController` on a batch: the same action for every slot asked."""

    def __init__(self, ctl: ConstantController):
        self.action = ctl.action

    def motion_actions(self, obs, slots):
        return np.full(len(slots), self.action, dtype=np.int64)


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


def run_episodes(engine, controller: Controller, episodes, keep_trajectory=None,
                 replay: bool = True, record=None) -> list[EpisodeResult]:
    """Every episode of ``episodes`` ((world, task, seed or None) of ``engine``'s worlds) with
    ``controller``, on the batched engine: the slots run in lockstep and a finished episode's
    slot takes the next one. Returns one :class:`EpisodeResult` per episode, in order, as
    ``run_episode`` on the env would (``keep_trajectory``: per episode, whether to keep its
    (x, y) per step). A controller without a batch form runs on one slot. On a noise-free
    engine the steps of a slot caught in a cycle are written from its record instead of computed
    (:mod:`.envs.replay`: the same results, bit for bit; ``replay=False`` computes every step).
    ``record(episode_ids, obs)``, when given, sees the observations (float32 rows) the controller
    acts on at each step, and the final one of each success, as ``run_episode``'s ``record``."""
    run = _Lockstep(engine, controller, list(episodes), keep_trajectory, replay, record)
    run.start(list(range(run.n)))
    goal_radius = engine.cfg.goal_radius
    active = np.flatnonzero(run.job >= 0)
    while active.size:
        done = run.step(active, goal_radius)
        finished = run.finish(active, done)
        if finished:
            run.start(finished)
        active = np.flatnonzero(run.job >= 0)
    return run.results


class _Lockstep:
    """One :func:`run_episodes` call: the batch policy on ``n`` slots, the episode each slot
    runs (``job``; -1: none), its reward so far and (x, y) trajectory, the next episode to
    start, the results; the steps go through the cycle replay where there is one."""

    def __init__(self, engine, controller: Controller, episodes: list, keep_trajectory, replay: bool, record):
        from ..envs.replay import CycleReplay

        self.engine, self.episodes, self.record = engine, episodes, record
        self.keep = [False] * len(episodes) if keep_trajectory is None else [bool(k) for k in keep_trajectory]
        policy = controller.batch(engine.n_slots)
        n = engine.n_slots
        if policy is None:
            policy, n = OneAtATime(controller), 1
        self.policy, self.n = policy, n
        self.resets = type(policy).reset is not BatchPolicy.reset
        self.results: list[EpisodeResult | None] = [None] * len(episodes)
        self.job = np.full(n, -1, dtype=np.int64)
        self.total = np.zeros(n)
        self.traj: list[list | None] = [None] * n
        self.nxt = 0
        self.cycles = CycleReplay(engine) if replay and not engine._noisy else None
        self.stepper = engine if self.cycles is None else self.cycles

    def start(self, slots: list[int]) -> None:
        """The next episodes in ``slots`` (a slot left without one is idle from now on)."""
        engine, episodes, job = self.engine, self.episodes, self.job
        take = slots[: max(0, len(episodes) - self.nxt)]
        for s in slots[len(take):]:
            job[s] = -1
        if not take:
            return
        ids = list(range(self.nxt, self.nxt + len(take)))
        self.nxt += len(take)
        seeds = [episodes[j][2] for j in ids]
        engine.reset(take, [episodes[j][0] for j in ids], [episodes[j][1] for j in ids],
                     None if all(sd is None for sd in seeds) else seeds)
        if self.cycles is not None:
            self.cycles.started(take)
        job[take] = ids
        self.total[take] = 0.0
        for s, j in zip(take, ids):
            if self.resets:
                self.policy.reset(s)
            if self.keep[j] or self.traj[s] is not None:
                self.traj[s] = [(float(engine.x[s]), float(engine.y[s]))] if self.keep[j] else None

    def step(self, active: np.ndarray, goal_radius: float) -> np.ndarray:
        """One step of the ``active`` slots in lockstep; returns which of them ended."""
        from ..envs.engine import RUNNING

        engine, record = self.engine, self.record
        if record is not None:
            record(self.job[active], engine.obs[active])
        obs = engine.obs[active].astype(np.float64)
        actions = self.policy.actions(obs, active, goal_radius)
        self.stepper.step(active, actions)
        rewards = engine.reward[active]
        done = engine.outcome[active] != RUNNING
        self.policy.observe(active, obs, actions, rewards, engine.obs[active], done)
        self.total[active] += rewards
        if any(self.keep):
            for s in active.tolist():
                if self.traj[s] is not None:
                    self.traj[s].append((float(engine.x[s]), float(engine.y[s])))
        return done

    def finish(self, active: np.ndarray, done: np.ndarray) -> list[int]:
        """The results of the episodes that ended (``done`` of ``active``); returns their slots."""
        from ..envs.engine import COLLISION, SUCCESS

        engine = self.engine
        finished = active[done].tolist()
        if self.record is not None:
            won = active[done][engine.outcome[active[done]] == SUCCESS]
            if won.size:
                self.record(self.job[won], engine.obs[won])
        for s in finished:
            o = int(engine.outcome[s])
            ok, hit = o == SUCCESS, o == COLLISION
            self.results[self.job[s]] = EpisodeResult(ok, hit, not (ok or hit), int(engine.steps[s]),
                                                      float(engine.path_length[s]), self.policy.unvisited_steps(s),
                                                      float(self.total[s]), self.traj[s] or [])
        return finished


class ANNController(Controller):
    """The Q-ANN as a controller: the competitive output's winner among the 4 motion actions
    (a ``stop`` winner where the stop rule does not hold falls to the nearest motion row).

    Inference runs on float64 numpy copies of the weights through the compiled forward pass of
    :mod:`.learners.ann_forward` (the one definition every path shares; a step costs
    microseconds, not a torch call); :meth:`to_model` writes them back after retraining changed them.
    """

    name = "q_ann"

    def __init__(self, model, goal_radius: float):
        super().__init__(goal_radius)
        sd = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in model.state_dict().items()}
        self.w = np.ascontiguousarray(sd["hidden.weight"])  # W_ij, (n_hidden, 10)
        self.b = sd["hidden.bias"]
        self.rows = np.ascontiguousarray(sd["prototypes"])  # W_m, (5, n_hidden)
        self.low = sd["input_low"]
        self.span = sd["input_high"] - sd["input_low"]
        self.log_mask = sd["input_log"]
        self.clip = bool(sd["input_clip"] > 0)
        self.score_scale = float(sd["score_scale"])
        self.last_h: np.ndarray | None = None
        self._x = np.empty(len(self.low))

    def hidden(self, obs) -> np.ndarray:
        from .ann_forward import ann_hidden

        h = np.empty(len(self.b))
        ann_hidden(np.asarray(obs, dtype=np.float64), self.low, self.span, self.log_mask, self.clip, self.w, self.b,
                   self._x, h)
        return h

    def inputs(self, obs) -> np.ndarray:
        """The observation through the network's input map, as the network sees it."""
        from .ann_forward import ann_inputs

        x = np.empty(len(self.low))
        ann_inputs(np.asarray(obs, dtype=np.float64), self.low, self.span, self.log_mask, self.clip, x)
        return x

    def motion_action(self, obs) -> int:
        from .ann_forward import ann_winner

        h = self.hidden(obs)
        self.last_h = h
        return int(ann_winner(h, self.rows))

    def batch(self, n_slots: int) -> BatchPolicy | None:
        return ANNBatch(self) if type(self) is ANNController else None  # subclasses may keep state

    def to_model(self, model) -> None:
        import torch

        with torch.no_grad():
            model.hidden.weight.copy_(torch.as_tensor(self.w, dtype=torch.float32))
            model.hidden.bias.copy_(torch.as_tensor(self.b, dtype=torch.float32))
            model.prototypes.copy_(torch.as_tensor(self.rows, dtype=torch.float32))


class ANNBatch(BatchPolicy):
    """The Q-ANN's winner on a batch: the same compiled forward pass as one at a time, per row."""

    def __init__(self, ctl: ANNController):
        self.c = ctl

    def motion_actions(self, obs, slots):
        from .ann_forward import ann_winners

        c = self.c
        out = np.empty(len(obs), dtype=np.int64)
        ann_winners(np.ascontiguousarray(obs), c.low, c.span, c.log_mask, c.clip, c.w, c.b, c.rows, out)
        return out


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

    def batch(self, n_slots: int) -> BatchPolicy:
        return StraightToGoalBatch(self)


class StraightToGoalBatch(BatchPolicy):
    """:class:`StraightToGoalController`'s rule, vectorised (the same comparisons)."""

    def __init__(self, ctl: StraightToGoalController):
        self.c = ctl

    def motion_actions(self, obs, slots):
        c = self.c
        out = np.where(obs[:, 9] > c.tol, 1, np.where(obs[:, 9] < -c.tol, 2, 0))
        blocked = obs[:, 2:6].min(axis=1) < c.near
        turn = np.where((obs[:, 0] + obs[:, 1]) > (obs[:, 6] + obs[:, 7]), 1, 2)
        return np.where(blocked, turn, out)


class Bug2Controller(Controller):
    """Bug2 (Lumelsky and Stepanov 1987) on the same 8 sonars, 4 motion actions and stop rule:
    a classic sensor-based planner that needs no learning, for a robot that knows the goal's
    relative position (d_rg, theta_rg) and sees only nearby obstacles.

    - **Motion to goal**: turn towards the goal (beyond ``heading_tolerance``) or go forward.
      The m-line is the line from where the episode started to the goal.
    - **Hit**: a front sonar (#3, #4 within 10 deg, or #2, #5 at 30 deg) nearer than ``near`` [m].
      The robot remembers its distance to the goal there and turns away from the obstacle: the
      obstacle is on the side whose front sonars read nearer (#2, #3 against #4, #5; within
      5 cm, the side with less room, #0 + #1 against #6 + #7). It is then followed on that side:
      a left wall with sonars #0 (90 deg) and #1 (50 deg), a right wall with #7 and #6.
    - **Boundary following**: turn away when the front or the wall-side diagonal reads nearer
      than ``near`` (the diagonal: nearer than ``follow_distance`` x 0.9), turn towards the wall
      when both wall-side sonars read beyond ``lost_distance`` (a convex corner; one step
      forward between two such turns), turn round (180 deg, never twice in a row) in a dead end
      (front and a side nearer than ``near``), else forward. With 45 deg turns this zigzags
      along the wall at about ``follow_distance``.
    - **Leave**: where the robot crosses the m-line (or passes within ``mline_tolerance`` of it)
      closer to the goal than the hit point by at least ``leave_margin`` [m], after at least
      ``min_follow_steps`` steps on the boundary, it returns to motion to goal.

    Internal state: the mode, the hit distance, the followed side, and the robot's heading
    dead-reckoned from its own actions (exact in this simulator: an action turns by
    omega x duration unless the episode ends). The position needs no dead reckoning: with the
    heading, (d_rg, theta_rg) gives the robot's position relative to the goal in a fixed frame.
    A boundary follower that comes back to a pose it held on the same side (to 5 cm and 45 deg)
    would repeat itself forever: it switches to the other side there. Where Bug2 would report
    the goal unreachable (back at the hit point without a leave point) it keeps following until
    the episode's time-out, like every method.
    """

    name = "bug2"

    def __init__(self, goal_radius: float, turns, near: float = 0.45, follow_distance: float = 0.5,
                 lost_distance: float = 0.9, heading_tolerance: float = 0.4, mline_tolerance: float = 0.15,
                 leave_margin: float = 0.3, min_follow_steps: int = 3):
        super().__init__(goal_radius)
        self.turns = tuple(float(t) for t in turns)  # [rad] each action's turn, omega x duration
        self.near = near
        self.follow_distance = follow_distance
        self.lost_distance = lost_distance
        self.heading_tolerance = heading_tolerance
        self.mline_tolerance = mline_tolerance
        self.leave_margin = leave_margin
        self.min_follow_steps = min_follow_steps
        self.reset()

    def reset(self) -> None:
        self.heading = 0.0  # [rad] in the episode's own frame: 0 at the start
        self.start = None  # the start's position relative to the goal [m], fixed frame
        self.mode = "goal"
        self.hit_distance = math.inf
        self.side = 1  # +1: the obstacle on the left (followed with #0, #1); -1: on the right
        self.follow_steps = 0
        self.prev_offset = None
        self.last = None
        self.hits = 0
        self.seen: set = set()  # (cell, heading, side) of the boundary-following steps so far
        self.flips = 0

    def observe(self, obs, action: int, reward: float, next_obs, done: bool) -> None:
        self.heading += self.turns[action]
        self.last = action

    def batch(self, n_slots: int) -> BatchPolicy:
        return PerSlot(self, n_slots)

    # -- geometry -------------------------------------------------------------------------------

    def _position(self, obs) -> tuple[float, float]:
        """The robot relative to the goal, in the frame of the start's heading."""
        a = self.heading + obs[9]
        return (-obs[8] * math.cos(a), -obs[8] * math.sin(a))

    def _offset(self, p) -> float:
        """Signed distance [m] of ``p`` from the m-line (through the start and the goal)."""
        sx, sy = self.start
        n = math.hypot(sx, sy)
        if n < 1e-9:
            return 0.0
        return (sx * p[1] - sy * p[0]) / n

    # -- behaviours ----------------------------------------------------------------------------

    def _to_goal(self, obs) -> int:
        if obs[9] > self.heading_tolerance:
            return 1
        if obs[9] < -self.heading_tolerance:
            return 2
        return 0

    def _blocked_ahead(self, obs) -> bool:
        return min(obs[3], obs[4]) < self.near or min(obs[2], obs[5]) < self.near * 0.8

    @staticmethod
    def _hit_side(obs) -> int:
        """The side the obstacle is on: where the front sonars read nearer (#2, #3 left of the
        heading against #4, #5 right), else the side with less room (#0 + #1 against #6 + #7)."""
        left, right = min(obs[2], obs[3]), min(obs[4], obs[5])
        if abs(left - right) > 0.05:
            return 1 if left < right else -1
        return 1 if obs[0] + obs[1] <= obs[6] + obs[7] else -1

    def _follow(self, obs) -> int:
        left = self.side > 0
        side, diag, fside = (obs[0], obs[1], obs[2]) if left else (obs[7], obs[6], obs[5])
        toward, away = (1, 2) if left else (2, 1)
        front = min(obs[3], obs[4])
        if front < self.near or fside < self.near * 0.8 or diag < self.follow_distance * 0.9:
            if front < self.near and min(obs[0], obs[7]) < self.near and self.last != 3:
                return 3  # a dead end: turn round (never twice in a row)
            return away
        if side > self.lost_distance and diag > self.lost_distance:
            return 0 if self.last == toward else toward
        return 0

    def _break_cycles(self, p) -> None:
        """A deterministic follower that comes back to a pose it held, with the same side, would
        repeat itself forever (in a passage too narrow for its 45 deg turns, or round a loop that
        never meets the m-line closer to the goal): it follows the other side from there."""
        key = (round(p[0] / 0.05), round(p[1] / 0.05), round(self.heading / (math.pi / 4)) % 8, self.side)
        if key in self.seen:
            self.side = -self.side
            self.flips += 1
            self.seen.clear()
        self.seen.add(key)

    def motion_action(self, obs) -> int:
        p = self._position(obs)
        if self.start is None:
            self.start = p
        if self.mode == "follow":
            self.follow_steps += 1
            offset = self._offset(p)
            crossed = self.prev_offset is not None and (offset == 0.0 or (offset > 0) != (self.prev_offset > 0))
            self.prev_offset = offset
            if (self.follow_steps > self.min_follow_steps and (crossed or abs(offset) < self.mline_tolerance)
                    and obs[8] < self.hit_distance - self.leave_margin):
                self.mode = "goal"
            else:
                self._break_cycles(p)
                return self._follow(obs)
        if self._blocked_ahead(obs):
            self.mode = "follow"
            self.hits += 1
            self.hit_distance = obs[8]
            self.side = self._hit_side(obs)
            self.follow_steps = 0
            self.seen.clear()
            self.prev_offset = self._offset(p)
            return 2 if self.side > 0 else 1
        return self._to_goal(obs)
