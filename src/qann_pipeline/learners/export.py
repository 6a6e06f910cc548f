"""The Q-table as the paper's four lookup tables, and the ANN's training set.

``tables_frame``: one row per state (its id, its 10 levels, Q for the four motion actions, the
visit count, the greedy action of eq. (3)). ``gather_samples``: continuous observations from the
training worlds, each labelled with its state's greedy action (``label``: by the kept table;
``label_recorded``: by the live table the training episode acted under), or ``stop`` where the stop rule
holds (d_rg < goal radius), so that the ANN learns all five actions of the paper (section III).
The observations come from greedy rollouts of the kept table and from the last training episodes
(a greedy policy that loops would otherwise fill the set with one loop; each rollout adds a state
at most ``max_state_repeats`` times).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from ..envs.config import ACTION_NAMES, STOP, EnvConfig
from ..envs.observation import max_goal_distance
from .qlearning import MOTION_NAMES, ExportConfig
from .qtable import QTable
from .quantize import VARIABLES, Quantizer

OBS_COLUMNS = list(VARIABLES)  # sonar0..sonar7, goal_distance, goal_bearing


def quantizer_for(table: QTable, env_cfg: EnvConfig, worlds) -> Quantizer:
    return Quantizer(table.quantization, (env_cfg.sonar.min_range, env_cfg.sonar.max_range), max_goal_distance(worlds))


def greedy_actions(q: np.ndarray) -> np.ndarray:
    """Eq. (3) for every state; ties go to the lowest index (as ``qlearning.greedy_action``)."""
    return np.argmax(q, axis=1)


def tables_frame(table: QTable, quantizer: Quantizer) -> pd.DataFrame:
    levels = quantizer.all_levels()
    df = pd.DataFrame({"state_id": np.arange(quantizer.n_states, dtype=np.int64)})
    for k, name in enumerate(VARIABLES):
        df[f"l_{name}"] = levels[:, k].astype(np.int8)
    for k, name in enumerate(MOTION_NAMES):
        df[f"q_{name}"] = table.q[:, k]
    df["visits"] = table.visits.sum(axis=1).astype(np.int64)
    mean = table.mean_observations()
    for k, name in enumerate(VARIABLES):
        df[f"mean_{name}"] = mean[:, k].astype(np.float32)  # the state's mean observation (NaN: never seen)
    df["obs_count"] = table.obs_count.astype(np.int64)
    df["greedy_action"] = pd.Categorical.from_codes(greedy_actions(table.q), categories=list(ACTION_NAMES))
    return df


def label_observations(obs: np.ndarray, q: np.ndarray, quantizer: Quantizer, goal_radius: float):
    """(state ids, labels) of observations by a table ``q``: the state's greedy action, or stop
    where the stop rule holds."""
    ids = quantizer.state_ids(obs)
    label = greedy_actions(q)[ids].copy()
    label[obs[:, 8] < goal_radius] = STOP  # the stop rule
    return ids, label


def rollout_observations(controller, worlds, env_cfg: EnvConfig, max_steps: int, max_state_repeats: int,
                         quantizer: Quantizer):
    """The observations ``controller`` acts on in rollouts of every task of ``worlds`` (at most
    ``max_steps`` each; each state at most ``max_state_repeats`` times per rollout, so a loop adds
    no more): (obs (n, 10), meta (n, 3): world, task, 0)."""
    rollout_env_cfg = replace(env_cfg, max_steps=max_steps)
    s_cfg = rollout_env_cfg.sonar
    if s_cfg.model == "cone" and s_cfg.noise_std == 0 and s_cfg.dropout == 0:
        return _engine_observations(controller, worlds, rollout_env_cfg, max_state_repeats, quantizer)
    return _env_observations(controller, worlds, rollout_env_cfg, max_state_repeats, quantizer)


def _env_observations(controller, worlds, rollout_env_cfg: EnvConfig, max_state_repeats: int, quantizer: Quantizer):
    """:func:`rollout_observations` on the gymnasium env (pymunk), one task after another (each
    world's env reset with seed = its index: its noise, where the sonar has some)."""
    from ..envs import PioneerNavEnv
    from .controllers import run_episode

    rows_obs: list[np.ndarray] = []
    rows_meta: list[tuple[int, int, int]] = []
    for w, world in enumerate(worlds):
        env = PioneerNavEnv(world=world, config=rollout_env_cfg)
        env.reset(seed=w)
        for t in range(len(world.tasks)):
            seen: dict[int, int] = {}

            def record(obs, obs_l, w=w, t=t, seen=seen):
                s = quantizer.state_id(obs_l)
                if seen.get(s, 0) < max_state_repeats:
                    seen[s] = seen.get(s, 0) + 1
                    rows_obs.append(obs)
                    rows_meta.append((w, t, 0))

            run_episode(env, controller, t, record=record)
    return np.array(rows_obs, dtype=np.float32).reshape(-1, 10), np.array(rows_meta, dtype=np.int64).reshape(-1, 3)


def _engine_observations(controller, worlds, env_cfg: EnvConfig, max_state_repeats: int, quantizer: Quantizer):
    """:func:`rollout_observations` on the batched rollout engine (the exact cone without noise:
    the env's observations, bit for bit, tests/test_engine.py): every task at once, each
    episode's observations kept apart and then taken in the env path's order (world, task, step)."""
    from ..envs.engine import RolloutEngine
    from .controllers import run_episodes

    jobs = [(w, t, None) for w, world in enumerate(worlds) for t in range(len(world.tasks))]
    per_episode: list[list[np.ndarray]] = [[] for _ in jobs]

    def record(ids, obs):
        for j, row in zip(ids.tolist(), obs):
            per_episode[j].append(row.copy())

    if jobs:
        run_episodes(RolloutEngine(worlds, env_cfg, n_slots=len(jobs)), controller, jobs, record=record)
    rows_obs: list[np.ndarray] = []
    rows_meta: list[tuple[int, int, int]] = []
    for (w, t, _), rows in zip(jobs, per_episode):
        if not rows:
            continue
        ids = quantizer.state_ids(np.array(rows, dtype=np.float32).astype(np.float64))
        seen: dict[int, int] = {}
        for row, s in zip(rows, ids.tolist()):
            if seen.get(s, 0) < max_state_repeats:
                seen[s] = seen.get(s, 0) + 1
                rows_obs.append(row)
                rows_meta.append((w, t, 0))
    return np.array(rows_obs, dtype=np.float32).reshape(-1, 10), np.array(rows_meta, dtype=np.int64).reshape(-1, 3)


def greedy_samples(table: QTable, worlds, env_cfg: EnvConfig, cfg: ExportConfig, quantizer: Quantizer):
    """The observations of the greedy table's rollouts on every task of ``worlds`` (each state at
    most ``cfg.max_state_repeats`` times per rollout): (obs (n, 10), meta (n, 3): world, task, 0)."""
    from .controllers import QTableController

    controller = QTableController(table.q, table.visits, quantizer, env_cfg.goal_radius)
    return rollout_observations(controller, worlds, env_cfg, cfg.greedy_max_steps, cfg.max_state_repeats, quantizer)


def _frame(obs, meta, table: QTable, quantizer: Quantizer, goal_radius: float, sources: list[str],
           recorded: np.ndarray | None = None) -> pd.DataFrame:
    """``recorded``: each row's label from the table it was recorded under (default: the kept
    table's, which is what the greedy rollouts were recorded under)."""
    ids, label = label_observations(obs, table.q, quantizer, goal_radius)
    rec = label.copy() if recorded is None else np.asarray(recorded, dtype=np.int64).copy()
    rec[obs[:, 8] < goal_radius] = STOP
    df = pd.DataFrame(obs, columns=OBS_COLUMNS)
    df["state_id"] = ids
    df["visits"] = table.visits.sum(axis=1)[ids].astype(np.int64)
    df["label"] = label.astype(np.int8)
    df["label_name"] = pd.Categorical.from_codes(label, categories=list(ACTION_NAMES))
    df["label_recorded"] = rec.astype(np.int8)
    df["source"] = pd.Categorical.from_codes(meta[:, 2], categories=sources)
    df["world"] = meta[:, 0].astype(np.int16)
    df["task"] = meta[:, 1].astype(np.int16)
    return df.drop_duplicates(subset=OBS_COLUMNS).reset_index(drop=True)


def gather_samples(table: QTable, worlds, env_cfg: EnvConfig, cfg: ExportConfig, quantizer: Quantizer) -> pd.DataFrame:
    """The ANN's training set: the greedy rollouts on the training worlds and the observations
    of the last training episodes, each labelled by the table."""
    greedy_obs, greedy_meta = greedy_samples(table, worlds, env_cfg, cfg, quantizer)
    obs = np.concatenate([greedy_obs, table.recent_obs.astype(np.float32)])
    meta = np.concatenate([greedy_meta,
                           np.column_stack([table.recent_meta[:, :2], np.ones(len(table.recent_meta), np.int64)])])
    greedy_labels = label_observations(greedy_obs, table.q, quantizer, env_cfg.goal_radius)[1]
    recorded = np.concatenate([greedy_labels, table.recent_labels.astype(np.int64)])
    return _frame(obs, meta, table, quantizer, env_cfg.goal_radius, ["greedy", "training"], recorded)


def validation_samples(table: QTable, worlds, env_cfg: EnvConfig, cfg: ExportConfig, quantizer: Quantizer) -> pd.DataFrame:
    """The table's greedy rollouts on the validation worlds, labelled by it: what the ANN's early
    stopping measures (how well it copies its teacher where neither was trained)."""
    obs, meta = greedy_samples(table, worlds, env_cfg, cfg, quantizer)
    return _frame(obs, meta, table, quantizer, env_cfg.goal_radius, ["greedy"])


def samples_summary(df: pd.DataFrame) -> dict:
    return {
        "rows": int(len(df)),
        "rows_by_source": {k: int(v) for k, v in df["source"].value_counts().sort_index().items()},
        "label_counts": {name: int((df["label"] == k).sum()) for k, name in enumerate(ACTION_NAMES)},
        "states_covered": int(df["state_id"].nunique()),
        "rows_in_unvisited_states": int((df["visits"] == 0).sum()),
    }
