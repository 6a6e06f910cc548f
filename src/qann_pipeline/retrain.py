"""Reward-driven retraining of the Q-ANN (Xiao, Liao, Zhou, section V.B, Fig. 3).

The supervised network drives the robot in the training worlds; after each action m_c with
signal z_t, the winning output row is strengthened when z_t > 0 and weakened when z_t < 0:

    W_c <- W_c + sign(z_t) lr (h - W_c)             (the Kohonen rule of eq. (7), signed by z_t)

with ``lr`` far below the supervised rate ("the weights will have a micro-regulating only in this
phase"). ``signal`` chooses z_t:

- ``R``: the paper's words, "if the signal R_t is positive": eq. (4) at the state the action led
  to, R_{t+1} = -sum w_i d_roi + w_8 d_rg + w_9 |theta_rg| (sonars clipped to their range);
- ``r``: the shaped reward r_t of eq. (5) the Q-learning used (with the terminal and time terms);
- ``td`` (beyond the paper): the temporal-difference error of the Q-table as critic,
  delta_t = r_t + gamma max_m Q(s_{t+1}, m) - Q(s_t, m_c) (no bootstrap at an episode's end).

With ``hidden: reward_gradient`` the hidden weights also take the eq. (6) gradient step towards
the chosen action, scaled by z_t (away from it when z_t < 0):

    W_ij <- W_ij - lr_hidden z_t dE_c/dW_ij,  E_c = sum_m (y_m - [m = c])^2 / 2,  y_m = exp(-beta d_m)

``hidden: frozen`` (the default) leaves W_ij as trained. ``epsilon`` > 0 explores while
retraining: that share of the actions is drawn at random (seeded), and the update then applies to
the row of the action taken.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .config import require
from .controllers import ANNController, run_episode
from .envs.config import N_MOTION_ACTIONS
from .progress import progress_bar
from .reward import potential
from .worlds import task_cycle

SIGNALS = ("r", "R", "td")


@dataclass(frozen=True)
class RetrainConfig:
    episodes: int = 500  # retraining episodes, cycling over all training tasks (worlds interleaved)
    lr: float = 0.001  # the reward-signed Kohonen rate: a tenth of the supervised eq. (7) rate
    hidden: Literal["frozen", "reward_gradient"] = "frozen"  # whether W_ij moves too
    lr_hidden: float = 0.001  # W_ij's rate for hidden = reward_gradient
    signal: Literal["r", "R", "td"] = "r"  # what signs the update (module docstring)
    epsilon: float = 0.1  # share of random actions while retraining (chosen by the study, conf/retrain)
    max_steps: int = 500  # per retraining and evaluation episode
    eval_every: int = 100  # episodes between greedy evaluations on the validation tasks
    ann_only_evals: int = 10  # validation evaluations along the ANN-only arm's step budget

    def check(self, prefix: str) -> None:
        require(self.episodes >= 0, f"{prefix}.episodes", "must be >= 0")
        require(0 < self.lr <= 1, f"{prefix}.lr", f"must be in (0, 1], got {self.lr}")
        require(self.lr_hidden > 0, f"{prefix}.lr_hidden", "must be > 0")
        require(self.signal in SIGNALS, f"{prefix}.signal", f"must be one of {', '.join(SIGNALS)}, got {self.signal!r}")
        require(0 <= self.epsilon <= 1, f"{prefix}.epsilon", f"must be in [0, 1], got {self.epsilon}")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_every >= 1, f"{prefix}.eval_every", "must be >= 1")
        require(self.ann_only_evals >= 1, f"{prefix}.ann_only_evals", "must be >= 1")


class TableCritic:
    """The ``td`` signal: the Q-table's temporal-difference error of a transition."""

    def __init__(self, q: np.ndarray, quantizer, gamma: float):
        self.q = np.asarray(q, dtype=np.float64)
        self.quantizer = quantizer
        self.gamma = gamma

    def __call__(self, obs, action: int, reward: float, next_obs, done: bool) -> float:
        s = self.quantizer.state_id(list(obs))
        target = reward
        if not done:
            target += self.gamma * float(self.q[self.quantizer.state_id(np.asarray(next_obs).tolist())].max())
        return target - float(self.q[s, action])


def signal_function(cfg: RetrainConfig, reward_cfg, sonar_range: tuple[float, float], critic=None):
    """z_t of (obs, action, r_t, next_obs, done) for ``cfg.signal``."""
    if cfg.signal == "r":
        return lambda obs, action, reward, next_obs, done: reward
    if cfg.signal == "R":
        lo, hi = sonar_range
        w = tuple(reward_cfg.w)

        def level(obs, action, reward, next_obs, done):
            o = np.asarray(next_obs, dtype=np.float64)
            return potential(w, np.clip(o[:8], lo, hi).tolist(), float(o[8]), float(o[9]))

        return level
    if critic is None:
        raise ValueError("retrain.signal td needs the Q-table as critic")
    return critic


