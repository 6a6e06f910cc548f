"""Tabular Q-learning's episode loop in compiled code (numba): the paper's protocol is sequential
(one robot, episodes in order), but no step needs Python.

The same arithmetic as :func:`..qlearning.learning_episode` on the gymnasium env, on the rollout
engine's physics (one slot, :mod:`..envs.engine`): the exploration draws from the run's
``random.Random`` (CPython's Mersenne Twister, re-implemented; its state carried in and out), the
state ids from the float32 observation, eq. (2) in the same floating-point operations. The
tables, curves and recorded samples are the same (tests/test_qlearning_compiled.py).
"""

from __future__ import annotations

import random

import numpy as np

from ..envs.engine import _reset_obs, _step, obs_row, start_slot
from ..envs.physics import jit
from .quantize import state_of


@jit
def _mt_next(mt, pos):
    """genrand_uint32 of CPython's _randommodule.c on the state ``mt`` (624 words) at ``pos[0]``."""
    if pos[0] >= 624:
        for kk in range(624):
            y = (mt[kk] & 0x80000000) | (mt[(kk + 1) % 624] & 0x7FFFFFFF)
            mt[kk] = mt[(kk + 397) % 624] ^ (y >> 1) ^ (0x9908B0DF if (y & 1) else 0)
        pos[0] = 0
    y = mt[pos[0]]
    pos[0] += 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


@jit
def _mt_random(mt, pos):
    """random.random(): genrand_res53."""
    a = _mt_next(mt, pos) >> 5
    b = _mt_next(mt, pos) >> 6
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)


@jit
def _mt_below4(mt, pos):
    """random.randrange(4): getrandbits(3) until < 4."""
    r = _mt_next(mt, pos) >> 29
    while r >= 4:
        r = _mt_next(mt, pos) >> 29
    return r


@jit
def _greedy(q, s):
    best, arg = q[s, 0], 0
    for k in range(1, q.shape[1]):
        if q[s, k] > best:
            best, arg = q[s, k], k
    return arg


@jit
def _learn_chunk(e0, e1, sched, eps_arr, q, visits, obs_sum, obs_count, hp, conv, trailing, mt, pos, table, counts,  # noqa: C901  (a numba kernel: one compiled loop)
                 radix, signed, tasks, wid, X, Y, H, GX, GY, STEPS, PATH, TERMS, RANGES, GD, GB, REWARD, OUTCOME, act,
                 params, spec, w, rew, geo, cell_start, items, walls, edges, poly_edges, bounds, circles, vx, vy, nx,
                 ny, poly_range, stamps, tick, ticks_per_step, out_ret, out_maxdq, out_steps, out_outcome, out_flips,
                 rec_obs, rec_lab, rec_off, record):
    """Episodes e0 .. e1 - 1 of ``sched`` ((world, task) rows): learning_episode's loop. ``hp``:
    gamma, constant alpha (1/0), alpha value, omega, alpha floor, flip_visits; ``conv``: max_dq
    rule (1/0), window, tol, stop (1/0). Stops early after an episode that meets the max_dq rule
    with stop, or when the record buffer could not hold another episode. Returns the episodes run
    and the trailing count of episodes with max |dQ| < tol."""
    gamma, const_alpha, alpha_value, omega, alpha_min, flip_visits = hp[0], hp[1] > 0, hp[2], hp[3], hp[4], hp[5]
    slot = np.zeros(1, dtype=np.int64)
    a_arr = np.zeros(1, dtype=np.int64)
    obs = np.empty(10, dtype=np.float32)
    cap = rec_obs.shape[0]
    n_rec = 0
    done = 0
    rec_off[0] = 0
    max_steps = int(params[3])
    for e in range(e0, e1):
        if record and n_rec + max_steps + 1 > cap:
            break
        start_slot(0, sched[e, 0], sched[e, 1], tasks, wid, X, Y, H, GX, GY, STEPS, PATH, OUTCOME)
        _reset_obs(slot, wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds,
                   circles, stamps, tick[0], RANGES, GD, GB, TERMS)
        tick[0] += 8
        obs_row(0, RANGES, GD, GB, obs)
        s = state_of(obs, table, counts, radix, signed)
        eps = eps_arr[e]
        ret, max_dq, steps, flips = 0.0, 0.0, 0, 0
        while True:
            g = _greedy(q, s)
            if _mt_random(mt, pos) < eps:
                a = _mt_below4(mt, pos)
            else:
                a = g
            if record:
                rec_obs[n_rec, :] = obs
                rec_lab[n_rec] = g
                n_rec += 1
            for i in range(10):
                obs_sum[s, i] += np.float64(obs[i])
            obs_count[s] += 1
            a_arr[0] = a
            _step(slot, a_arr, wid, X, Y, H, GX, GY, STEPS, PATH, TERMS, RANGES, GD, GB, REWARD, OUTCOME, act, params,
                  spec, w, rew, geo, cell_start, items, walls, edges, poly_edges, bounds, circles, vx, vy, nx, ny,
                  poly_range, stamps, tick[0], ticks_per_step)
            tick[0] += ticks_per_step
            obs_row(0, RANGES, GD, GB, obs)
            s2 = state_of(obs, table, counts, radix, signed)
            r = REWARD[0]
            term = OUTCOME[0] == 1 or OUTCOME[0] == 2
            n = visits[s, a]
            visits[s, a] = n + 1
            if const_alpha:
                alpha = alpha_value
            else:
                alpha = (1.0 + n) ** -omega
                alpha = alpha if alpha > alpha_min else alpha_min
            if term:
                target = r
            else:
                m = q[s2, 0]
                for j in range(1, q.shape[1]):
                    if q[s2, j] > m:
                        m = q[s2, j]
                target = r + gamma * m
            dq = alpha * (target - q[s, a])
            q[s, a] += dq
            if abs(dq) > max_dq:
                max_dq = abs(dq)
            if (a == g and dq < 0) or (a != g and dq > 0):
                tot = 0
                for j in range(visits.shape[1]):
                    tot += visits[s, j]
                if _greedy(q, s) != g and tot > flip_visits:
                    flips += 1
            ret += r
            steps += 1
            s = s2
            if OUTCOME[0] != 0:
                break
        if record and OUTCOME[0] == 1:
            rec_obs[n_rec, :] = obs
            rec_lab[n_rec] = 4  # STOP: the final observation, where the stop rule holds
            n_rec += 1
        j = e - e0
        out_ret[j], out_maxdq[j], out_steps[j], out_outcome[j], out_flips[j] = ret, max_dq, steps, OUTCOME[0], flips
        done += 1
        rec_off[done] = n_rec
        trailing = trailing + 1 if max_dq < conv[2] else 0
        if conv[0] > 0 and conv[3] > 0 and trailing >= conv[1]:
            break
    return done, trailing


