"""The batched rollout engine: N robots, each in its own world and task, stepped in lockstep.

Each slot is one robot of :class:`~.pioneer_nav.PioneerNavEnv`'s model: the same actions, the
same swept-circle moves (Chipmunk2D's queries re-implemented in :mod:`.physics`), the same exact
sonar cone, the same observation (float32), reward (eq. 4-5 with its terminal and time terms)
and episode end. One compiled call per step moves every active slot and reads its sonars; the
per-step Python cost is shared by the batch. pymunk stays the physics of record: the gymnasium
env uses it, and tests/test_engine.py steps both side by side.

Sonar noise and lost echoes (``env.sonar.noise_std``, ``dropout``) come from one generator per
slot, drawn in the env's order (the readings' noise, then the lost echoes, at each observation):
an episode reset with ``seed=s`` reads the same noise as ``env.reset(seed=s)``.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import seeding

from ..core.config import parse
from .config import STOP, EnvConfig
from .physics import WorldBank, cone_ranges_grid, jit, max_chords, move, py_hypot
from .reward import RewardConfig

TWO_PI = 2.0 * math.pi
NOISE_CHUNK = 64  # observations of noise drawn at a time per slot (the same stream as one at a time)


@jit
def _observe(s, wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds, circles,
             stamps, tick0, RANGES, GD, GB, TERMS):
    """The noise-free readings, d_rg, theta_rg and the eq. (4) terms of slot ``s``."""
    cone_ranges_grid(wid[s], X[s], Y[s], H[s], spec, geo[wid[s]], cell_start, items, walls, edges, poly_edges, bounds,
                     circles, stamps, tick0, RANGES[s])
    dx, dy = GX[s] - X[s], GY[s] - Y[s]
    gd = py_hypot(dx, dy)
    gb = (math.atan2(dy, dx) - H[s] + math.pi) % TWO_PI - math.pi
    GD[s], GB[s] = gd, gb
    obstacle = 0.0
    for i in range(8):
        obstacle -= w[i] * RANGES[s, i]
    TERMS[s, 0], TERMS[s, 1], TERMS[s, 2] = obstacle, w[8] * gd, w[9] * abs(gb)


@jit
def _reset_obs(slots, wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds, circles,
               stamps, tick0, RANGES, GD, GB, TERMS):
    for k in range(slots.shape[0]):
        _observe(slots[k], wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds,
                 circles, stamps, tick0 + 8 * k, RANGES, GD, GB, TERMS)


@jit
def _step(slots, actions, wid, X, Y, H, GX, GY, STEPS, PATH, TERMS, RANGES, GD, GB, REWARD, OUTCOME, act, params,
          spec, w, rew, geo, cell_start, items, walls, edges, poly_edges, bounds, circles, vx, vy, nx, ny, poly_range,
          stamps, tick0, ticks_per_slot):
    """One step of every slot in ``slots``. ``OUTCOME``: 1 success, 2 collision, 3 time-out,
    0 running. ``params``: radius, max_chord_angle, goal_radius, max_steps."""
    radius, max_chord, goal_radius, max_steps = params[0], params[1], params[2], params[3]
    for k in range(slots.shape[0]):
        s = slots[k]
        a = actions[k]
        tick = tick0 + ticks_per_slot * k
        v, omega, duration = act[a, 0], act[a, 1], act[a, 2]
        collided = False
        if a != STOP:
            x, y, h, frac, collided = move(wid[s], radius, X[s], Y[s], H[s], v, omega, duration, max_chord,
                                           geo[wid[s]], cell_start, items, walls, vx, vy, nx, ny, poly_range, bounds,
                                           circles, stamps, tick + 8)
            X[s], Y[s], H[s] = x, y, (h + math.pi) % TWO_PI - math.pi
            PATH[s] += abs(v) * duration * frac
        STEPS[s] += 1
        b0, b1, b2 = TERMS[s, 0], TERMS[s, 1], TERMS[s, 2]
        _observe(s, wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds, circles,
                 stamps, tick, RANGES, GD, GB, TERMS)
        success = (not collided) and GD[s] < goal_radius
        terminal = (rew[0] if collided else 0.0) + (rew[1] if success else 0.0)
        # sum(terms.values()) of reward.step_reward: obstacle, goal distance, bearing, terminal, time
        r = 0.0 + (TERMS[s, 0] - b0)
        r = r + (TERMS[s, 1] - b1)
        r = r + (TERMS[s, 2] - b2)
        r = r + terminal
        r = r + (-rew[2] * duration)
        REWARD[s] = r
        if success:
            OUTCOME[s] = 1
        elif collided:
            OUTCOME[s] = 2
        elif STEPS[s] >= max_steps:
            OUTCOME[s] = 3
        else:
            OUTCOME[s] = 0


@jit
def obs_row(s, RANGES, GD, GB, out):
    """Slot ``s``'s observation into ``out`` (10,), each value rounded to float32 (the env's
    observation, widened where ``out`` is float64)."""
    for i in range(8):
        out[i] = np.float32(RANGES[s, i])
    out[8] = np.float32(GD[s])
    out[9] = np.float32(GB[s])


@jit
def _obs32(slots, RANGES, GD, GB, OBS):
    for k in range(slots.shape[0]):
        obs_row(slots[k], RANGES, GD, GB, OBS[slots[k]])


@jit
def start_slot(s, wi, ti, tasks, wid, X, Y, H, GX, GY, STEPS, PATH, OUTCOME):
    """Put slot ``s`` at the start of task ``ti`` of world ``wi`` (``tasks``: the engine's
    (world, task) -> x, y, wrapped heading, goal x, goal y)."""
    k = tasks[wi, ti]
    wid[s] = wi
    X[s], Y[s], H[s], GX[s], GY[s] = k[0], k[1], k[2], k[3], k[4]
    STEPS[s] = 0
    PATH[s] = 0.0
    OUTCOME[s] = 0


RUNNING, SUCCESS, COLLISION, TIMEOUT = 0, 1, 2, 3


class RolloutEngine:
    """``n_slots`` robots over ``worlds`` (each :class:`~..worlds.World` with its tasks).

    ``reset(slot, world, task, seed)`` starts an episode in a slot; ``step(slots, actions)``
    steps those slots (actions 0..4, the env's); after it ``obs[slot]`` (float32, the env's
    observation), ``reward``, ``outcome`` (RUNNING, SUCCESS, COLLISION, TIMEOUT), ``x``, ``y``,
    ``heading``, ``steps``, ``path_length`` hold each slot's state. ``bank``: a
    :class:`~.physics.WorldBank` of the same worlds to share between engines."""

    def __init__(self, worlds, config=None, reward=None, n_slots: int = 1, bank: WorldBank | None = None,
                 chunked_noise: bool = True):
        self.cfg: EnvConfig = parse(EnvConfig, config, "env")
        self.reward_cfg: RewardConfig = parse(RewardConfig, reward, "reward")
        if n_slots < 1:
            raise ValueError(f"n_slots must be >= 1, got {n_slots}")
        self.worlds = list(worlds)
        s = self.cfg.sonar
        if s.model != "cone":
            raise ValueError(f"the rollout engine models the exact sonar cone only (env.sonar.model: cone), got {s.model!r}")
        r = self.cfg.robot.radius
        self.bank = bank if bank is not None else WorldBank.from_worlds(self.worlds, r + s.max_range)
        if self.bank.n_worlds != len(self.worlds):
            raise ValueError(f"the bank holds {self.bank.n_worlds} worlds, the engine was given {len(self.worlds)}")
        width = max([len(w.tasks) for w in self.worlds] + [1])
        self._tasks = np.zeros((len(self.worlds), width, 5))  # each task's start pose and goal
        self._n_tasks = np.array([len(w.tasks) for w in self.worlds], dtype=np.int64)
        for i, wd in enumerate(self.worlds):
            for j, t in enumerate(wd.tasks):
                self._tasks[i, j] = (*t.start, (t.heading + math.pi) % TWO_PI - math.pi, *t.goal)
        acts = [(a.v, a.omega, a.duration) for a in self.cfg.action_list()]
        self._act = np.array(acts, dtype=np.float64)
        self._ticks = 8 + max_chords(acts, self.cfg.max_chord_angle)
        self._params = np.array([r, self.cfg.max_chord_angle, self.cfg.goal_radius, self.cfg.max_steps], dtype=np.float64)
        self._spec = np.array([r, math.radians(s.cone_deg) / 2.0, s.min_range, s.max_range,
                               *[math.radians(a) for a in s.angles_deg]])
        self._w = np.array(self.reward_cfg.w, dtype=np.float64)
        rc = self.reward_cfg
        self._rew = np.array([rc.collision, rc.goal, rc.time_cost], dtype=np.float64)
        n = self.n_slots = int(n_slots)
        self.world = np.zeros(n, dtype=np.int64)
        self.task = np.zeros(n, dtype=np.int64)
        self.x, self.y, self.heading = np.zeros(n), np.zeros(n), np.zeros(n)
        self._gx, self._gy = np.zeros(n), np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.path_length = np.zeros(n)
        self._terms = np.zeros((n, 3))
        self.ranges = np.zeros((n, 8))  # noise-free readings [m]
        self.goal_distance, self.goal_bearing = np.zeros(n), np.zeros(n)
        self.reward = np.zeros(n)
        self.outcome = np.zeros(n, dtype=np.int64)
        self.obs = np.zeros((n, 10), dtype=np.float32)
        self._noisy = s.noise_std > 0 or s.dropout > 0
        # noise drawn NOISE_CHUNK observations ahead (the same stream while nothing else draws
        # from the slot's generator; off where the generator also draws tasks: the vector env)
        self._chunk = NOISE_CHUNK if chunked_noise else 1
        self._rngs: list = [None] * n
        self._buf = np.zeros((n, NOISE_CHUNK, 8))
        self._pos = np.full(n, NOISE_CHUNK, dtype=np.int64)

    # -- episodes ---------------------------------------------------------------------------

    def reset(self, slots, worlds, tasks, seeds=None, rngs=None) -> None:
        """Start the episodes of ``tasks`` (indices into each world's tasks) of ``worlds``
        (indices into the engine's worlds) in ``slots``; ``seeds`` (one per slot, or None)
        reseed each slot's noise generator as ``env.reset(seed=...)`` would; ``rngs`` (one per
        slot, or None) give each slot the generator to draw its noise from instead."""
        slots = np.asarray(slots, dtype=np.int64).reshape(-1)
        worlds = np.broadcast_to(np.asarray(worlds, dtype=np.int64), slots.shape)
        tasks = np.broadcast_to(np.asarray(tasks, dtype=np.int64), slots.shape)
        bad = (worlds < 0) | (worlds >= len(self.worlds))
        if bad.any():
            raise ValueError(f"world {worlds[bad][0]} out of range: the engine holds {len(self.worlds)} worlds")
        bad = (tasks < 0) | (tasks >= self._n_tasks[worlds])
        if bad.any():
            w = worlds[bad][0]
            raise ValueError(f"task {tasks[bad][0]} out of range: world {w} has {self._n_tasks[w]} tasks")
        start = self._tasks[worlds, tasks]  # x, y, heading (wrapped), goal x, goal y
        self.world[slots], self.task[slots] = worlds, tasks
        self.x[slots], self.y[slots], self.heading[slots] = start[:, 0], start[:, 1], start[:, 2]
        self._gx[slots], self._gy[slots] = start[:, 3], start[:, 4]
        self.steps[slots] = 0
        self.path_length[slots] = 0.0
        self.outcome[slots] = RUNNING
        if self._noisy or seeds is not None or rngs is not None:
            for k, s in enumerate(slots.tolist()):
                seed = None if seeds is None else seeds[k]
                if rngs is not None and rngs[k] is not None:
                    if rngs[k] is not self._rngs[s]:
                        self._rngs[s] = rngs[k]
                        self._pos[s] = NOISE_CHUNK
                elif seed is not None:
                    self._rngs[s] = seeding.np_random(int(seed))[0]
                    self._pos[s] = NOISE_CHUNK
                elif self._noisy and self._rngs[s] is None:
                    raise ValueError(f"slot {s}: sonar noise needs a seed on the slot's first reset")
        b = self.bank
        _reset_obs(slots, self.world, self.x, self.y, self.heading, self._gx, self._gy, self._spec, self._w, b.geo,
                   b.cell_start, b.items, b.walls, b.edges, b.poly_edges, b.bounds, b.circles, b.stamps,
                   b.ticks(8 * len(slots)), self.ranges, self.goal_distance, self.goal_bearing, self._terms)
        self._make_obs(slots)

    def reobserve(self, slots) -> None:
        """Recompute ``slots``' readings, observation and reward terms from their poses, as a
        reset does (after :mod:`.replay` has moved them without the physics)."""
        slots = np.asarray(slots, dtype=np.int64).reshape(-1)
        b = self.bank
        _reset_obs(slots, self.world, self.x, self.y, self.heading, self._gx, self._gy, self._spec, self._w, b.geo,
                   b.cell_start, b.items, b.walls, b.edges, b.poly_edges, b.bounds, b.circles, b.stamps,
                   b.ticks(8 * len(slots)), self.ranges, self.goal_distance, self.goal_bearing, self._terms)
        self._make_obs(slots)

    def step(self, slots, actions) -> None:
        """Step ``slots`` (running episodes) with ``actions`` (0..4, one per slot)."""
        slots = np.asarray(slots, dtype=np.int64)
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape != slots.shape:
            raise ValueError(f"{slots.shape[0]} slots but {actions.shape} actions")
        if actions.size and not (0 <= actions.min() and actions.max() < len(self._act)):
            raise ValueError(f"actions must be integers in [0, {len(self._act)}), got {actions.min()}..{actions.max()}")
        b = self.bank
        _step(slots, actions, self.world, self.x, self.y, self.heading, self._gx, self._gy, self.steps, self.path_length,
              self._terms, self.ranges, self.goal_distance, self.goal_bearing, self.reward, self.outcome, self._act,
              self._params, self._spec, self._w, self._rew, b.geo, b.cell_start, b.items, b.walls, b.edges,
              b.poly_edges, b.bounds, b.circles, b.vx, b.vy, b.nx, b.ny, b.poly_range, b.stamps,
              b.ticks(self._ticks * len(slots)), self._ticks)
        self._make_obs(slots)

    # -- observations -----------------------------------------------------------------------

    def _make_obs(self, slots: np.ndarray) -> None:
        if not self._noisy:
            _obs32(slots, self.ranges, self.goal_distance, self.goal_bearing, self.obs)
            return
        obs = self.obs
        obs[slots, :8] = self._noisy_ranges(slots)
        obs[slots, 8] = self.goal_distance[slots]
        obs[slots, 9] = self.goal_bearing[slots]

    def _noisy_ranges(self, slots: np.ndarray) -> np.ndarray:
        """The env's ``_observe`` noise: clip(ranges + N(0, std), range), then lost echoes."""
        s = self.cfg.sonar
        noisy = self.ranges[slots].copy()
        if (s.noise_std > 0 and s.dropout > 0) or self._chunk == 1:  # drawn one observation at a time
            for k, slot in enumerate(slots.tolist()):
                rng = self._rngs[slot]
                row = noisy[k]
                if s.noise_std > 0:
                    row = np.clip(row + rng.normal(0.0, s.noise_std, 8), s.min_range, s.max_range)
                if s.dropout > 0:
                    row = np.where(rng.random(8) < s.dropout, s.max_range, row)
                noisy[k] = row
            return noisy
        for slot in slots[self._pos[slots] >= NOISE_CHUNK].tolist():
            rng = self._rngs[slot]
            self._buf[slot] = (rng.normal(0.0, s.noise_std, (NOISE_CHUNK, 8)) if s.noise_std > 0
                               else rng.random((NOISE_CHUNK, 8)))
            self._pos[slot] = 0
        draw = self._buf[slots, self._pos[slots]]
        self._pos[slots] += 1
        if s.noise_std > 0:
            return np.clip(noisy + draw, s.min_range, s.max_range)
        return np.where(draw < s.dropout, s.max_range, noisy)
