"""The reward-driven retraining rule's episode loop in compiled code (numba).

The same arithmetic as ``run_episode(env, RetrainingController)`` on the gymnasium env, on the
rollout engine's physics (one slot): the stop rule, the network's winner
(:mod:`.ann_forward`), the exploration draws from the learner's ``random.Random`` (its state
carried in and out), the signal (``r``, ``R`` or ``td``), the signed eq. (7) step and the optional
hidden gradient step. Episodes run until an evaluation is due (the schedule of
:func:`..retrain.reward_learning`) or the run ends; Python evaluates and keeps the weights.
"""

from __future__ import annotations

import numpy as np

from ..envs.engine import _reset_obs, _step, obs_row, start_slot
from ..envs.physics import jit
from .ann_forward import ann_hidden, ann_winner, hidden_gradient_step, kohonen_signed
from .qlearning_loop import _mt_below4, _mt_random, mt_state, set_mt_state
from .quantize import state_of

SIGNAL_CODES = {"r": 0, "R": 1, "td": 2}


@jit
def _retrain_chunk(state, sched, budget, cycle, tasks, net, lowspan, rows, w_h, b_h, hp, mt, pos, critic_q, table,  # noqa: C901  (a numba kernel: one compiled loop)
                   counts, radix, signed, wid, X, Y, H, GX, GY, STEPS, PATH, TERMS, RANGES, GD, GB, REWARD, OUTCOME,
                   act, params, spec, w, rew, geo, cell_start, items, walls, edges, poly_edges, bounds, circles, vx, vy,
                   nx, ny, poly_range, stamps, tick, ticks_per_step, out_ret, out_steps, out_outcome, out_path,
                   out_task):
    """Episodes until an evaluation is due or the run ends. ``state``: episode, steps, next_eval,
    updates (in and out); ``sched``: episodes mode (1/0), episodes, eval_every, n_evals;
    ``budget``: the step budget; ``hp``: epsilon, lr, reward_gradient (1/0), lr_hidden, beta,
    signal code, goal radius, sonar min, max, gamma; ``net``: log_mask, clip (as floats).
    Returns the number of episodes run and whether an evaluation is due."""
    by_episodes, episodes, eval_every, n_evals = sched[0] > 0, sched[1], sched[2], sched[3]
    step_budget = budget
    epsilon, lr, grad, lr_hidden, beta = hp[0], hp[1], hp[2] > 0, hp[3], hp[4]
    signal, goal_radius, lo, hi, gamma = int(hp[5]), hp[6], hp[7], hp[8], hp[9]
    low, span, log_mask, clip = lowspan[0], lowspan[1], net[0], net[1, 0] > 0
    slot = np.zeros(1, dtype=np.int64)
    a_arr = np.zeros(1, dtype=np.int64)
    obs = np.empty(10)
    nxt = np.empty(10)
    x = np.empty(10)
    h = np.empty(w_h.shape[0])
    last_x = np.empty(10)
    last_h = np.empty(w_h.shape[0])
    n_run = 0
    due = False
    while (by_episodes and state[0] < episodes) or ((not by_episodes) and state[1] < step_budget):
        if n_run >= out_ret.shape[0]:
            break
        c = state[0] % cycle.shape[0]
        wi, ti = cycle[c, 0], cycle[c, 1]
        start_slot(0, wi, ti, tasks, wid, X, Y, H, GX, GY, STEPS, PATH, OUTCOME)
        _reset_obs(slot, wid, X, Y, H, GX, GY, spec, w, geo, cell_start, items, walls, edges, poly_edges, bounds,
                   circles, stamps, tick[0], RANGES, GD, GB, TERMS)
        tick[0] += 8
        obs_row(0, RANGES, GD, GB, obs)
        total, steps = 0.0, 0
        while True:
            if obs[8] < goal_radius:
                a = 4  # the stop rule
            else:
                ann_hidden(obs, low, span, log_mask, clip, w_h, b_h, x, h)
                a = ann_winner(h, rows)
                last_x[:] = x
                last_h[:] = h
                if epsilon > 0 and _mt_random(mt, pos) < epsilon:
                    a = _mt_below4(mt, pos)
            a_arr[0] = a
            _step(slot, a_arr, wid, X, Y, H, GX, GY, STEPS, PATH, TERMS, RANGES, GD, GB, REWARD, OUTCOME, act, params,
                  spec, w, rew, geo, cell_start, items, walls, edges, poly_edges, bounds, circles, vx, vy, nx, ny,
                  poly_range, stamps, tick[0], ticks_per_step)
            tick[0] += ticks_per_step
            obs_row(0, RANGES, GD, GB, nxt)
            r = REWARD[0]
            done = OUTCOME[0] != 0
            if a < 4:  # a motion action: its h was computed at this step
                if signal == 0:
                    z = r
                elif signal == 1:  # R_{t+1}: eq. (4) at the state the action led to
                    ob = 0.0
                    for i in range(8):
                        d = nxt[i]
                        d = lo if d < lo else (hi if d > hi else d)
                        ob -= w[i] * d
                    z = 0.0 + ob
                    z = z + w[8] * nxt[8]
                    z = z + w[9] * abs(nxt[9])
                else:  # td: the Q-table's temporal-difference error
                    s0 = state_of(obs, table, counts, radix, signed)
                    target = r
                    if not done:
                        s1 = state_of(nxt, table, counts, radix, signed)
                        m = critic_q[s1, 0]
                        for j in range(1, critic_q.shape[1]):
                            if critic_q[s1, j] > m:
                                m = critic_q[s1, j]
                        target += gamma * m
                    z = target - critic_q[s0, a]
                if z != 0.0:
                    sign = 1.0 if z > 0 else -1.0
                    if grad:
                        hidden_gradient_step(w_h, b_h, rows, last_x, last_h, a, z, beta, lr_hidden)
                    kohonen_signed(rows, a, last_h, sign, lr)
                    state[3] += 1
            total += r
            steps += 1
            obs[:] = nxt
            if done:
                break
        out_ret[n_run], out_steps[n_run], out_outcome[n_run], out_path[n_run] = total, steps, OUTCOME[0], PATH[0]
        out_task[n_run, 0], out_task[n_run, 1] = wi, ti
        n_run += 1
        state[0] += 1
        state[1] += steps
        if by_episodes:
            due = state[0] % eval_every == 0 or state[0] == episodes
        else:
            due = state[1] >= state[2] * step_budget / n_evals
            while state[1] >= state[2] * step_budget / n_evals:
                state[2] += 1
        if due:
            break
    return n_run, due


