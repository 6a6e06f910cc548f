import json
import shutil

import numpy as np
import pandas as pd
import pytest

from oracles import method_metrics, paired
from qann_pipeline.cli import main as qann
from qann_pipeline.evaluation.methods import METHOD_NAMES as METHODS
from qann_pipeline.evaluation.metrics import spl_values
from qann_pipeline.learners.dqn import DQNFileError, load_policy


def episodes(rows):
    return pd.DataFrame(rows, columns=["world", "task", "method", "success", "collision", "timeout", "path_length",
                                       "optimal_length"])


def test_spl_and_path_ratio_by_hand():
    df = episodes([
        ("w0", 0, "m", 1, 0, 0, 10.0, 8.0),  # SPL 8/10 = 0.8, ratio 1.25
        ("w0", 1, "m", 1, 0, 0, 5.0, 5.0),   # SPL 1.0, ratio 1.0
        ("w1", 0, "m", 0, 1, 0, 2.0, 6.0),   # failure: SPL 0 (not 6/6 though p < l)
        ("w1", 1, "m", 0, 0, 1, 30.0, 4.0),  # time-out: SPL 0
    ])
    assert spl_values(df["success"], df["path_length"], df["optimal_length"]).tolist() == [0.8, 1.0, 0.0, 0.0]
    m = method_metrics(df, n_boot=500)
    assert m["spl"]["value"] == pytest.approx((0.8 + 1.0) / 4)
    assert m["path_ratio"]["value"] == pytest.approx((1.25 + 1.0) / 2) and m["path_ratio"]["n"] == 2
    assert m["success_rate"]["value"] == 0.5 and m["collision_rate"]["value"] == 0.25
    assert m["timeout_rate"]["value"] == 0.25 and m["n_episodes"] == 4 and m["n_worlds"] == 2
    # A path shorter than the "optimal" one (a numerical edge) still scores at most 1.
    assert spl_values([1], [7.9], [8.0])[0] == 1.0


def test_paired_comparison():
    rows = []
    for w in range(6):
        for t in range(3):
            rows.append((f"w{w}", t, "a", 1, 0, 0, 9.0, 8.0))
            rows.append((f"w{w}", t, "b", int(t < 2), 0, int(t == 2), 10.0, 8.0))
    p = paired(episodes(rows), "a", "b", n_boot=300)
    assert p["both_solved"] == 12 and p["tasks"] == 18
    assert p["path_length_diff_m"]["value"] == pytest.approx(-1.0)
    assert p["path_length_diff_m"]["ci95"] == [pytest.approx(-1.0), pytest.approx(-1.0)]
    assert p["a_shorter_share"]["value"] == 1.0
    assert p["success_rate_diff"]["value"] == pytest.approx(1 / 3)


def test_evaluate_stage_writes_every_method(debug_pipeline):
    cfg, paths, metrics = debug_pipeline
    ep = pd.read_csv(paths.episodes)
    assert set(ep["method"]) == set(METHODS)
    assert list(ep.columns) == ["world", "task", "method", "success", "collision", "timeout", "steps", "path_length",
                                "optimal_length", "unvisited_share", "seed"]
    n_tasks = cfg["worlds"]["test"]["n_worlds"] * cfg["worlds"]["test"]["goals_per_world"]
    seeds = cfg["seeds"]
    # every learned method once per training seed, the references once (seed -1)
    for m, g in ep.groupby("method"):
        expected = [-1] if m in ("straight_to_goal", "bug2", "random") else seeds
        assert sorted(set(g["seed"])) == sorted(expected) and len(g) == n_tasks * len(expected), m
    assert ep.loc[ep["method"] == "q_only", "unvisited_share"].notna().all()
    assert ep.loc[ep["method"] != "q_only", "unvisited_share"].isna().all()
    assert (ep["optimal_length"] > 0).all()
    # The optimal reference ends at the goal disk: the planner's length minus the goal radius.
    from qann_pipeline.worlds import load_world
    from qann_pipeline.worlds.planners import VisibilityGraphPlanner

    w = load_world(paths.test_worlds / "world_000.json")
    plan = VisibilityGraphPlanner(w, 0.25).plan(w.tasks[0].start, w.tasks[0].goal)
    row = ep[(ep["world"] == "world_000") & (ep["task"] == 0)].iloc[0]
    assert row["optimal_length"] == pytest.approx(plan.length - cfg["env"]["goal_radius"], rel=1e-5)
    summary = json.loads((paths.metrics / "evaluate.json").read_text())
    for m in METHODS:
        for key in ("success_rate", "collision_rate", "timeout_rate", "spl", "path_ratio"):
            assert set(summary["methods"][m][key]) >= {"value", "ci95"}
        assert summary["methods"][m]["n_episodes"] == n_tasks * (1 if m in ("straight_to_goal", "bug2", "random") else len(seeds))
    assert {"q_ann_vs_q_only", "q_ann_retrained_vs_ann_only", "q_ann_retrained_vs_q_only"} <= set(summary["paired"])
    assert summary["seeds"] == seeds
    q = ep[ep["method"] == "q_only"]
    assert summary["methods"]["q_only"]["unvisited_share"] == pytest.approx(
        (q["unvisited_share"] * q["steps"]).sum() / q["steps"].sum(), rel=1e-4)
    traj = pd.read_csv(paths.trajectories)
    assert set(traj["method"]) == set(METHODS) | {"optimal"}
    assert traj["world"].nunique() == cfg["evaluate"]["trajectory_worlds"]


