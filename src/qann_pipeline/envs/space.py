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