class CompiledRetraining:
    """:func:`..retrain.reward_learning`'s episodes for ``learner`` (a RetrainingController:
    its float64 weights are updated in place) on the engine's physics, in compiled code."""

    CHUNK = 4096  # episodes per call at most (between evaluations)

    def __init__(self, learner, worlds, env_cfg, reward_cfg, cfg, critic=None):
        from ..envs.engine import RolloutEngine

        self.engine = RolloutEngine(worlds, env_cfg, reward_cfg, n_slots=1)
        self.learner = learner
        s = env_cfg.sonar
        self.hp = np.array([cfg.epsilon, cfg.lr, 1.0 if cfg.hidden == "reward_gradient" else 0.0, cfg.lr_hidden,
                            learner.score_scale, SIGNAL_CODES[cfg.signal], env_cfg.goal_radius, s.min_range,
                            s.max_range, critic.gamma if critic is not None else 0.0])
        if critic is not None:
            self.critic = (np.ascontiguousarray(critic.q, dtype=np.float64), *critic.quantizer.edge_table())
        else:
            self.critic = (np.zeros((1, 4)), np.full((10, 1), np.inf), np.zeros(10, dtype=np.int64),
                           np.zeros(10, dtype=np.int64), False)
        self.net = np.array([learner.log_mask, np.full(len(learner.log_mask), 1.0 if learner.clip else 0.0)])
        self.lowspan = np.array([learner.low, learner.span])
        self.state = np.zeros(4, dtype=np.int64)
        self.tick = np.zeros(1, dtype=np.int64)

    def run(self, cycle, episodes: int | None, eval_every: int, step_budget: int | None, n_evals: int):
        """Episodes from the current state until an evaluation is due or the run ends: per
        episode (return, steps, outcome, path length, (world, task)), and whether one is due."""
        eng, b, lr = self.engine, self.engine.bank, self.learner
        mt, pos = mt_state(lr.rnd)
        n = self.CHUNK
        out = (np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros(n),
               np.zeros((n, 2), dtype=np.int64))
        sched = np.array([1 if episodes is not None else 0, episodes or 0, eval_every, n_evals], dtype=np.int64)
        self.state[3] = lr.updates
        b.stamps[:] = -1
        self.tick[0] = 0
        done, due = _retrain_chunk(
            self.state, sched, step_budget or 0, np.asarray(cycle, dtype=np.int64).reshape(-1, 2), eng._tasks,
            self.net, self.lowspan, lr.rows, lr.w, lr.b, self.hp, mt, pos, *self.critic, eng.world, eng.x, eng.y,
            eng.heading, eng._gx, eng._gy, eng.steps, eng.path_length, eng._terms, eng.ranges, eng.goal_distance,
            eng.goal_bearing, eng.reward, eng.outcome, eng._act, eng._params, eng._spec, eng._w, eng._rew, b.geo,
            b.cell_start, b.items, b.walls, b.edges, b.poly_edges, b.bounds, b.circles, b.vx, b.vy, b.nx, b.ny,
            b.poly_range, b.stamps, self.tick, eng._ticks, *out)
        set_mt_state(lr.rnd, mt, pos)
        lr.updates = int(self.state[3])
        return [o[:done] for o in out], bool(due)