def test_dqn_file_loads_without_pickle_and_matches_sb3(debug_pipeline):
    from qann_pipeline.learners.dqn import DQNController

    _, paths, _ = debug_pipeline
    policy, low, high = load_policy(paths.seed(0).dqn)
    ctl = DQNController(policy, 0.3, low, high)
    import zipfile

    import torch
    from gymnasium import spaces
    from stable_baselines3.dqn.policies import DQNPolicy

    from qann_pipeline.learners.dqn import _read_state, policy_bytes

    with zipfile.ZipFile(paths.seed(0).dqn) as zf:  # SB3's own policy on the same weights
        state = _read_state(paths.seed(0).dqn, zf.read("policy.pth"), policy_bytes(10 ** 6))
    arch = [state["q_net.q_net.0.weight"].shape[0], state["q_net.q_net.2.weight"].shape[0]]
    sb3 = DQNPolicy(spaces.Box(0.0, 1.0, shape=(10,), dtype=np.float32), spaces.Discrete(4), lr_schedule=lambda _: 0.0,
                    net_arch=arch)
    sb3.load_state_dict(state)
    sb3.set_training_mode(False)

    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = np.concatenate([rng.uniform(0.1, 5, 8), [rng.uniform(0, 14), rng.uniform(-3, 3)]])
        x = np.clip((obs - np.array(low)) / (np.array(high) - np.array(low)), 0, 1).astype(np.float32)
        with torch.no_grad():
            q = policy.q_net(torch.tensor(x[None]))[0].numpy()
            q_sb3 = sb3.q_net(torch.tensor(x[None]))[0].numpy()
        assert np.array_equal(q, q_sb3)  # the loaded network is SB3's, bit for bit
        assert np.allclose(ctl.q_values(obs), q, atol=1e-5)
    broken = paths.root / "broken.zip"
    broken.write_bytes((paths.seed(0).dqn).read_bytes()[:100])
    with pytest.raises(DQNFileError, match="broken.zip: unreadable DQN model file"):
        load_policy(broken)


@pytest.mark.slow  # about 5 s: qann evaluate end to end, its figures included
def test_qann_evaluate_on_user_files(debug_pipeline, tmp_path, capsys):
    _, paths, _ = debug_pipeline
    models = tmp_path / "models"
    models.mkdir()
    for key in ("qtable", "qann", "qann_retrained", "ann_only", "dqn"):  # a user's folder: the same file names
        shutil.copy(getattr(paths.seed(0), key), models / paths.file_name(key))
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    shutil.copy("examples/worlds/office.json", worlds / "office.json")
    (worlds / "broken.json").write_text('{"schema": "qann-world/1", "size": [10, 10], "obstacles": [')
    out = tmp_path / "out"
    rc = qann(["evaluate", "--worlds", str(worlds), "--models", str(models), "--out", str(out), "-q"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "skipped:" in err and "broken.json: invalid JSON" in err
    ep = pd.read_csv(out / "episodes.csv")
    assert set(ep["method"]) == set(METHODS) and set(ep["world"]) == {"office"}
    summary = json.loads((out / "evaluate.json").read_text())
    assert summary["worlds"] == 1 and len(summary["skipped_worlds"]) == 1
    # refuse: nothing is run or written
    out2 = tmp_path / "out2"
    rc = qann(["evaluate", "--worlds", str(worlds), "--models", str(models), "--out", str(out2), "--on-invalid",
               "refuse", "-q"])
    assert rc == 1 and not out2.exists()
    assert "broken.json" in capsys.readouterr().err
    # A subset of methods; a missing model file is named before anything runs.
    rc = qann(["evaluate", "--worlds", "examples/worlds/office.json", "--methods", "straight_to_goal,random",
               "--models", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out3"), "-q"])
    assert rc == 0
    rc = qann(["evaluate", "--worlds", "examples/worlds/office.json", "--methods", "q_only",
               "--models", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out4"), "-q"])
    assert rc == 1 and "nowhere/qtable.npz" in capsys.readouterr().err
    assert not (tmp_path / "out4").exists()
    rc = qann(["evaluate", "--worlds", "examples/worlds/office.json", "--methods", "q_only,magic",
               "--out", str(tmp_path / "out5"), "-q"])
    assert rc == 2 and "evaluate.methods: unknown method 'magic'" in capsys.readouterr().err