class RetrainingController(ANNController):
    """An ANN controller that applies the signed update after every step."""

    name = "q_ann_retraining"

    def __init__(self, model, goal_radius: float, cfg: RetrainConfig, signal=None, seed: int = 0):
        super().__init__(model, goal_radius)
        self.cfg = cfg
        self.signal = signal or (lambda obs, action, reward, next_obs, done: reward)
        self.rnd = random.Random(seed)
        self.updates = 0

    def motion_action(self, obs) -> int:
        a = super().motion_action(obs)
        if self.cfg.epsilon > 0 and self.rnd.random() < self.cfg.epsilon:
            return self.rnd.randrange(N_MOTION_ACTIONS)
        return a

    def observe(self, obs, action: int, reward: float, next_obs, done: bool) -> None:
        if action >= N_MOTION_ACTIONS or self.last_h is None:
            return
        z = self.signal(obs, action, reward, next_obs, done)
        if z == 0.0:
            return
        from .learners.ann_forward import hidden_gradient_step, kohonen_signed

        h = self.last_h
        sign = 1.0 if z > 0 else -1.0
        if self.cfg.hidden == "reward_gradient":
            # dE_c/dW_ij for E_c = sum_m (y_m - t_m)^2 / 2, y_m = exp(-beta ||h - W_m||^2), rows fixed
            hidden_gradient_step(self.w, self.b, self.rows, self.inputs(obs), h, action, float(z), self.score_scale,
                                 self.cfg.lr_hidden)
        kohonen_signed(self.rows, action, h, sign, self.cfg.lr)  # eq. (7), signed
        self.updates += 1


