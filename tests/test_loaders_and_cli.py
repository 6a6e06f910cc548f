"""Loaders that refuse what they must: unreachable goals, pickles that would run code; and
`qann evaluate` on world files that share a name."""

import json
import math
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from qann_pipeline.cli import compose_params
from qann_pipeline.cli import main as qann
from qann_pipeline.evaluation.evaluation import load_worlds_for_eval
from qann_pipeline.learners.ann import ModelFileError, load_model
from qann_pipeline.learners.dqn import DQNFileError, load_policy
from qann_pipeline.learners.qtable import QTableError, load_qtable
from qann_pipeline.worlds import World, WorldError, load_world, world_from_json
from qann_pipeline.worlds.planners import VisibilityGraphPlanner

R = 0.25  # the Pioneer's radius
ROOT = Path(__file__).resolve().parents[1]


# -- reachability ------------------------------------------------------------------------------


def divided_room(gap: float | None) -> dict:
    """A 10 m room cut by a 0.2 m wall at x = 5, with a ``gap`` [m] centred at y = 5 (None: no
    gap). Task 0 stays on the left; task 1 crosses the wall."""
    if gap is None:
        walls = [{"type": "rect", "center": [5.0, 5.0], "size": [0.2, 10.0]}]
    else:
        lo, hi = 5.0 - gap / 2, 5.0 + gap / 2
        walls = [{"type": "rect", "center": [5.0, lo / 2], "size": [0.2, lo]},
                 {"type": "rect", "center": [5.0, (10.0 + hi) / 2], "size": [0.2, 10.0 - hi]}]
    return {"schema": "qann-world/1", "size": [10.0, 10.0], "obstacles": walls,
            "tasks": [{"start": [1.0, 1.0], "heading": 0.0, "goal": [3.0, 8.0]},
                      {"start": [2.0, 5.0], "heading": 0.0, "goal": [8.0, 5.0]}]}


@pytest.mark.parametrize("gap", [None, 0.4], ids=["walled-off", "gap-narrower-than-the-robot"])
def test_an_unreachable_goal_is_refused_naming_the_task(tmp_path, gap):
    data = divided_room(gap)
    with pytest.raises(WorldError) as err:
        world_from_json(data, "room.json", robot_radius=R)
    assert [f for f, _ in err.value.problems] == ["tasks[1].goal"]  # task 0 is fine
    assert "unreachable" in err.value.problems[0][1]
    assert "room.json: tasks[1].goal:" in str(err.value)
    path = tmp_path / "room.json"
    path.write_text(json.dumps(data))
    with pytest.raises(WorldError, match=r"tasks\[1\]\.goal: .*unreachable") as err:
        load_world(path, robot_radius=R)
    assert str(path) in str(err.value)
    # The planner says the same, without the world checks.
    world = world_from_json(data, robot_radius=R, check_reachable=False)
    planner = VisibilityGraphPlanner(world, R)
    assert not planner.plan((2.0, 5.0), (8.0, 5.0)).reachable
    assert planner.plan((1.0, 1.0), (3.0, 8.0)).reachable


def test_a_gap_wide_enough_for_the_robot_makes_the_goal_reachable(tmp_path):
    """A 1.0 m gap (> 2 r = 0.5 m): the world loads and the path goes straight through it."""
    data = divided_room(1.0)
    world = world_from_json(data, robot_radius=R)
    assert isinstance(world, World) and len(world.tasks) == 2
    path = tmp_path / "room.json"
    path.write_text(json.dumps(data))
    assert load_world(path, robot_radius=R) == world
    plan = VisibilityGraphPlanner(world, R).plan((2.0, 5.0), (8.0, 5.0))
    assert plan.reachable and plan.length == pytest.approx(6.0, abs=1e-6)


# -- no unpickling of model files ----------------------------------------------------------------


