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
