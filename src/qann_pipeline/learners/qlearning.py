"""Tabular Q-learning over the quantized state: the paper's first learning phase.

Xiao, Liao, Zhou, section IV. Four lookup tables Q(s, m) for the motion actions
m in {forward, left, right, rotate} (the stop action fires by rule, section I), updated by

    Q_n(s_t, m) = (1 - alpha_n) Q_{n-1}(s_t, m) + alpha_n [r_{t+1} + gamma max_m' Q(s_{t+1}, m')]   eq. (2)

with gamma = 0.9 and the shaped reward r_t = R_{t+1} - R_t of eq. (4)-(5). The greedy action is
m*(s) = argmax_m Q(s, m), eq. (3). A terminal transition (collision, goal) does not bootstrap; a
truncated one (time-out) does.

Protocol (section VI): per training world 10 random start points and 1000 episodes ("groups of
training") of at most 5000 steps. We read it as 1000 episodes per world cycling over its starts,
the worlds interleaved so that one table learns them all (docs/design.md section 2).
"""

from __future__ import annotations

import random
import time
from collections import deque
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from ..core.config import require, to_dict
from ..core.progress import progress_bar
from ..core.seeds import int_seed
from ..core.selection import BestKeeper
from ..envs.config import N_MOTION_ACTIONS, STOP, EnvConfig
from ..envs.observation import max_goal_distance
from ..envs.reward import RewardConfig
from .controllers import QTableController, greedy_action
from .qtable import QTable
from .quantize import QuantizationConfig, Quantizer

MOTION_NAMES = ("forward", "left", "right", "rotate")


@dataclass(frozen=True)
class AlphaConfig:
    schedule: Literal["visits", "constant"] = "visits"  # visits: alpha_n = 1 / (1 + n(s, m))^omega
    omega: float = 1.0  # decay exponent of the visits schedule, in (0.5, 1] for convergence
    value: float = 0.1  # the constant schedule's alpha
    min: float = 0.0  # floor of the visits schedule (> 0 keeps tracking a changing policy)

    def check(self, prefix: str) -> None:
        require(0 < self.omega <= 1, f"{prefix}.omega", f"must be in (0, 1], got {self.omega}")
        require(0 < self.value <= 1, f"{prefix}.value", f"must be in (0, 1], got {self.value}")
        require(0 <= self.min <= 1, f"{prefix}.min", f"must be in [0, 1], got {self.min}")

    def at(self, visits: int) -> float:
        """alpha_n of the update of a pair (s, m) already updated ``visits`` times."""
        if self.schedule == "constant":
            return self.value
        alpha = (1.0 + visits) ** -self.omega
        return alpha if alpha > self.min else self.min


@dataclass(frozen=True)
class EpsilonConfig:
    start: float = 1.0  # exploration rate of the first episode
    end: float = 0.05  # rate after the decay
    decay_share: float = 0.6  # share of all episodes over which it falls linearly from start to end

    def check(self, prefix: str) -> None:
        require(0 <= self.end <= self.start <= 1, prefix, f"need 0 <= end <= start <= 1, got {self.start}, {self.end}")
        require(0 < self.decay_share <= 1, f"{prefix}.decay_share", "must be in (0, 1]")

    def at(self, episode: int, total: int) -> float:
        frac = min(1.0, episode / max(1.0, self.decay_share * total))
        return self.start + (self.end - self.start) * frac


@dataclass(frozen=True)
class ConvergenceConfig:
    """When is the table converged? ``max_dq``: max |dQ| over the last ``window`` episodes below
    ``tol`` (cannot be met while new pairs still get alpha = 1). ``policy``: at each of the last
    ``stable_evals`` greedy evaluations, at most a share ``policy_tol`` of the states updated at
    least ``min_visits`` times has another greedy action (eq. 3) than at the evaluation before,
    and those evaluations' success rates lie within ``stable_tol``. (Single greedy flips never
    stop: with aliased states some near-ties flip for ever.) ``stop``: end training there (the
    paper stops Q-learning once it converges), or only record ``converged_at``."""

    rule: Literal["max_dq", "policy"] = "max_dq"
    window: int = 200  # max_dq: K episodes
    tol: float = 1e-3  # max_dq: the bound on max |dQ|
    min_visits: int = 20  # policy: the states whose greedy action is watched
    policy_tol: float = 0.02  # policy: the share of them that may change between two evaluations
    stable_evals: int = 3  # policy: this many greedy evaluations in a row ...
    stable_tol: float = 0.05  # ... whose success rates span at most this
    stop: bool = True

    def check(self, prefix: str) -> None:
        require(self.rule in ("max_dq", "policy"), f"{prefix}.rule", f"must be max_dq or policy, got {self.rule!r}")
        require(self.window >= 1, f"{prefix}.window", "must be >= 1")
        require(self.tol >= 0, f"{prefix}.tol", "must be >= 0")
        require(self.min_visits >= 1, f"{prefix}.min_visits", "must be >= 1")
        require(0 <= self.policy_tol <= 1, f"{prefix}.policy_tol", "must be in [0, 1]")
        require(self.stable_evals >= 1, f"{prefix}.stable_evals", "must be >= 1")
        require(0 <= self.stable_tol <= 1, f"{prefix}.stable_tol", "must be in [0, 1]")


