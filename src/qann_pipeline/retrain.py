"""Reward-driven retraining of the Q-ANN (Xiao, Liao, Zhou, section V.B, Fig. 3).

The supervised network drives the robot in the training worlds; after each action m_c with
reward r_t (eq. 5), the winning output row is strengthened when r_t > 0 and weakened when r_t < 0:

    W_c <- W_c + sign(r_t) lr (h - W_c)             (the Kohonen rule of eq. (7), reward-signed)

with ``lr`` far below the supervised rate ("the weights will have a micro-regulating only in this
phase"). With ``hidden: reward_gradient`` the hidden weights also take the eq. (6) gradient step
towards the chosen action, scaled by r_t (away from it when r_t < 0):

    W_ij <- W_ij - lr_hidden r_t dE_c/dW_ij,  E_c = sum_m (y_m - [m = c])^2 / 2,  y_m = exp(-beta d_m)

``hidden: frozen`` (the default) leaves W_ij as trained.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .config import require
from .controllers import ANNController, run_episode
from .envs.config import N_MOTION_ACTIONS
from .worlds import task_cycle


@dataclass(frozen=True)
class RetrainConfig:
    episodes: int = 500  # retraining episodes, cycling over all training tasks (worlds interleaved)
    lr: float = 0.001  # the reward-signed Kohonen rate: a tenth of the supervised eq. (7) rate
    hidden: Literal["frozen", "reward_gradient"] = "frozen"  # whether W_ij moves too
    lr_hidden: float = 0.001  # W_ij's rate for hidden = reward_gradient
    max_steps: int = 500  # per retraining and evaluation episode
    eval_every: int = 100  # episodes between greedy evaluations on all training tasks

    def check(self, prefix: str) -> None:
        require(self.episodes >= 0, f"{prefix}.episodes", "must be >= 0")
        require(0 < self.lr <= 1, f"{prefix}.lr", f"must be in (0, 1], got {self.lr}")
        require(self.lr_hidden > 0, f"{prefix}.lr_hidden", "must be > 0")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_every >= 1, f"{prefix}.eval_every", "must be >= 1")


class RetrainingController(ANNController):
    """An ANN controller that applies the reward-signed update after every step."""

    name = "q_ann_retraining"

    def __init__(self, model, goal_radius: float, cfg: RetrainConfig):
        super().__init__(model, goal_radius)
        self.cfg = cfg
        self.updates = 0

    def observe(self, obs, action: int, reward: float, next_obs, done: bool) -> None:
        if action >= N_MOTION_ACTIONS or self.last_h is None or reward == 0.0:
            return
        h = self.last_h
        sign = 1.0 if reward > 0 else -1.0
        if self.cfg.hidden == "reward_gradient":
            self._hidden_step(obs, h, action, reward)
        self.rows[action] += sign * self.cfg.lr * (h - self.rows[action])  # eq. (7), reward-signed
        self.updates += 1

    def _hidden_step(self, obs, h: np.ndarray, action: int, reward: float) -> None:
        # dE_c/dW_ij for E_c = sum_m (y_m - t_m)^2 / 2, y_m = exp(-beta ||h - W_m||^2), rows fixed.
        x = self.inputs(obs)
        diff = h - self.rows  # (5, n)
        beta = self.score_scale
        y = np.exp(-beta * (diff**2).sum(axis=1))
        t = np.zeros(len(y))
        t[action] = 1.0
        dE_dh = ((y - t) * y)[:, None] * (-2.0 * beta * diff)  # (5, n), summed below
        dE_dz = dE_dh.sum(axis=0) * h * (1.0 - h)
        self.w -= self.cfg.lr_hidden * reward * np.outer(dE_dz, x)
        self.b -= self.cfg.lr_hidden * reward * dE_dz


def evaluate_tasks(envs, controller) -> dict:
    res = [run_episode(env, controller, t) for env in envs for t in range(len(env.world.tasks))]
    ok = [r for r in res if r.success]
    return {
        "success_rate": len(ok) / len(res),
        "collision_rate": sum(r.collision for r in res) / len(res),
        "timeout_rate": sum(r.timeout for r in res) / len(res),
        "mean_path_length": float(np.mean([r.path_length for r in ok])) if ok else None,
        "episodes": len(res),
    }


def retrain(model, worlds, env_cfg, reward_cfg, cfg: RetrainConfig, progress: bool = False) -> dict:
    """Retrain ``model`` in place; returns before/after figures and the curves."""
    from .envs import PioneerNavEnv

    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    envs = [PioneerNavEnv(world=w, config=ecfg, reward=reward_cfg) for w in worlds]
    for k, env in enumerate(envs):
        env.reset(seed=k)
    cycle = task_cycle(worlds)
    schedule = [cycle[i % len(cycle)] for i in range(cfg.episodes)]
    learner = RetrainingController(model, env_cfg.goal_radius, cfg)
    start = time.perf_counter()
    before = evaluate_tasks(envs, ANNController(model, env_cfg.goal_radius))
    curve, evals = [], [{"episode": 0, **before}]
    it = schedule
    if progress:
        from tqdm import tqdm

        it = tqdm(schedule, desc="retrain_ann", unit="ep", mininterval=1.0)
    for episode, (w, t) in enumerate(it, start=1):
        r = run_episode(envs[w], learner, t)
        curve.append({"episode": episode, "world": w, "task": t, "return": r.reward, "steps": r.steps,
                      "success": int(r.success), "collision": int(r.collision), "path_length": r.path_length})
        if episode % cfg.eval_every == 0 or episode == len(schedule):
            learner.to_model(model)
            evals.append({"episode": episode, **evaluate_tasks(envs, ANNController(model, env_cfg.goal_radius))})
    learner.to_model(model)
    after = evals[-1] if len(evals) > 1 else before
    return {"before": before, "after": {k: v for k, v in after.items() if k != "episode"}, "curve": curve,
            "evals": evals, "updates": learner.updates, "episodes": len(schedule),
            "wall_time_s": time.perf_counter() - start}
