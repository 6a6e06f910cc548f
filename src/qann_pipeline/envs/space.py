"""The world as a pymunk space: static obstacle shapes and the four border walls.

The robot is not a shape in the space: it is a kinematic disk whose motions are checked by
swept-circle queries (:mod:`.robot`) and whose sonars are ray casts (:mod:`.sonar`), so queries
never hit the robot itself.
"""

from __future__ import annotations

import pymunk

from ..worlds import World

QUERY_FILTER = pymunk.ShapeFilter()


def build_space(world: World) -> pymunk.Space:
    space = pymunk.Space()
    body = space.static_body
    shapes: list[pymunk.Shape] = []
    for ob in world.obstacles:
        if ob.type == "circle":
            shapes.append(pymunk.Circle(body, ob.radius, tuple(ob.center)))
        else:
            shapes.append(pymunk.Poly(body, [tuple(p) for p in ob.vertices().tolist()], radius=0.0))
    w, h = world.size
    corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    for a, b in zip(corners, corners[1:] + corners[:1]):
        shapes.append(pymunk.Segment(body, a, b, 0.0))
    space.add(*shapes)
    return space


class NearbyShapes:
    """``space.segment_query_first`` over only the shapes near the segment: pymunk's own
    per-shape queries (``Shape.segment_query``) on the grid's candidates of ``bank`` (an exact
    superset of the shapes the segment can touch), the least alpha below 1 as the space keeps it.
    Its cost does not grow with the number of obstacles."""

    def __init__(self, bank, world: int = 0):
        self.bank = bank
        self.world = world

    def segment_query_first(self, a, b, radius: float, shape_filter=QUERY_FILTER):
        best = None
        for shape in self.bank.segment_shapes(self.world, a, b, radius):
            info = shape.segment_query(a, b, radius)
            if info is not None and info.alpha < (1.0 if best is None else best.alpha):
                best = info
        return best