@dataclass(frozen=True)
class ExportConfig:
    greedy_max_steps: int = 500  # step limit of the greedy rollouts that gather ANN samples
    max_state_repeats: int = 3  # samples one rollout may add per state id (a loop adds no more)

    def check(self, prefix: str) -> None:
        require(self.greedy_max_steps >= 1, f"{prefix}.greedy_max_steps", "must be >= 1")
        require(self.max_state_repeats >= 1, f"{prefix}.max_state_repeats", "must be >= 1")


@dataclass(frozen=True)
class QLearningConfig:
    gamma: float = 0.9  # discount, eq. (2); the paper's value
    episodes: int = 1000  # per world (or per start point, see episodes_per)
    episodes_per: Literal["world", "start"] = "world"  # the unit that gets `episodes` episodes
    order: Literal["interleaved", "sequential"] = "interleaved"  # worlds round-robin, or one after another
    max_steps: int = 5000  # per training episode (the paper)
    alpha: AlphaConfig = AlphaConfig()
    epsilon: EpsilonConfig = EpsilonConfig()
    convergence: ConvergenceConfig = ConvergenceConfig()
    eval_every: int = 250  # episodes between greedy evaluations on every validation task (training's when none)
    eval_max_steps: int = 500  # step limit of a greedy evaluation episode (a loop never ends)
    record_last: int = 300  # the last episodes whose observations are kept for the ANN's data
    init_q: float = 0.0  # initial Q value of every (s, m)
    keep: Literal["best", "last"] = "best"  # the table kept: at the best greedy evaluation, or the last
    export: ExportConfig = ExportConfig()  # how export_qtable gathers the ANN's training samples

    def check(self, prefix: str) -> None:
        require(0 <= self.gamma < 1, f"{prefix}.gamma", f"must be in [0, 1), got {self.gamma}")
        require(self.episodes >= 1, f"{prefix}.episodes", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_every >= 1, f"{prefix}.eval_every", "must be >= 1")
        require(self.eval_max_steps >= 1, f"{prefix}.eval_max_steps", "must be >= 1")
        require(self.record_last >= 0, f"{prefix}.record_last", "must be >= 0")


def bellman_update(q: list[float], q_next: list[float] | None, action: int, reward: float, gamma: float,
                   alpha: float) -> float:
    """Eq. (2) in place on the row ``q`` of Q(s, .); ``q_next`` is Q(s', .), or None for a
    terminal transition (no bootstrap). Returns the change dQ."""
    target = reward if q_next is None else reward + gamma * max(q_next)
    dq = alpha * (target - q[action])
    q[action] += dq
    return dq


def schedule(cfg: QLearningConfig, n_tasks: list[int]) -> list[tuple[int, int]]:
    """(world, task) of every episode: each world's tasks cycled; worlds round-robin or in turn."""
    per_world = []
    for w, n in enumerate(n_tasks):
        count = cfg.episodes * (n if cfg.episodes_per == "start" else 1)
        per_world.append([(w, e % n) for e in range(count)])
    if cfg.order == "sequential":
        return [x for lst in per_world for x in lst]
    out = []
    for k in range(max(len(lst) for lst in per_world)):
        out.extend(lst[k] for lst in per_world if k < len(lst))
    return out


# -- the parts of a training run, each with one job ----------------------------------------------


