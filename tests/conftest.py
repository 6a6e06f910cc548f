import math

import pytest

from qann_pipeline.worlds import Circle, Rect, Task, World


@pytest.fixture
def open_world() -> World:
    """A 10 m room with no obstacles and one task."""
    return World((10.0, 10.0), (), (Task((2.0, 2.0), 0.0, (8.0, 8.0)),))


@pytest.fixture
def cluttered_world() -> World:
    return World(
        (10.0, 10.0),
        (Rect((5.0, 5.0), (1.0, 3.0), 0.3), Circle((2.5, 7.0), 0.6), Rect((7.5, 2.5), (2.0, 0.4), -0.5)),
        (Task((1.0, 1.0), 0.0, (9.0, 9.0)), Task((1.0, 9.0), -math.pi / 2, (9.0, 1.0))),
    )


@pytest.fixture(scope="session")
def debug_pipeline(tmp_path_factory):
    """Every stage once on the `debug` experiment (tiny budgets) in a temporary folder."""
    import importlib
    from pathlib import Path

    import yaml

    from qann_pipeline.cli import compose_params
    from qann_pipeline.core.paths import STAGES, Paths

    root = tmp_path_factory.mktemp("debug_pipeline")
    cfg = yaml.safe_load(compose_params(Path(__file__).resolve().parents[1] / "conf", ["experiment=debug"]))
    cfg["arms"] = {}  # one chain on the base config, as a sweep job runs it (the arms: tests/test_arms.py)
    paths = Paths(cfg, root)
    metrics = {}
    for name in STAGES[:-1]:  # every stage but the report
        metrics[name] = importlib.import_module(f"qann_pipeline.stages.{name}").run(cfg, paths, progress=False)
    return cfg, paths, metrics