class RunsCode:
    """Unpickling this creates ``marker``: what a malicious model file would do."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (Path(self.marker),))


def assert_refused(load, path, error, marker):
    with pytest.raises(error) as err:
        load(path)
    assert str(path) in str(err.value)
    assert not marker.exists(), "the loader unpickled the file and ran its code"


def test_load_model_never_unpickles(tmp_path):
    marker = tmp_path / "pwned"
    plain = tmp_path / "plain.pt"
    torch.save(RunsCode(marker), plain)
    # a file shaped like ours, with the code hidden in its metadata
    shaped = tmp_path / "shaped.pt"
    torch.save({"format": "qann-ann/1", "arch": {"n_inputs": 10, "n_hidden": 8, "n_outputs": 5},
                "state_dict": {}, "meta": {"note": RunsCode(marker)}}, shaped)
    assert not marker.exists()
    for path in (plain, shaped):
        assert_refused(load_model, path, ModelFileError, marker)
    torch.load(shaped, weights_only=False)  # the payload is live: a plain load runs it
    assert marker.exists()


@pytest.fixture(scope="module")
def dqn_zip(tmp_path_factory):
    """A real (untrained) DQN zip in the pipeline's format, built with save_dqn."""
    from stable_baselines3 import DQN

    from qann_pipeline.envs.config import EnvConfig
    from qann_pipeline.envs.observation import input_bounds
    from qann_pipeline.envs.reward import RewardConfig
    from qann_pipeline.learners.dqn import save_dqn
    from qann_pipeline.learners.sb3_env import training_env
    from qann_pipeline.worlds import Task

    world = World((10.0, 10.0), (), (Task((2.0, 2.0), 0.0, (8.0, 8.0)),))
    low, high = input_bounds((0.1, 5.0), math.hypot(10.0, 10.0))
    env = training_env([world], EnvConfig(), RewardConfig(), 1, low, high)
    model = DQN("MlpPolicy", env, device="cpu", seed=0, buffer_size=100, learning_starts=10,
                policy_kwargs={"net_arch": [8]})
    path = tmp_path_factory.mktemp("dqn") / "dqn.zip"
    save_dqn(model, path, low, high, [8])
    return path


def replace_member(src: Path, dst: Path, name: str, data: bytes) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, data if item.filename == name else zin.read(item.filename))


def test_load_policy_never_unpickles_policy_pth(dqn_zip, tmp_path):
    _, low, high = load_policy(dqn_zip)  # the untouched zip loads
    assert len(low) == len(high) == 10
    marker = tmp_path / "pwned"
    blobs = {}
    for kind, obj in (("object", RunsCode(marker)), ("state_dict", {"q_net.q_net.0.weight": RunsCode(marker)})):
        buf = tmp_path / f"{kind}.pth"
        torch.save(obj, buf)
        blobs[kind] = buf.read_bytes()
    assert not marker.exists()
    for kind, blob in blobs.items():
        evil = tmp_path / f"evil_{kind}.zip"
        replace_member(dqn_zip, evil, "policy.pth", blob)
        assert_refused(load_policy, evil, DQNFileError, marker)
    with zipfile.ZipFile(tmp_path / "evil_object.zip") as zf:  # the payload is live
        torch.load(zf.open("policy.pth"), weights_only=False)
    assert marker.exists()


def qtable_arrays() -> dict:
    """The keys of a valid qtable.npz (paper quantization, 2304 states)."""
    return {
        "q": np.zeros((2304, 4)), "visits": np.zeros((2304, 4), np.int64),
        "recent_obs": np.zeros((0, 10), np.float32), "recent_meta": np.zeros((0, 3), np.int64),
        "recent_labels": np.zeros(0, np.int8), "obs_sum": np.zeros((2304, 10)), "obs_count": np.zeros(2304, np.int64),
        "sonar_edges": np.array([0.75]), "goal_distance_edges": np.array([1.0, 3.0]),
        "bearing_edges": np.array([0.3, math.pi / 2]), "bearing_signed": np.array(False),
        "quantization_name": np.array("paper"),
    }


def test_load_qtable_never_unpickles(tmp_path):
    good = tmp_path / "good.npz"
    np.savez(good, **qtable_arrays())
    assert load_qtable(good).q.shape == (2304, 4)  # the hand-made file is a valid table
    marker = tmp_path / "pwned"
    object_array = tmp_path / "object_array.npz"
    np.savez(object_array, **{**qtable_arrays(), "q": np.array([RunsCode(marker)] * 4, dtype=object)})
    name_array = tmp_path / "object_name.npz"
    np.savez(name_array, **{**qtable_arrays(), "quantization_name": np.array(RunsCode(marker), dtype=object)})
    pickled = tmp_path / "pickled.npz"  # not a zip at all: a bare pickle under the npz name
    pickled.write_bytes(pickle.dumps({"q": RunsCode(marker)}))
    assert not marker.exists()
    for path in (object_array, name_array, pickled):
        assert_refused(load_qtable, path, QTableError, marker)
    np.load(pickled, allow_pickle=True)  # the payload is live
    assert marker.exists()


# -- `qann evaluate` and duplicate world names -------------------------------------------------------