class GreedyEvaluator:
    """Greedy rollouts (eq. 3) of the current table on every task of ``worlds``, all at once on
    the batched rollout engine: success, collision and time-out rates. With sonar noise each
    episode draws from its own seed (``seed`` on ``stream``: the evaluation's number, world, task)."""

    def __init__(self, worlds: list, env_cfg, reward_cfg, quantizer: Quantizer, seed: int = 0,
                 stream: str = "qlearn.eval_noise"):
        from ..envs.engine import RolloutEngine

        self.jobs = [(w, t) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
        self.engine = RolloutEngine(worlds, env_cfg, reward_cfg, n_slots=len(self.jobs))
        s = env_cfg.sonar
        self.noisy = s.noise_std > 0 or s.dropout > 0
        self.quantizer = quantizer
        self.goal_radius = env_cfg.goal_radius
        self.seed, self.stream = seed, stream
        self.count = 0
        self.seconds = 0.0  # time spent evaluating

    def __call__(self, q, visits) -> dict:
        from .controllers import run_episodes

        t0 = time.perf_counter()
        # One controller for the whole evaluation: it snapshots which states were visited once.
        controller = QTableController(q, visits, self.quantizer, self.goal_radius)
        seeds = [int_seed(self.seed, self.stream, self.count, w, t) if self.noisy else None for w, t in self.jobs]
        self.count += 1
        res = run_episodes(self.engine, controller, [(w, t, sd) for (w, t), sd in zip(self.jobs, seeds)])
        n = len(res)
        self.seconds += time.perf_counter() - t0
        return {"success_rate": sum(r.success for r in res) / n, "collision_rate": sum(r.collision for r in res) / n,
                "timeout_rate": sum(r.timeout for r in res) / n}


class ConvergenceMonitor:
    """The stopping test of :class:`ConvergenceConfig`: fed each episode's max |dQ| (rule
    ``max_dq``) and, at each greedy evaluation, its success rate and the table (rule ``policy``)."""

    def __init__(self, cfg: ConvergenceConfig):
        self.cfg = cfg
        self.window: deque = deque(maxlen=cfg.window)
        self.evals: deque = deque(maxlen=cfg.stable_evals)  # (success, changed share)
        self.greedy: np.ndarray | None = None  # at the last evaluation: every state's greedy action
        self.watched: np.ndarray | None = None  # ... and which states had min_visits updates
        self.changed: list[float | None] = []  # per evaluation: the share of watched states that changed

    def add_eval(self, success: float, q, visits) -> bool:
        """After a greedy evaluation; True when the ``policy`` rule is met."""
        greedy = np.argmax(np.asarray(q), axis=1)
        watched = np.asarray(visits).sum(axis=1) >= self.cfg.min_visits
        share = None
        if self.greedy is not None:
            both = watched & self.watched
            share = float(np.mean(greedy[both] != self.greedy[both])) if both.any() else 1.0
        self.greedy, self.watched = greedy, watched
        self.changed.append(share)
        self.evals.append((success, 1.0 if share is None else share))
        if self.cfg.rule != "policy" or len(self.evals) < self.evals.maxlen:
            return False
        rates = [e[0] for e in self.evals]
        return max(e[1] for e in self.evals) <= self.cfg.policy_tol and max(rates) - min(rates) <= self.cfg.stable_tol

    def add(self, max_dq: float) -> bool:
        """After an episode; True when the ``max_dq`` rule is met."""
        if self.cfg.rule != "max_dq":
            return False
        self.window.append(max_dq)
        return len(self.window) == self.window.maxlen and max(self.window) < self.cfg.tol


class EpisodeRecorder:
    """The observations of the last ``n`` training episodes (the ANN's training data), with
    (world, task, final-of-a-success) per observation, and the greedy action of the live table
    when the observation was acted on (the label of the table it was recorded under)."""

    def __init__(self, n: int):
        self.active = n > 0
        self.episodes: deque = deque(maxlen=max(n, 1))

    def add(self, obs: list[np.ndarray], labels: list[int], world: int, task: int, success: bool) -> None:
        if self.active:
            self.episodes.append((obs, labels, world, task, success))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obs = np.array([o for ep, *_ in self.episodes for o in ep], dtype=np.float32).reshape(-1, 10)
        meta = np.array([(w, t, int(ok and i == len(ep) - 1)) for ep, _, w, t, ok in self.episodes
                         for i in range(len(ep))], dtype=np.int64).reshape(-1, 3)
        labels = np.array([lab for _, labs, *_ in self.episodes for lab in labs], dtype=np.int8)
        return obs, meta, labels


@dataclass
class EpisodeResult:
    """One training episode: its return, max |dQ|, steps and outcome; the observations acted on
    plus the final one of a success, their live greedy labels (stop for that final one); and the
    greedy flips (updates that changed the greedy action of a state already updated
    ``flip_visits`` times)."""

    ret: float
    max_dq: float
    steps: int
    success: bool
    collision: bool
    obs: list
    labels: list
    flips: int


def learning_episode(env, task: int, q: list, visits: list, state_id, rnd: random.Random, eps: float,
                     alpha: AlphaConfig, gamma: float, record: bool, obs_sum: np.ndarray | None = None,
                     obs_count: list | None = None, flip_visits: int = 1):
    """One epsilon-greedy training episode with eq. (2) after every step (its
    :class:`EpisodeResult`). ``obs_sum`` and ``obs_count`` accumulate every observation acted on
    per state."""
    obs, _ = env.reset(options={"task": task})
    s = state_id(obs.tolist())
    ret, max_dq, steps, flips = 0.0, 0.0, 0, 0
    ep_obs: list[np.ndarray] = []
    ep_labels: list[int] = []
    at = alpha.at
    while True:
        row = q[s]
        g = greedy_action(row)
        a = rnd.randrange(N_MOTION_ACTIONS) if rnd.random() < eps else g
        if record:
            ep_obs.append(obs)
            ep_labels.append(g)
        if obs_sum is not None:
            obs_sum[s] += obs
            obs_count[s] += 1
        obs, r, term, trunc, info = env.step(a)
        s2 = state_id(obs.tolist())
        vs = visits[s]
        n = vs[a]
        vs[a] = n + 1
        # eq. (2): a terminal transition does not bootstrap, a truncated one does
        dq = bellman_update(row, None if term else q[s2], a, r, gamma, at(n))
        if abs(dq) > max_dq:
            max_dq = abs(dq)
        if a == g and dq < 0 or a != g and dq > 0:  # only these can change the greedy action
            if greedy_action(row) != g and sum(vs) > flip_visits:
                flips += 1
        ret += r
        steps += 1
        s = s2
        if term or trunc:
            break
    if record and info.get("is_success"):
        ep_obs.append(obs)  # the final observation, where the stop rule holds
        ep_labels.append(STOP)
    return EpisodeResult(ret, max_dq, steps, bool(info["is_success"]), bool(info["collision"]), ep_obs, ep_labels,
                         flips)


@dataclass
class QLearningRun:
    """A training run: the kept table, the curves and what happened."""

    table: QTable
    curve: list[dict]  # one row per training episode
    greedy_curve: list[dict]  # one row per greedy evaluation
    episodes_run: int
    converged_at: int | None
    steps: int
    kept_episode: int  # the episode after which the kept table was taken
    wall_time_s: float
    eval_time_s: float  # of wall_time_s, the greedy evaluations
    kept_on_training: dict  # the kept table's greedy rates on the training tasks

    @property
    def q(self) -> np.ndarray:
        return self.table.q

    @property
    def visits(self) -> np.ndarray:
        return self.table.visits


class _Training:
    """The state of one Q-learning run and its steps: the episodes (compiled or on the env), each
    episode's bookkeeping, and the greedy evaluations that choose the kept table."""

    def __init__(self, worlds: list, env_cfg: EnvConfig, reward_cfg: RewardConfig, q_cfg: QLearningConfig,
                 quant_cfg: QuantizationConfig, validation: list | None, seed: int, compiled: bool | None):
        if not worlds or any(not w.tasks for w in worlds):
            raise ValueError("Q-learning needs training worlds with at least one task each")
        self.worlds, self.reward_cfg, self.q_cfg, self.quant_cfg, self.seed = worlds, reward_cfg, q_cfg, quant_cfg, seed
        self.train_env_cfg = replace(env_cfg, max_steps=q_cfg.max_steps)
        self.eval_env_cfg = replace(env_cfg, max_steps=q_cfg.eval_max_steps)
        self.rnd = random.Random(int_seed(seed, "qlearn.explore"))
        self.quantizer = Quantizer(quant_cfg, (env_cfg.sonar.min_range, env_cfg.sonar.max_range),
                                   max_goal_distance(worlds))
        self.q = np.full((self.quantizer.n_states, N_MOTION_ACTIONS), float(q_cfg.init_q))
        self.visits = np.zeros((self.quantizer.n_states, N_MOTION_ACTIONS), dtype=np.int64)
        self.episodes = schedule(q_cfg, [len(w.tasks) for w in worlds])
        s_cfg = self.train_env_cfg.sonar
        can_compile = s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0
        if compiled and not can_compile:
            raise ValueError("the compiled Q-learning loop needs env.sonar.model: cone and no sonar noise or dropout")
        self.compiled = can_compile if compiled is None else compiled
        self.evaluate = GreedyEvaluator(validation or worlds, self.eval_env_cfg, reward_cfg, self.quantizer, seed)
        self.keeper = BestKeeper(ties="later", rule=q_cfg.keep)
        self.convergence = ConvergenceMonitor(q_cfg.convergence)
        self.recorder = EpisodeRecorder(q_cfg.record_last)
        self.obs_sum = np.zeros((self.quantizer.n_states, 10), dtype=np.float64)
        self.obs_count = np.zeros(self.quantizer.n_states, dtype=np.int64)
        self.eps_all = [q_cfg.epsilon.at(e, len(self.episodes)) for e in range(len(self.episodes))]
        self.curve: list[dict] = []
        self.greedy_curve: list[dict] = []
        self.converged_at: int | None = None
        self.total_steps = 0

    def evaluate_and_keep(self, episode: int) -> bool:
        """A greedy evaluation after ``episode`` episodes: offered to the keeper and to the
        convergence test (True when its ``policy`` rule is met)."""
        q, visits = self.q, self.visits
        self.greedy_curve.append({"episode": episode, **self.evaluate(q, visits)})
        rate = self.greedy_curve[-1]["success_rate"]
        self.keeper.offer(episode, rate, lambda: (np.array(q, dtype=np.float64), np.array(visits, dtype=np.int64)))
        met = self.convergence.add_eval(rate, q, visits)
        self.greedy_curve[-1]["greedy_changed_share"] = self.convergence.changed[-1]
        return met

    def results(self):
        """Every episode's :class:`EpisodeResult`, in the schedule's order."""
        return self._compiled_results() if self.compiled else self._env_results()

    def _env_results(self):
        """The episodes on the gymnasium env, one step at a time (:func:`learning_episode`)."""
        from ..envs import PioneerNavEnv

        envs = [PioneerNavEnv(world=w, config=self.train_env_cfg, reward=self.reward_cfg) for w in self.worlds]
        for w, env in enumerate(envs):
            env.reset(seed=int_seed(self.seed, "qlearn.envs", w))
        q_cfg = self.q_cfg
        for episode, (w, task) in enumerate(self.episodes):
            yield learning_episode(envs[w], task, self.q, self.visits, self.quantizer.state_id, self.rnd,
                                   self.eps_all[episode], q_cfg.alpha, q_cfg.gamma, self.recorder.active, self.obs_sum,
                                   self.obs_count, q_cfg.convergence.min_visits)

    def _compiled_results(self):
        """The episodes in compiled code (:mod:`.learners.qlearning_loop`), one chunk per
        evaluation interval."""
        from .qlearning_loop import CompiledLearner

        q_cfg, episodes = self.q_cfg, self.episodes
        learner = CompiledLearner(self.worlds, self.train_env_cfg, self.reward_cfg, self.quantizer, q_cfg, self.rnd)
        sched = np.array(episodes, dtype=np.int64).reshape(-1, 2)
        eps_arr = np.array(self.eps_all, dtype=np.float64)
        e, trailing = 0, 0
        while e < len(episodes):
            end = min(len(episodes), (e // q_cfg.eval_every + 1) * q_cfg.eval_every)
            out, recs, trailing = learner.run(e, end, sched, eps_arr, self.q, self.visits, self.obs_sum,
                                              self.obs_count, trailing, self.recorder.active)
            for k in range(len(out[0])):
                yield EpisodeResult(float(out[0][k]), float(out[1][k]), int(out[2][k]), bool(out[3][k] == 1),
                                    bool(out[3][k] == 2), recs[k][0].copy(), recs[k][1].copy(), int(out[4][k]))
            e += len(out[0])

    def record(self, episode: int, res: EpisodeResult, bar) -> bool:
        """The episode's row of the curve, its recorded observations, the progress bar and the
        evaluation due after it; True when the run has converged."""
        w, task = self.episodes[episode]
        eps = self.eps_all[episode]
        self.recorder.add(res.obs, res.labels, w, task, res.success)
        self.total_steps += res.steps
        curve = self.curve
        curve.append({"episode": episode, "world": w, "task": task, "return": res.ret, "steps": res.steps,
                      "success": int(res.success), "collision": int(res.collision),
                      "max_dq": res.max_dq, "greedy_flips": res.flips, "epsilon": eps})
        if bar is not None:
            bar.update(1)
            if episode % 50 == 0:
                last = curve[-200:]
                bar.set_postfix(success=f"{sum(c['success'] for c in last) / len(last):.2f}", eps=f"{eps:.2f}",
                                refresh=False)
        met = self.convergence.add(res.max_dq)
        if (episode + 1) % self.q_cfg.eval_every == 0:
            met = self.evaluate_and_keep(episode + 1) or met
        return met

    def finish(self, wall_start: float) -> QLearningRun:
        """The last evaluation (when the last episode had none), the kept table with the
        recorded data, and its rates on the training tasks."""
        if not self.greedy_curve or self.greedy_curve[-1]["episode"] != len(self.curve):
            self.evaluate_and_keep(len(self.curve))
        kept_q, kept_visits = self.keeper.value
        recent_obs, recent_meta, recent_labels = self.recorder.arrays()
        table = QTable(np.array(kept_q, dtype=np.float64), np.array(kept_visits, dtype=np.int64), self.quant_cfg,
                       recent_obs, recent_meta, recent_labels, self.obs_sum, np.array(self.obs_count, dtype=np.int64))
        on_training = GreedyEvaluator(self.worlds, self.eval_env_cfg, self.reward_cfg, self.quantizer, self.seed,
                                      "qlearn.training_eval_noise")(kept_q, kept_visits)
        return QLearningRun(table, self.curve, self.greedy_curve, len(self.curve), self.converged_at, self.total_steps,
                            self.keeper.step, time.perf_counter() - wall_start, self.evaluate.seconds, on_training)


def train(worlds: list, env_cfg: EnvConfig, reward_cfg: RewardConfig, q_cfg: QLearningConfig,
          quant_cfg: QuantizationConfig, progress: bool = False, validation: list | None = None,
          seed: int = 0, compiled: bool | None = None) -> QLearningRun:
    """Q-learning on the training worlds' tasks; deterministic for ``seed`` (exploration and the
    envs' noise). The greedy
    evaluations that choose the kept table run on the ``validation`` worlds' tasks (the
    training worlds' when None); the kept table is also scored on the training tasks.

    The episodes run in compiled code (:mod:`.learners.qlearning_loop`, the same arithmetic)
    where the env allows it, the exact sonar cone without sensor noise; else on the gymnasium
    env one step at a time (``compiled``: force one or the other; True where the env does not
    allow it is an error)."""
    run = _Training(worlds, env_cfg, reward_cfg, q_cfg, quant_cfg, validation, seed, compiled)
    bar = progress_bar(progress, total=len(run.episodes), desc=f"qlearn [{quant_cfg.name}]", unit="ep")
    start = time.perf_counter()
    for episode, res in enumerate(run.results()):
        met = run.record(episode, res, bar)
        if met and run.converged_at is None:
            run.converged_at = episode + 1
            if q_cfg.convergence.stop:
                break
    if bar is not None:
        bar.close()
    return run.finish(start)


def summary(run: QLearningRun) -> dict:
    """The run's figures (no wall times: those are in :func:`timings`)."""
    n_states = run.q.shape[0]
    visited = int(np.count_nonzero(run.visits.sum(axis=1)))
    last = run.greedy_curve[-1]
    kept = next(g for g in run.greedy_curve if g["episode"] == run.kept_episode)
    return {
        "quantization": run.table.quantization.name,
        "n_states": n_states,
        "episodes_run": run.episodes_run,
        "converged_at": run.converged_at,
        "steps": run.steps,
        "states_visited": visited,
        "states_visited_share": visited / n_states,
        "kept_episode": run.kept_episode,
        # the kept table, greedy, on the tasks it was selected on (validation, or training if none)
        "greedy_success_rate": kept["success_rate"],
        "greedy_collision_rate": kept["collision_rate"],
        "greedy_timeout_rate": kept["timeout_rate"],
        # the kept table on the training tasks
        "train_greedy_success_rate": run.kept_on_training["success_rate"],
        "train_greedy_collision_rate": run.kept_on_training["collision_rate"],
        # the table after the last episode (on the selection tasks)
        "last_greedy_success_rate": last["success_rate"],
        "last_greedy_collision_rate": last["collision_rate"],
        "last_greedy_timeout_rate": last["timeout_rate"],
        "quantization_config": to_dict(run.table.quantization),
    }


def timings(run: QLearningRun) -> dict:
    return {"wall_time_s": run.wall_time_s, "eval_time_s": run.eval_time_s,
            "learning_steps_per_s": run.steps / max(run.wall_time_s - run.eval_time_s, 1e-9)}
