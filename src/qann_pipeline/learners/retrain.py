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

from ..core.config import require
from ..core.progress import progress_bar
from ..core.seeds import int_seed
from ..core.selection import BestKeeper
from ..envs.config import N_MOTION_ACTIONS
from ..envs.reward import potential
from ..worlds import task_cycle
from .controllers import ANNController, run_episode

SIGNALS = ("r", "R", "td")
ANN_ONLY_STARTS = ("uniform", "spread")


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
    # The ANN-only arm (its own rule whatever ``hidden`` says: both layers adapt, conf/retrain):
    ann_only_lr: float = 0.00003  # its output rows' reward-signed eq. (7) rate
    ann_only_lr_hidden: float = 0.001  # its W_ij's r_t-scaled eq. (6) rate (hidden: reward_gradient always)
    ann_only_start: Literal["uniform", "spread"] = "spread"  # its output rows' random start (random_qann)
    ann_only_bootstrap: int = 2000  # resamples of the ANN-only status's interval (validation worlds, tasks)

    def check(self, prefix: str) -> None:
        require(self.episodes >= 0, f"{prefix}.episodes", "must be >= 0")
        require(0 < self.lr <= 1, f"{prefix}.lr", f"must be in (0, 1], got {self.lr}")
        require(self.lr_hidden > 0, f"{prefix}.lr_hidden", "must be > 0")
        require(self.signal in SIGNALS, f"{prefix}.signal", f"must be one of {', '.join(SIGNALS)}, got {self.signal!r}")
        require(0 <= self.epsilon <= 1, f"{prefix}.epsilon", f"must be in [0, 1], got {self.epsilon}")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_every >= 1, f"{prefix}.eval_every", "must be >= 1")
        require(self.ann_only_evals >= 1, f"{prefix}.ann_only_evals", "must be >= 1")
        require(0 < self.ann_only_lr <= 1, f"{prefix}.ann_only_lr", f"must be in (0, 1], got {self.ann_only_lr}")
        require(self.ann_only_lr_hidden > 0, f"{prefix}.ann_only_lr_hidden", "must be > 0")
        require(self.ann_only_start in ANN_ONLY_STARTS, f"{prefix}.ann_only_start",
                f"must be one of {', '.join(ANN_ONLY_STARTS)}, got {self.ann_only_start!r}")
        require(self.ann_only_bootstrap >= 100, f"{prefix}.ann_only_bootstrap", "must be >= 100")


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
        self.rnd = random.Random(int_seed(seed, "retrain.explore"))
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
        from .ann_forward import hidden_gradient_step, kohonen_signed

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
        from ..envs.engine import RolloutEngine

        self.jobs = [(w, t) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
        self.engine = RolloutEngine(worlds, env_cfg, reward_cfg, n_slots=len(self.jobs))
        s = env_cfg.sonar
        self.noisy = s.noise_std > 0 or s.dropout > 0
        self.seed = seed
        self.count = 0

    def __call__(self, controller) -> dict:
        from .controllers import run_episodes

        seeds = [int_seed(self.seed, "retrain.eval_noise", self.count, w, t) if self.noisy else None
                 for w, t in self.jobs]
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
    from ..envs import PioneerNavEnv

    envs = [PioneerNavEnv(world=w, config=env_cfg, reward=reward_cfg) for w in worlds]
    for k, env in enumerate(envs):
        env.reset(seed=int_seed(seed, "retrain.envs", k))
    return envs


@dataclass
class RetrainRun:
    """What :func:`reward_learning` did: the validation figures before it and of the kept
    weights, the kept evaluation's episode, the per-episode curve and the evaluations, the rule's
    updates, episodes, env steps and wall time; ``non_finite_evaluations`` counts the evaluations
    whose weights were no longer finite (never kept)."""

    before: dict
    after: dict
    kept_episode: int
    curve: list[dict]
    evals: list[dict]
    updates: int
    episodes: int
    steps: int
    wall_time_s: float
    non_finite_evaluations: int = 0


class _Episodes:
    """Where the retraining episodes run: in compiled code (:mod:`.learners.retrain_loop`, the
    same arithmetic) where the env allows it, the exact sonar cone without sensor noise, else on
    the gymnasium env (``compiled`` forces one)."""

    def __init__(self, learner, worlds, ecfg, reward_cfg, cfg: RetrainConfig, critic, seed: int,
                 compiled: bool | None):
        s_cfg = ecfg.sonar
        if compiled is None:
            compiled = s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0
        elif compiled and not (s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0):
            raise ValueError("the compiled retraining loop needs env.sonar.model: cone and no sonar noise or dropout")
        self.learner, self.fast, self.envs = learner, None, None
        if not compiled:
            self.envs = _envs(worlds, ecfg, reward_cfg, seed)
        else:
            from .retrain_loop import CompiledRetraining

            self.fast = CompiledRetraining(learner, worlds, ecfg, reward_cfg, cfg, critic if cfg.signal == "td" else None)

    def run(self, episode: int, cycle, episodes, eval_every: int, step_budget, n_evals) -> list[tuple]:
        """The next episodes, up to the next evaluation (one on the env): (return, steps,
        success, collision, path length, world, task) each."""
        if self.fast is None:
            w, t = cycle[episode % len(cycle)]
            r = run_episode(self.envs[w], self.learner, t)
            return [(r.reward, r.steps, r.success, r.collision, r.path_length, w, t)]
        out, _ = self.fast.run(cycle, episodes, eval_every, step_budget, n_evals)
        return [(float(ret), int(n), int(o) == 1, int(o) == 2, float(pl), int(wt[0]), int(wt[1]))
                for ret, n, o, pl, wt in zip(*out)]


def _state(model) -> dict:
    """A copy of the model's weights."""
    return {k: v.clone() for k, v in model.state_dict().items()}


def reward_learning(model, worlds, env_cfg, reward_cfg, cfg: RetrainConfig, validation=None, episodes: int | None = None,
                    step_budget: int | None = None, n_evals: int = 10, seed: int = 0, progress: bool = False,
                    desc: str = "retrain_ann", critic=None, compiled: bool | None = None) -> RetrainRun:
    """The reward-driven rule on ``model`` (in place), episodes cycling over the training tasks:
    ``episodes`` of them (an evaluation every ``cfg.eval_every``), or as many as fit in
    ``step_budget`` env steps (``n_evals`` evaluations evenly spaced in steps). Each evaluation
    runs the greedy network on the ``validation`` worlds' tasks (the training worlds' when None);
    the model ends with the weights of the best evaluation (ties: the later), the starting ones
    included. ``critic``: the :class:`TableCritic` of ``signal: td``. The episodes run where
    :class:`_Episodes` says (``compiled`` forces compiled code or the env)."""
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
    kept = BestKeeper(ties="later", score=evals[0]["success_rate"], step=0, value=_state(model))
    curve: list[dict] = []
    bar = progress_bar(progress, total=episodes if episodes is not None else step_budget, desc=desc,
                       unit="ep" if episodes is not None else "step")
    steps, episode, next_eval, diverged = 0, 0, 1, 0
    source = _Episodes(learner, worlds, ecfg, reward_cfg, cfg, critic, seed, compiled)
    while (episodes is not None and episode < episodes) or (episodes is None and steps < step_budget):
        due = False
        for ret, n, success, collision, path_length, w, t in source.run(episode, cycle, episodes, cfg.eval_every,
                                                                        step_budget, n_evals):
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
            # a signed rule can diverge (a row pushed away at every step grows without bound): weights
            # that are no longer finite are never kept (the evaluation records it)
            finite = all(bool(v.isfinite().all()) for v in model.state_dict().values())
            diverged += not finite
            if finite:
                kept.offer(episode, evals[-1]["success_rate"], lambda: _state(model))
    if bar is not None:
        bar.close()
    model.load_state_dict(kept.value)
    after = next(e for e in evals if e["episode"] == kept.step)
    return RetrainRun({k: v for k, v in evals[0].items() if k not in ("episode", "steps")},
                      {k: v for k, v in after.items() if k not in ("episode", "steps")}, kept.step, curve, evals,
                      learner.updates, episode, steps, time.perf_counter() - start, diverged)


def retrain(model, worlds, env_cfg, reward_cfg, cfg: RetrainConfig, progress: bool = False, validation=None,
            seed: int = 0, critic=None) -> RetrainRun:
    """Retrain ``model`` in place for ``cfg.episodes`` episodes; returns the figures before and
    of the kept weights (best on ``validation``), and the curves."""
    return reward_learning(model, worlds, env_cfg, reward_cfg, cfg, validation=validation, episodes=cfg.episodes,
                           seed=seed, progress=progress, critic=critic)


def random_qann(n_hidden: int, input_low, input_high, score_scale: float, seed: int, input_scaling: str = "minmax",
                start: str = "uniform"):
    """The ANN-only arm's start: the Q-ANN's architecture from random weights (torch's default
    initialisation of W_ij and b), with the input map ``input_scaling`` (minmax or log_sonar:
    standard needs data). The output rows W_m, for ``start``:

    - ``uniform``: each uniform in the hidden layer's range (0, 1)^n. With torch's small W_ij the
      hidden activations of every input lie within a few hundredths of one point, so the row
      nearest to that point wins everywhere: a constant policy from the first step;
    - ``spread``: each at the hidden activation h(x) of an input x drawn uniformly from the
      network's input box [0, 1]^10 (seeded): the rows lie among the activations, and each motion
      action wins somewhere (around its own x at least; 15-39 % of the box each, seed 0)."""
    import torch

    from .ann import QANN, input_map

    if start not in ANN_ONLY_STARTS:
        raise ValueError(f"unknown ANN-only start {start!r}: one of {', '.join(ANN_ONLY_STARTS)}")
    torch.manual_seed(int_seed(seed, "ann_only.init", 0))  # W_ij and b
    low, high, log_mask, clip = input_map(input_scaling, input_low, input_high)
    model = QANN(n_hidden, low, high, score_scale, input_log=log_mask, input_clip=clip)
    gen = torch.Generator().manual_seed(int_seed(seed, "ann_only.init", 1))  # the rows
    with torch.no_grad():
        if start == "uniform":
            model.prototypes.copy_(torch.rand(model.prototypes.shape, generator=gen))
        else:
            x = torch.rand((model.prototypes.shape[0], model.hidden.in_features), generator=gen, dtype=torch.float32)
            model.prototypes.copy_(torch.sigmoid(model.hidden(x)))
    return model


def ann_only_config(cfg: RetrainConfig) -> RetrainConfig:
    """The rule the ANN-only arm trains by, from ``cfg`` (the Q-ANN's retraining section): both
    layers adapt (``hidden: reward_gradient``, whatever the Q-ANN's retraining uses) at the arm's
    own rates ``ann_only_lr`` and ``ann_only_lr_hidden``; the same signal (``td``, which needs the
    Q-table as critic, falls back to r_t: this arm has no table), exploration ``epsilon``,
    episode length and evaluation count."""
    return replace(cfg, hidden="reward_gradient", lr=cfg.ann_only_lr, lr_hidden=cfg.ann_only_lr_hidden,
                   signal="r" if cfg.signal == "td" else cfg.signal)


def ann_only(worlds, env_cfg, reward_cfg, cfg: RetrainConfig, n_hidden: int, input_low, input_high,
             score_scale: float, step_budget: int, seed: int = 0, validation=None, progress: bool = False,
             input_scaling: str = "minmax"):
    """docs/design.md section 2, "ANN only": the same 10-n-5 network from random weights
    (:func:`random_qann`, ``cfg.ann_only_start``), trained by reward alone for ``step_budget``
    env steps (that seed's Q-learning plus retraining steps), both layers adapting
    (:func:`ann_only_config` of ``cfg``). Returns the model (the weights of its best validation
    evaluation) and the :class:`RetrainRun` of :func:`reward_learning`."""
    arm = ann_only_config(cfg)
    model = random_qann(n_hidden, input_low, input_high, score_scale, seed, input_scaling, arm.ann_only_start)
    res = reward_learning(model, worlds, env_cfg, reward_cfg, arm, validation=validation, step_budget=step_budget,
                          n_evals=arm.ann_only_evals, seed=seed, progress=progress, desc="ann_only")
    return model, res


# -- the ANN-only arm's status: did it learn anything a no-learning policy does not do? ---------------

REFERENCES = ("constant_forward", "constant_left", "constant_right", "constant_rotate", "random")


class _Counting:
    """A controller's batch form that also counts the actions it returns (stop included)."""

    def __init__(self, controller):
        self.c = controller
        self.goal_radius = controller.goal_radius
        self.counts = np.zeros(N_MOTION_ACTIONS + 1, dtype=np.int64)

    def batch(self, n_slots: int):
        from .controllers import BatchPolicy

        inner = self.c.batch(n_slots)
        if inner is None:
            raise ValueError(f"{type(self.c).__name__} has no batch form")
        counts = self.counts

        class Counted(BatchPolicy):
            def reset(self, slot):
                inner.reset(slot)

            def actions(self, obs, slots, goal_radius):
                a = inner.actions(obs, slots, goal_radius)
                np.add.at(counts, a, 1)
                return a

            def observe(self, slots, obs, actions, rewards, next_obs, dones):
                inner.observe(slots, obs, actions, rewards, next_obs, dones)

        return Counted()


class StatusTasks:
    """Every task of ``worlds`` (the validation worlds), run at once on the rollout engine with
    ``cfg.max_steps`` per episode (as the retraining's evaluations): per task, whether a
    controller reached the goal. With sonar noise each episode draws from its own seed (the
    training seed, world, task), the same for every controller of one seed."""

    def __init__(self, worlds, env_cfg, reward_cfg, cfg: RetrainConfig):
        from ..envs.engine import RolloutEngine

        self.env_cfg = replace(env_cfg, max_steps=cfg.max_steps)
        self.jobs = [(w, t) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
        self.world_of = np.array([w for w, _ in self.jobs], dtype=np.int64)
        self.engine = RolloutEngine(worlds, self.env_cfg, reward_cfg, n_slots=len(self.jobs))
        s = self.env_cfg.sonar
        self.noisy = s.noise_std > 0 or s.dropout > 0
        self._constants: list[np.ndarray] | None = None  # without noise they do not depend on the seed

    def run(self, controller, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """(success per task (n_tasks,) 0/1, counts of each action over all steps (5,))."""
        from .controllers import run_episodes

        seeds = [int_seed(seed, "references.eval_noise", w, t) if self.noisy else None
                 for w, t in self.jobs]
        counted = _Counting(controller)
        res = run_episodes(self.engine, counted, [(w, t, sd) for (w, t), sd in zip(self.jobs, seeds)])
        return np.array([float(r.success) for r in res]), counted.counts

    def references(self, seed: int) -> dict[str, np.ndarray]:
        """Per task, the success of each no-learning reference (:data:`REFERENCES`): each motion
        action held for every step, and uniform random actions (seeded by ``seed``)."""
        from .controllers import ConstantController, RandomController

        g = self.env_cfg.goal_radius
        if self.noisy or self._constants is None:
            self._constants = [self.run(ConstantController(g, a), seed)[0] for a in range(N_MOTION_ACTIONS)]
        return dict(zip(REFERENCES, [*self._constants, self.run(RandomController(g, seed=seed), seed)[0]]))


def _resampled_means(rows: np.ndarray, world_of: np.ndarray, n_boot: int, rng: np.random.Generator,
                     chunk: int = 256) -> np.ndarray:
    """Two-level resamples of the tasks: the worlds with replacement, then each drawn world's
    tasks with replacement; per resample, the mean of each row of ``rows`` (n_rows, n_tasks) over
    the drawn tasks. Returns (n_boot, n_rows)."""
    worlds = np.unique(world_of)
    members = [np.flatnonzero(world_of == w) for w in worlds]
    counts = np.array([len(m) for m in members])
    table = np.zeros((len(worlds), counts.max()), dtype=np.int64)
    for k, m in enumerate(members):
        table[k, :len(m)] = m
    out = np.empty((n_boot, rows.shape[0]))
    for start in range(0, n_boot, chunk):
        b = min(chunk, n_boot - start)
        drawn = rng.integers(len(worlds), size=(b, len(worlds)))
        c = counts[drawn][..., None]  # (b, n_worlds, 1)
        pick = np.minimum((rng.random((b, len(worlds), counts.max())) * c).astype(np.int64), c - 1)
        idx = table[drawn[..., None], pick]  # (b, n_worlds, max tasks)
        mask = np.arange(counts.max()) < c  # each drawn world contributes its own number of tasks
        vals = rows[:, idx]  # (n_rows, b, n_worlds, max tasks)
        out[start:start + b] = ((vals * mask).sum(axis=(2, 3)) / mask.sum(axis=(1, 2))).T
    return out


def status_test(learner: np.ndarray, references: dict[str, np.ndarray], world_of, n_boot: int = 2000,
                seed=0) -> dict:
    """Is ``learner``'s success above every reference's on the same tasks? ``learner`` and each
    reference: per task success, (n_tasks,) or (n_seeds, n_tasks) (then averaged over seeds per
    task: the pooled test); ``world_of``: each task's world. The margin: the learner's success
    minus the best reference's; its 95 % percentile interval from ``n_boot`` two-level
    resamples (worlds, then tasks within; the best reference taken afresh in each resample) of
    a generator seeded by ``seed`` (an int, a sequence of ints or a SeedSequence: the pipeline's
    stream ``bootstrap.ann_only_status``). ``learned`` when the interval
    lies wholly above 0, else ``degenerate``."""
    world_of = np.asarray(world_of)
    names = list(references)
    rows = np.array([np.atleast_2d(np.asarray(learner, dtype=np.float64)).mean(axis=0)] +
                    [np.atleast_2d(np.asarray(references[n], dtype=np.float64)).mean(axis=0) for n in names])
    if rows.shape[1] != len(world_of):
        raise ValueError(f"{rows.shape[1]} tasks of success against {len(world_of)} world labels")
    means = rows.mean(axis=1)
    best = int(np.argmax(means[1:]))  # ties: the first in order
    m = _resampled_means(rows, world_of, n_boot, np.random.default_rng(seed))
    stats = m[:, 0] - m[:, 1:].max(axis=1)
    lo, hi = np.percentile(stats, [2.5, 97.5])
    value = float(means[0] - means[1:].max())
    return {"status": "learned" if lo > 0 else "degenerate",
            "validation_success": float(means[0]),
            "best_reference": {"name": names[best], "success_rate": float(means[1 + best])},
            "references": {n: float(v) for n, v in zip(names, means[1:])},
            "margin": {"value": round(value, 9), "ci95": [round(float(lo), 9), round(float(hi), 9)],
                       "bootstrap_samples": int(n_boot)}}


def action_share(counts) -> dict[str, float]:
    """Each motion action's share of the motion steps (``counts``: per action, stop last)."""
    from ..envs.config import ACTION_NAMES

    c = np.asarray(counts, dtype=np.float64)[:N_MOTION_ACTIONS]
    total = c.sum()
    return {ACTION_NAMES[k]: (float(c[k] / total) if total else 0.0) for k in range(N_MOTION_ACTIONS)}