def mt_state(rnd: random.Random) -> tuple[np.ndarray, np.ndarray]:
    """``rnd``'s Mersenne Twister state as the compiled draws read it: 624 words and the position."""
    words = rnd.getstate()[1]
    return np.array(words[:624], dtype=np.uint64), np.array([words[624]], dtype=np.int64)


def set_mt_state(rnd: random.Random, mt: np.ndarray, pos: np.ndarray) -> None:
    """Carry the compiled draws' state back into ``rnd`` (its gauss_next is kept)."""
    version, _, gauss = rnd.getstate()
    rnd.setstate((version, tuple(int(v) for v in mt) + (int(pos[0]),), gauss))


RECORD_ROWS = 1 << 18  # observations the compiled loop records before it hands them to Python (10 MB)


class CompiledLearner:
    """The episodes of a training run on the engine's physics in compiled code, in chunks; the
    same episodes, tables and curves as ``learning_episode`` on the env (tests/test_qlearning_compiled.py).
    For the exact sonar cone without sensor noise (else :func:`train` steps the env)."""

    def __init__(self, worlds, env_cfg, reward_cfg, quantizer, q_cfg, rnd: random.Random):
        from ..envs.engine import RolloutEngine

        self.engine = RolloutEngine(worlds, env_cfg, reward_cfg, n_slots=1)
        self.quantizer = quantizer
        a, c = q_cfg.alpha, q_cfg.convergence
        self.hp = np.array([q_cfg.gamma, 1.0 if a.schedule == "constant" else 0.0, a.value, a.omega, a.min,
                            c.min_visits], dtype=np.float64)
        self.conv = np.array([1.0 if c.rule == "max_dq" else 0.0, c.window, c.tol, 1.0 if c.stop else 0.0])
        self.rnd = rnd
        self.tick = np.zeros(1, dtype=np.int64)

    def run(self, e0: int, e1: int, sched: np.ndarray, eps: np.ndarray, q, visits, obs_sum, obs_count, trailing: int,
            record: bool):
        """Episodes from e0 up to (at most) e1; returns their (return, max |dQ|, steps, outcome,
        flips) arrays, the recorded observations and labels per episode, and the trailing count."""
        eng, b, qz = self.engine, self.engine.bank, self.quantizer
        mt, pos = mt_state(self.rnd)
        n = e1 - e0
        out = [np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
               np.zeros(n, dtype=np.int64)]
        rows = max(RECORD_ROWS, eng.cfg.max_steps + 2) if record else 1
        rec_obs, rec_lab = np.empty((rows, 10), dtype=np.float32), np.empty(rows, dtype=np.int8)
        rec_off = np.zeros(n + 1, dtype=np.int64)
        b.stamps[:] = -1
        self.tick[0] = 0
        done, trailing = _learn_chunk(
            e0, e1, sched, eps, q, visits, obs_sum, obs_count, self.hp, self.conv, trailing, mt, pos, *qz.edge_table(),
            eng._tasks, eng.world, eng.x, eng.y, eng.heading, eng._gx, eng._gy,
            eng.steps, eng.path_length, eng._terms, eng.ranges, eng.goal_distance, eng.goal_bearing, eng.reward,
            eng.outcome, eng._act, eng._params, eng._spec, eng._w, eng._rew, b.geo, b.cell_start, b.items, b.walls,
            b.edges, b.poly_edges, b.bounds, b.circles, b.vx, b.vy, b.nx, b.ny, b.poly_range, b.stamps, self.tick,
            eng._ticks, *out, rec_obs, rec_lab, rec_off, record)
        set_mt_state(self.rnd, mt, pos)
        episodes = [(rec_obs[rec_off[k]:rec_off[k + 1]], rec_lab[rec_off[k]:rec_off[k + 1]]) for k in range(done)]
        return [o[:done] for o in out], episodes, trailing


