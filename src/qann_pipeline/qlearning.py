"""Tabular Q-learning over the quantized state: the paper's first learning phase.

Xiao, Liao, Zhou, section IV. Four lookup tables Q(s, m) for the motion actions
m in {forward, left, right, rotate} (the stop action fires by rule, section I), updated by

    Q_n(s_t, m) = (1 - alpha_n) Q_{n-1}(s_t, m) + alpha_n [r_{t+1} + gamma max_m' Q(s_{t+1}, m')]   eq. (2)

with gamma = 0.9 and the shaped reward r_t = R_{t+1} - R_t of eq. (4)-(5). The greedy action is
m*(s) = argmax_m Q(s, m), eq. (3). A terminal transition (collision, goal) does not bootstrap; a
truncated one (time-out) does.

Protocol (section VI): per training world 10 random start points and 1000 episodes ("groups of
training") of at most 5000 steps. We read it as 1000 episodes per world cycling over its starts,
the worlds interleaved so that one table learns them all (DESIGN.md section 2).
"""

from __future__ import annotations

import math
import random
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .config import from_mapping, require, to_dict
from .controllers import EpisodeResult, QTableController, greedy_action, run_episode
from .envs.config import N_MOTION_ACTIONS, EnvConfig
from .io import atomic_save_npz
from .quantize import QuantizationConfig, Quantizer, quantization_config
from .reward import RewardConfig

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
    window: int = 200  # K: episodes over which max |dQ| is taken
    tol: float = 1e-3  # stop when max |dQ| over the last K episodes is below this

    def check(self, prefix: str) -> None:
        require(self.window >= 1, f"{prefix}.window", "must be >= 1")
        require(self.tol >= 0, f"{prefix}.tol", "must be >= 0")


@dataclass(frozen=True)
class ExportConfig:
    greedy_max_steps: int = 500  # step limit of the greedy rollouts that gather ANN samples
    max_state_repeats: int = 3  # samples one rollout may add per state id (a loop adds no more)

    def check(self, prefix: str) -> None:
        require(self.greedy_max_steps >= 1, f"{prefix}.greedy_max_steps", "must be >= 1")
        require(self.max_state_repeats >= 1, f"{prefix}.max_state_repeats", "must be >= 1")


@dataclass(frozen=True)
class QLearningConfig:
    seed: int = 0  # seeds exploration and the envs' noise
    gamma: float = 0.9  # discount, eq. (2); the paper's value
    episodes: int = 1000  # per world (or per start point, see episodes_per)
    episodes_per: Literal["world", "start"] = "world"  # the unit that gets `episodes` episodes
    order: Literal["interleaved", "sequential"] = "interleaved"  # worlds round-robin, or one after another
    max_steps: int = 5000  # per training episode (the paper)
    alpha: AlphaConfig = AlphaConfig()
    epsilon: EpsilonConfig = EpsilonConfig()
    convergence: ConvergenceConfig = ConvergenceConfig()
    eval_every: int = 250  # episodes between greedy evaluations on all training tasks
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
        require(self.seed >= 0, f"{prefix}.seed", "must be >= 0")


def qlearning_config(data=None, prefix: str = "qlearning") -> QLearningConfig:
    if isinstance(data, QLearningConfig):
        return data
    return from_mapping(QLearningConfig, data, prefix)


def bellman_update(q: list[float], q_next: list[float] | None, action: int, reward: float, gamma: float,
                   alpha: float) -> float:
    """Eq. (2) in place on the row ``q`` of Q(s, .); ``q_next`` is Q(s', .), or None for a
    terminal transition (no bootstrap). Returns the change dQ."""
    target = reward if q_next is None else reward + gamma * max(q_next)
    dq = alpha * (target - q[action])
    q[action] += dq
    return dq


def greedy_rollout(env, q, visits, quantizer: Quantizer, task: int, record=None,
                   keep_trajectory: bool = False) -> EpisodeResult:
    """The greedy table policy (eq. 3) on ``task`` for the env's ``max_steps`` at most."""
    controller = QTableController(q, visits, quantizer, env.cfg.goal_radius)
    return run_episode(env, controller, task, record=record, keep_trajectory=keep_trajectory)