def small_world(goal) -> dict:
    return {"schema": "qann-world/1", "size": [6.0, 6.0], "obstacles": [],
            "tasks": [{"start": [1.0, 1.0], "heading": 0.0, "goal": list(goal)}]}


@pytest.fixture
def two_folders(tmp_path):
    """dirA/world_000.json and dirB/world_000.json: same name, different worlds (the goals are
    4 m and 2 m from the start)."""
    a, b = tmp_path / "dirA", tmp_path / "dirB"
    a.mkdir()
    b.mkdir()
    (a / "world_000.json").write_text(json.dumps(small_world([5.0, 1.0])))
    (b / "world_000.json").write_text(json.dumps(small_world([1.0, 3.0])))
    return a, b


def test_load_worlds_for_eval_names_duplicate_stems_by_path(two_folders):
    a, b = two_folders
    good, bad = load_worlds_for_eval([a, b], R)
    assert bad == []
    names = [name for name, _ in good]
    assert names == [str(a / "world_000.json"), str(b / "world_000.json")]
    assert [w.tasks[0].goal for _, w in good] == [(5.0, 1.0), (1.0, 3.0)]


def test_load_worlds_for_eval_names_unique_stems_by_stem(two_folders):
    a, b = two_folders
    (b / "world_000.json").rename(b / "world_001.json")
    good, _ = load_worlds_for_eval([a, b], R)
    assert [name for name, _ in good] == ["world_000", "world_001"]


def test_qann_evaluate_keeps_worlds_with_the_same_stem_apart(two_folders, tmp_path):
    a, b = two_folders
    params = tmp_path / "params.yaml"  # conf/ with small budgets; never the repository's params.yaml
    params.write_text(compose_params(ROOT / "conf", ["evaluate.max_steps=100", "evaluate.bootstrap_samples=200",
                                                     "evaluate.trajectory_worlds=2"]))
    out = tmp_path / "out"
    rc = qann(["evaluate", "--worlds", str(a), str(b), "--methods", "straight_to_goal,random", "--out", str(out),
               "--params", str(params), "-q"])
    assert rc == 0
    ep = pd.read_csv(out / "episodes.csv")
    wa, wb = str(a / "world_000.json"), str(b / "world_000.json")
    assert set(ep["world"]) == {wa, wb}
    assert len(ep) == 4 and (ep.groupby("world")["method"].apply(sorted) == [["random", "straight_to_goal"]] * 2).all()
    # each world's rows carry its own optimal length: 4 m and 2 m to the goal, less the goal radius
    optimal = ep.groupby("world")["optimal_length"].first()
    assert optimal[wa] == pytest.approx(4.0 - 0.3, abs=1e-4) and optimal[wb] == pytest.approx(2.0 - 0.3, abs=1e-4)
    summary = json.loads((out / "evaluate.json").read_text())
    assert summary["worlds"] == 2
    assert all(m["n_worlds"] == 2 for m in summary["methods"].values())
    traj = pd.read_csv(out / "trajectories.csv")
    assert set(traj["world"]) == {wa, wb}


def test_the_version_and_python_dash_m(capsys):
    """``qann --version`` prints the installed distribution's version, and ``python -m
    qann_pipeline`` is the same command."""
    import subprocess
    import sys
    from importlib.metadata import version

    import qann_pipeline
    from qann_pipeline.cli import main

    assert qann_pipeline.__version__ == version("qann-pipeline")
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"qann-pipeline {qann_pipeline.__version__}"
    r = subprocess.run([sys.executable, "-m", "qann_pipeline", "--version"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"qann-pipeline {qann_pipeline.__version__}", r.stderr[-500:]
    r = subprocess.run([sys.executable, "-m", "qann_pipeline", "no-such-command"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "invalid choice" in r.stderr


def test_every_command_and_argument_of_qann_has_help():
    """`qann <command> --help` explains every argument: a new one without help fails here."""
    import argparse

    from qann_pipeline.cli import build_parser

    missing, commands = [], 0

    def walk(parser, prefix):
        nonlocal commands
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                helps = {c.dest: c.help for c in a._choices_actions}
                for name, sub in a.choices.items():
                    commands += 1
                    if not helps.get(name):
                        missing.append(" ".join([*prefix, name]))
                    walk(sub, [*prefix, name])
            elif not isinstance(a, (argparse._HelpAction, argparse._VersionAction)) and not a.help:
                missing.append(f"{' '.join(prefix)} {'/'.join(a.option_strings) or a.dest}")

    walk(build_parser(), ["qann"])
    assert commands >= 15 and not missing, missing
