"""Exact fast-forward of episodes caught in a cycle, on the noise-free rollout engine.

Without sonar noise the engine's step is a function of a slot's pose (x, y, heading) and action
alone: the readings, the observation, the reward and whether the step ends the episode; a move
that ends without contact adds |v| x duration to the path (``move`` returns fraction 1.0). So once
a slot's pose equals, bit for bit, its pose of ``lag`` steps ago (``lag`` < :data:`DEPTH`), and
the controller then picks the action it picked ``lag`` steps ago, the step repeats that earlier
step exactly. A greedy table that oscillates (rotate, rotate; forward, rotate, forward, rotate)
does this until its time-out: on the validation tasks 90-100 % of the Q-tables' time-outs, which
are 65-97 % of their evaluation steps, repeat a pose within about 15-55 steps.

:class:`CycleReplay` keeps each slot's last :data:`DEPTH` poses, observations, rewards and
actions; a slot in a cycle gets its step written from that record instead of computed. The
controller is still asked at every step, with the same observation as before (its state and
counters evolve as they would), and the first time it picks another action than the cycle's the
slot goes back to the physics from its current pose, which is exact. Rows, trajectories and
controller state are the same, bit for bit (tests/test_replay.py); only the physics of repeated
steps is skipped. With sonar noise or lost echoes nothing repeats, and the replay is off.
"""

from __future__ import annotations

import numpy as np

from .config import STOP
from .engine import RUNNING, TIMEOUT
from .physics import jit

DEPTH = 32  # steps of each slot's record: cycles up to 31 steps long are replayed


@jit
def _record_find(slots, actions, steps, xb, yb, hb, obs, reward, outcome, pose, obs_r, rew_r, act_r, lag):
    """Record each slot's step (its pose as bits) and, for those still running, set ``lag`` to
    the fewest steps back at which the pose was the same, bit for bit (0: none in the record)."""
    d = pose.shape[1]
    for k in range(slots.shape[0]):
        s = slots[k]
        n = steps[s]
        j = n % d
        pose[s, j, 0], pose[s, j, 1], pose[s, j, 2] = xb[s], yb[s], hb[s]
        for i in range(obs.shape[1]):
            obs_r[s, j, i] = obs[s, i]
        rew_r[s, j] = reward[s]
        act_r[s, j] = actions[k]
        if outcome[s] != RUNNING:
            continue
        for back in range(1, min(n, d - 1) + 1):
            i = (n - back) % d
            if pose[s, i, 0] == xb[s] and pose[s, i, 1] == yb[s] and pose[s, i, 2] == hb[s]:
                lag[s] = back
                break


@jit
def _replay(slots, actions, steps, xb, yb, hb, path, obs, reward, outcome, pose, obs_r, rew_r, act_r, lag, step_path,
            max_steps, mode):
    """The slots in a cycle whose action is the cycle's: their step written from the record
    (``mode[k]`` 1). ``mode[k]`` 0: a slot for the physics; 2: one whose action left its cycle
    (``lag`` cleared: the physics goes on from its pose). Returns the steps written."""
    d = pose.shape[1]
    done = 0
    for k in range(slots.shape[0]):
        s = slots[k]
        mode[k] = 0
        if lag[s] == 0:
            continue
        n = steps[s]
        src = (n + 1 - lag[s]) % d
        a = actions[k]
        if act_r[s, src] != a:
            lag[s] = 0
            mode[k] = 2
            continue
        mode[k] = 1
        dst = (n + 1) % d
        xb[s], yb[s], hb[s] = pose[s, src, 0], pose[s, src, 1], pose[s, src, 2]
        pose[s, dst, 0], pose[s, dst, 1], pose[s, dst, 2] = pose[s, src, 0], pose[s, src, 1], pose[s, src, 2]
        path[s] += step_path[a]
        steps[s] = n + 1
        reward[s] = rew_r[s, src]
        rew_r[s, dst] = rew_r[s, src]
        act_r[s, dst] = a
        for i in range(obs.shape[1]):
            obs[s, i] = obs_r[s, src, i]
            obs_r[s, dst, i] = obs_r[s, src, i]
        outcome[s] = TIMEOUT if n + 1 >= max_steps else RUNNING
        done += 1
    return done


class CycleReplay:
    """The record and the replay for every slot of ``engine`` (a noise-free
    :class:`~.engine.RolloutEngine`). Call :meth:`started` after ``engine.reset`` of slots,
    :meth:`step` in place of ``engine.step``."""

    def __init__(self, engine, depth: int = DEPTH):
        if engine._noisy:
            raise ValueError("cycles repeat only without sonar noise or lost echoes")
        if depth < 2:
            raise ValueError(f"depth must be >= 2, got {depth}")
        self.engine = engine
        n, self.depth = engine.n_slots, int(depth)
        self.pose = np.zeros((n, depth, 3), dtype=np.int64)  # after step j at index j % depth: x, y, heading (bits)
        self.obs = np.zeros((n, depth, engine.obs.shape[1]), dtype=engine.obs.dtype)
        self.reward = np.zeros((n, depth))
        self.action = np.zeros((n, depth), dtype=np.int64)  # the action that led to it
        self.lag = np.zeros(n, dtype=np.int64)  # > 0: the slot repeats the step of this many steps ago
        act = engine._act
        self._path = np.abs(act[:, 0]) * act[:, 2] * 1.0  # a step's path without contact, as the engine adds it
        self._path[STOP] = 0.0  # the engine moves nothing on stop
        self._bits = (engine.x.view(np.int64), engine.y.view(np.int64), engine.heading.view(np.int64))
        self.replayed = 0  # steps written from the record
        self.computed = 0  # steps the physics computed

    def started(self, slots) -> None:
        """New episodes in ``slots`` (after ``engine.reset``): their records start at step 0."""
        slots = np.asarray(slots, dtype=np.int64)
        self.lag[slots] = 0
        self._record(slots, np.zeros(len(slots), dtype=np.int64))

    def _record(self, slots: np.ndarray, actions: np.ndarray) -> None:
        e = self.engine
        _record_find(slots, actions, e.steps, *self._bits, e.obs, e.reward, e.outcome, self.pose, self.obs,
                     self.reward, self.action, self.lag)

    def step(self, slots, actions) -> None:
        """``engine.step(slots, actions)``, the repeated steps written from the record."""
        e = self.engine
        slots = np.asarray(slots, dtype=np.int64)
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape != slots.shape:
            raise ValueError(f"{slots.shape[0]} slots but {actions.shape} actions")
        mode = np.empty(len(slots), dtype=np.int64)
        written = _replay(slots, actions, e.steps, *self._bits, e.path_length, e.obs, e.reward, e.outcome, self.pose,
                          self.obs, self.reward, self.action, self.lag, self._path, e.cfg.max_steps, mode)
        if written or mode.any():
            self.replayed += written
            left = slots[mode == 2]
            if left.size:  # their readings and reward terms are those of the pose the cycle was found at
                e.reobserve(left)
            phys = mode != 1
            slots, actions = slots[phys], actions[phys]
        if not slots.size:
            return
        e.step(slots, actions)
        self.computed += slots.size
        self._record(slots, actions)