class TaskEvaluator:
    """The greedy network on every task of ``worlds``, all at once on the batched rollout engine.
    With sonar noise each episode draws from its own seed (``seed``, the evaluation's number,
    world, task)."""

    def __init__(self, worlds, env_cfg, reward_cfg, seed: int):
        from .envs.engine import RolloutEngine

        self.jobs = [(w, t) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
        self.engine = RolloutEngine(worlds, env_cfg, reward_cfg, n_slots=len(self.jobs))
        s = env_cfg.sonar
        self.noisy = s.noise_std > 0 or s.dropout > 0
        self.seed = seed
        self.count = 0

    def __call__(self, controller) -> dict:
        from .controllers import run_episodes

        seeds = [int(np.random.SeedSequence([self.seed, 11, self.count, w, t]).generate_state(1)[0]) if self.noisy
                 else None for w, t in self.jobs]
        self.count += 1
        res = run_episodes(self.engine, controller, [(w, t, sd) for (w, t), sd in zip(self.jobs, seeds)])
        ok = [r for r in res if r.success]
        return {
            "success_rate": len(ok) / len(res),
            "collision_rate": sum(r.collision for r in res) / len(res),
            "timeout_rate": sum(r.timeout for r in res) / len(res),
            "mean_path_length": float(np.mean([r.path_length for r in ok])) if ok else None,
            "episodes": len(res),
        }


def _envs(worlds, env_cfg, reward_cfg, seed: int) -> list:
    from .envs import PioneerNavEnv

    envs = [PioneerNavEnv(world=w, config=env_cfg, reward=reward_cfg) for w in worlds]
    for k, env in enumerate(envs):
        env.reset(seed=seed * 1000 + k)
    return envs


def reward_learning(model, worlds, env_cfg, reward_cfg, cfg: RetrainConfig, validation=None, episodes: int | None = None,
                    step_budget: int | None = None, n_evals: int = 10, seed: int = 0, progress: bool = False,
                    desc: str = "retrain_ann", critic=None, compiled: bool | None = None) -> dict:
    """The reward-driven rule on ``model`` (in place), episodes cycling over the training tasks:
    ``episodes`` of them (an evaluation every ``cfg.eval_every``), or as many as fit in
    ``step_budget`` env steps (``n_evals`` evaluations evenly spaced in steps). Each evaluation
    runs the greedy network on the ``validation`` worlds' tasks (the training worlds' when None);
    the model ends with the weights of the best evaluation (ties: the later), the starting ones
    included. ``critic``: the :class:`TableCritic` of ``signal: td``. The episodes run in compiled
    code (:mod:`.learners.retrain_loop`, the same arithmetic) where the env allows it, the exact
    sonar cone without sensor noise, else on the gymnasium env (``compiled`` forces one)."""
    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    evaluate_tasks = TaskEvaluator(validation or worlds, ecfg, reward_cfg, seed)
    cycle = task_cycle(worlds)
    signal = signal_function(cfg, reward_cfg, (env_cfg.sonar.min_range, env_cfg.sonar.max_range), critic)
    learner = RetrainingController(model, env_cfg.goal_radius, cfg, signal, seed=seed)
    start = time.perf_counter()

    def evaluate(episode: int, steps: int) -> dict:
        learner.to_model(model)
        return {"episode": episode, "steps": steps, **evaluate_tasks(ANNController(model, env_cfg.goal_radius))}

    evals = [evaluate(0, 0)]
    kept = (evals[0]["success_rate"], 0, {k: v.clone() for k, v in model.state_dict().items()})
    curve: list[dict] = []
    bar = progress_bar(progress, total=episodes if episodes is not None else step_budget, desc=desc,
                       unit="ep" if episodes is not None else "step")
    steps, episode, next_eval = 0, 0, 1
    s_cfg = ecfg.sonar
    if compiled is None:
        compiled = s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0
    elif compiled and not (s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0):
        raise ValueError("the compiled retraining loop needs env.sonar.model: cone and no sonar noise or dropout")
    fast = envs = None
    if not compiled:
        envs = _envs(worlds, ecfg, reward_cfg, seed)
    else:
        from .learners.retrain_loop import CompiledRetraining

        fast = CompiledRetraining(learner, worlds, ecfg, reward_cfg, cfg, critic if cfg.signal == "td" else None)
    while (episodes is not None and episode < episodes) or (episodes is None and steps < step_budget):
        if fast is None:
            w, t = cycle[episode % len(cycle)]
            r = run_episode(envs[w], learner, t)
            ran = [(r.reward, r.steps, r.success, r.collision, r.path_length, w, t)]
        else:
            out, _ = fast.run(cycle, episodes, cfg.eval_every, step_budget, n_evals)
            ran = [(float(ret), int(n), int(o) == 1, int(o) == 2, float(pl), int(wt[0]), int(wt[1]))
                   for ret, n, o, pl, wt in zip(*out)]
        due = False
        for ret, n, success, collision, path_length, w, t in ran:
            episode += 1
            steps += n
            curve.append({"episode": episode, "steps": steps, "world": w, "task": t, "return": ret,
                          "episode_steps": n, "success": int(success), "collision": int(collision),
                          "path_length": path_length})
            if bar is not None:
                bar.update(1 if episodes is not None else n)
            if episodes is not None:
                due = episode % cfg.eval_every == 0 or episode == episodes
            else:
                due = steps >= next_eval * step_budget / n_evals
                while steps >= next_eval * step_budget / n_evals:
                    next_eval += 1
        if due:
            evals.append(evaluate(episode, steps))
            if evals[-1]["success_rate"] >= kept[0]:
                kept = (evals[-1]["success_rate"], episode, {k: v.clone() for k, v in model.state_dict().items()})
    if bar is not None:
        bar.close()
    model.load_state_dict(kept[2])
    after = next(e for e in evals if e["episode"] == kept[1])
    return {"before": {k: v for k, v in evals[0].items() if k not in ("episode", "steps")},
            "after": {k: v for k, v in after.items() if k not in ("episode", "steps")},
            "kept_episode": kept[1], "curve": curve, "evals": evals, "updates": learner.updates,
            "episodes": episode, "steps": steps, "wall_time_s": time.perf_counter() - start}


def retrain(model, worlds, env_cfg, reward_cfg, cfg: RetrainConfig, progress: bool = False, validation=None,
            seed: int = 0, critic=None) -> dict:
    """Retrain ``model`` in place for ``cfg.episodes`` episodes; returns the figures before and
    of the kept weights (best on ``validation``), and the curves."""
    return reward_learning(model, worlds, env_cfg, reward_cfg, cfg, validation=validation, episodes=cfg.episodes,
                           seed=seed, progress=progress, critic=critic)


def random_qann(n_hidden: int, input_low, input_high, score_scale: float, seed: int, input_scaling: str = "minmax"):
    """The ANN-only arm's start: the Q-ANN's architecture from random weights (torch's default
    initialisation of W_ij and b; each output row W_m uniform in the hidden layer's range (0, 1)^n),
    with the input map ``input_scaling`` (minmax or log_sonar: standard needs data)."""
    import torch

    from .ann import QANN, input_map

    torch.manual_seed(seed)
    low, high, log_mask, clip = input_map(input_scaling, input_low, input_high)
    model = QANN(n_hidden, low, high, score_scale, input_log=log_mask, input_clip=clip)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        model.prototypes.copy_(torch.rand(model.prototypes.shape, generator=gen))
    return model


def ann_only(worlds, env_cfg, reward_cfg, cfg: RetrainConfig, n_hidden: int, input_low, input_high,
             score_scale: float, step_budget: int, seed: int = 0, validation=None, progress: bool = False,
             input_scaling: str = "minmax"):
    """DESIGN.md section 2, "ANN only": the same 10-n-5 network from random weights, trained by
    the retraining rule alone for ``step_budget`` env steps (that seed's Q-learning plus
    retraining steps). Returns the model (the weights of its best validation evaluation) and the
    figures of :func:`reward_learning`."""
    model = random_qann(n_hidden, input_low, input_high, score_scale, seed, input_scaling)
    res = reward_learning(model, worlds, env_cfg, reward_cfg, cfg, validation=validation, step_budget=step_budget,
                          n_evals=cfg.ann_only_evals, seed=seed, progress=progress, desc="ann_only")
    return model, res