@dataclass
class QLearningResult:
    q: np.ndarray  # (n_states, 4) Q values
    visits: np.ndarray  # (n_states, 4) update counts
    quantization: QuantizationConfig
    curve: list[dict]  # one row per training episode
    greedy_curve: list[dict]  # one row per greedy evaluation
    recent_obs: np.ndarray  # (n, 10) observations of the last `record_last` episodes
    recent_meta: np.ndarray  # (n, 3) world, task, 1 if the obs is a success's final one
    episodes_run: int
    converged_at: int | None
    wall_time_s: float
    eval_time_s: float  # of wall_time_s, the greedy evaluations
    steps: int
    kept_episode: int  # the episode after which the kept table was taken

    def save(self, path: str | Path) -> None:
        q = self.quantization
        atomic_save_npz(
            path, q=self.q, visits=self.visits, recent_obs=self.recent_obs, recent_meta=self.recent_meta,
            sonar_edges=np.array(q.sonar_edges, float), goal_distance_edges=np.array(q.goal_distance_edges, float),
            bearing_edges=np.array(q.bearing_edges, float), bearing_signed=np.array(q.bearing_signed),
            quantization_name=np.array(q.name),
        )


class QTableError(ValueError):
    """A Q-table file is missing, truncated or inconsistent; the message names the file."""


@dataclass
class QTable:
    q: np.ndarray
    visits: np.ndarray
    quantization: QuantizationConfig
    recent_obs: np.ndarray
    recent_meta: np.ndarray


def load_qtable(path: str | Path) -> QTable:
    """Read ``qtable.npz`` (no pickle) and check its shapes against its quantization."""
    path = Path(path)
    keys = ("q", "visits", "recent_obs", "recent_meta", "sonar_edges", "goal_distance_edges", "bearing_edges",
            "bearing_signed", "quantization_name")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in keys if k not in z.files]
            if missing:
                raise QTableError(f"{path}: not a Q-table file (missing {', '.join(missing)})")
            d = {k: z[k] for k in keys}
    except FileNotFoundError:
        raise QTableError(f"{path}: no such file (run `dvc repro qlearn`)") from None
    except QTableError:
        raise
    except Exception as exc:  # zipfile/npy errors on truncated or altered files
        raise QTableError(f"{path}: unreadable Q-table file ({type(exc).__name__}: {exc})") from None
    qcfg = quantization_config({
        "name": str(d["quantization_name"]), "sonar_edges": d["sonar_edges"].tolist(),
        "goal_distance_edges": d["goal_distance_edges"].tolist(), "bearing_edges": d["bearing_edges"].tolist(),
        "bearing_signed": bool(d["bearing_signed"]),
    }, prefix=f"{path}:quantization")
    n = Quantizer(qcfg).n_states
    for k in ("q", "visits"):
        if d[k].shape != (n, N_MOTION_ACTIONS):
            raise QTableError(f"{path}: {k} has shape {d[k].shape}, expected ({n}, {N_MOTION_ACTIONS}) "
                              f"for quantization {qcfg.name!r}")
    if not np.all(np.isfinite(d["q"])):
        raise QTableError(f"{path}: q holds non-finite values")
    ro, rm = d["recent_obs"], d["recent_meta"]
    if ro.ndim != 2 or ro.shape[1] != 10 or rm.shape != (len(ro), 3):
        raise QTableError(f"{path}: recent_obs {ro.shape} / recent_meta {rm.shape} should be (n, 10) / (n, 3)")
    return QTable(d["q"], d["visits"], qcfg, d["recent_obs"], d["recent_meta"])


def _schedule(cfg: QLearningConfig, worlds: list, starts: list[int]) -> list[tuple[int, int]]:
    """(world, task) of every episode: each world's tasks cycled; worlds round-robin or in turn."""
    per_world = []
    for w, n_tasks in enumerate(starts):
        n = cfg.episodes * (n_tasks if cfg.episodes_per == "start" else 1)
        per_world.append([(w, e % n_tasks) for e in range(n)])
    if cfg.order == "sequential":
        return [x for lst in per_world for x in lst]
    out = []
    for k in range(max(len(lst) for lst in per_world)):
        out.extend(lst[k] for lst in per_world if k < len(lst))
    return out


def train(worlds: list, env_cfg: EnvConfig, reward_cfg: RewardConfig, q_cfg: QLearningConfig,
          quant_cfg: QuantizationConfig, progress: bool = False) -> QLearningResult:
    """Q-learning on the training worlds' tasks; deterministic for ``q_cfg.seed``."""
    from dataclasses import replace

    from .envs import PioneerNavEnv

    if not worlds or any(not w.tasks for w in worlds):
        raise ValueError("Q-learning needs training worlds with at least one task each")
    train_env_cfg = replace(env_cfg, max_steps=q_cfg.max_steps)
    eval_env_cfg = replace(env_cfg, max_steps=q_cfg.eval_max_steps)
    envs = [PioneerNavEnv(world=w, config=train_env_cfg, reward=reward_cfg) for w in worlds]
    eval_envs = [PioneerNavEnv(world=w, config=eval_env_cfg, reward=reward_cfg) for w in worlds]
    ss = np.random.SeedSequence([q_cfg.seed, 7])
    for env, child in zip(envs + eval_envs, ss.spawn(len(envs) + len(eval_envs))):
        env.reset(seed=int(child.generate_state(1)[0]))
    rnd = random.Random(q_cfg.seed)
    max_d = max(math.hypot(*w.size) for w in worlds)
    quantizer = Quantizer(quant_cfg, (env_cfg.sonar.min_range, env_cfg.sonar.max_range), max_d)
    n_states = quantizer.n_states
    q = [[q_cfg.init_q] * N_MOTION_ACTIONS for _ in range(n_states)]
    visits = [[0] * N_MOTION_ACTIONS for _ in range(n_states)]
    schedule = _schedule(q_cfg, worlds, [len(w.tasks) for w in worlds])
    total = len(schedule)
    gamma = q_cfg.gamma
    a_cfg = q_cfg.alpha
    use_visits = a_cfg.schedule == "visits"
    neg_omega, alpha_min, alpha_const = -a_cfg.omega, a_cfg.min, a_cfg.value
    state_id = quantizer.state_id
    curve: list[dict] = []
    greedy_curve: list[dict] = []
    # The last `record_last` episodes' observations, whether the budget runs out or it converges.
    recent: deque[tuple[list[np.ndarray], int, int, bool]] = deque(maxlen=max(q_cfg.record_last, 1))
    window_dq: list[float] = []
    converged_at = None
    total_steps = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, desc=f"qlearn [{quant_cfg.name}]", unit="ep", mininterval=1.0)
    start_time = time.perf_counter()

    eval_time = [0.0]

    def evaluate(episode: int) -> None:
        t0 = time.perf_counter()
        # One controller for the whole evaluation: it snapshots which states were visited once,
        # not once per task.
        controller = QTableController(q, visits, quantizer, env_cfg.goal_radius)
        res = [run_episode(eval_envs[w], controller, t) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
        n = len(res)
        greedy_curve.append({
            "episode": episode,
            "success_rate": sum(r.success for r in res) / n,
            "collision_rate": sum(r.collision for r in res) / n,
            "timeout_rate": sum(r.timeout for r in res) / n,
        })
        # The paper stops once the robot finds good collision-free paths (section VI): keep the
        # table of the best greedy evaluation so far (ties: the later, more trained one).
        if q_cfg.keep == "last" or greedy_curve[-1]["success_rate"] >= kept["success"]:
            kept.update(success=greedy_curve[-1]["success_rate"], episode=episode,
                        q=[row[:] for row in q], visits=[row[:] for row in visits])
        eval_time[0] += time.perf_counter() - t0

    kept: dict = {"success": -1.0}
    for episode, (w, task) in enumerate(schedule):
        env = envs[w]
        eps = q_cfg.epsilon.at(episode, total)
        record = q_cfg.record_last > 0
        ep_obs: list[np.ndarray] = []
        obs, _ = env.reset(options={"task": task})
        obs_l = obs.tolist()
        s = state_id(obs_l)
        ret, max_dq, steps = 0.0, 0.0, 0
        info = {}
        while True:
            row = q[s]
            a = rnd.randrange(N_MOTION_ACTIONS) if rnd.random() < eps else greedy_action(row)
            if record:
                ep_obs.append(obs)
            obs, r, term, trunc, info = env.step(a)
            obs_l = obs.tolist()
            s2 = state_id(obs_l)
            n = visits[s][a]
            visits[s][a] = n + 1
            if use_visits:
                alpha = (1.0 + n) ** neg_omega
                if alpha < alpha_min:
                    alpha = alpha_min
            else:
                alpha = alpha_const
            # eq. (2): a terminal transition does not bootstrap, a truncated one does
            dq = bellman_update(row, None if term else q[s2], a, r, gamma, alpha)
            if abs(dq) > max_dq:
                max_dq = abs(dq)
            ret += r
            steps += 1
            s = s2
            if term or trunc:
                break
        if record:
            success = bool(info.get("is_success"))
            if success:
                ep_obs.append(obs)  # the final observation, where the stop rule holds
            recent.append((ep_obs, w, task, success))
        total_steps += steps
        curve.append({"episode": episode, "world": w, "task": task, "return": ret, "steps": steps,
                      "success": int(info["is_success"]), "collision": int(info["collision"]),
                      "max_dq": max_dq, "epsilon": eps})
        window_dq.append(max_dq)
        if len(window_dq) > q_cfg.convergence.window:
            window_dq.pop(0)
        if bar is not None:
            bar.update(1)
            if episode % 50 == 0:
                last = curve[-200:]
                bar.set_postfix(success=f"{sum(c['success'] for c in last) / len(last):.2f}", eps=f"{eps:.2f}",
                                states=sum(1 for v in visits if v[0] or v[1] or v[2] or v[3]), refresh=False)
        if (episode + 1) % q_cfg.eval_every == 0:
            evaluate(episode + 1)
        if len(window_dq) == q_cfg.convergence.window and max(window_dq) < q_cfg.convergence.tol:
            converged_at = episode + 1
            break
    if bar is not None:
        bar.close()
    episodes_run = len(curve)
    if not greedy_curve or greedy_curve[-1]["episode"] != episodes_run:
        evaluate(episodes_run)
    return QLearningResult(
        q=np.array(kept["q"], dtype=np.float64), visits=np.array(kept["visits"], dtype=np.int64),
        quantization=quant_cfg,
        curve=curve, greedy_curve=greedy_curve,
        recent_obs=np.array([o for ep, *_ in recent for o in ep], dtype=np.float32).reshape(-1, 10),
        recent_meta=np.array([(w, t, int(ok and i == len(ep) - 1)) for ep, w, t, ok in recent for i in range(len(ep))],
                             dtype=np.int64).reshape(-1, 3),
        episodes_run=episodes_run, converged_at=converged_at, wall_time_s=time.perf_counter() - start_time,
        eval_time_s=eval_time[0],
        steps=total_steps, kept_episode=kept["episode"],
    )


def summary(result: QLearningResult) -> dict:
    n_states = result.q.shape[0]
    visited = int(np.count_nonzero(result.visits.sum(axis=1)))
    last = result.greedy_curve[-1]
    kept = next(g for g in result.greedy_curve if g["episode"] == result.kept_episode)
    return {
        "quantization": result.quantization.name,
        "n_states": n_states,
        "episodes_run": result.episodes_run,
        "converged_at": result.converged_at,
        "steps": result.steps,
        "states_visited": visited,
        "states_visited_share": visited / n_states,
        "kept_episode": result.kept_episode,
        # the kept table on the training tasks (selected on them: an optimistic figure)
        "greedy_success_rate": kept["success_rate"],
        "greedy_collision_rate": kept["collision_rate"],
        "greedy_timeout_rate": kept["timeout_rate"],
        # the table after the last episode
        "last_greedy_success_rate": last["success_rate"],
        "last_greedy_collision_rate": last["collision_rate"],
        "last_greedy_timeout_rate": last["timeout_rate"],
        "wall_time_s": round(result.wall_time_s, 3),
        "eval_time_s": round(result.eval_time_s, 3),
        "learning_steps_per_s": result.steps / max(result.wall_time_s - result.eval_time_s, 1e-9),
        "quantization_config": to_dict(result.quantization),
    }
