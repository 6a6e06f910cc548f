"""Differential-drive motion with swept-circle collision checks.

An action (v [m/s], omega [rad/s], duration T [s]) moves the robot's centre along the exact
differential-drive arc. The arc is split into chords that each turn at most ``max_chord_angle``;
each chord is checked with a pymunk ``segment_query_first`` of radius r + s, where s is the
chord's sagitta (how far the arc bulges from it), so the swept disk of the true arc lies inside
the queried capsules: the robot cannot pass through a thin wall at any speed. On a hit the robot
stops at the first contact, just short of touching, and the step is a collision. A rotation in
place never collides (the body is a disk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from .space import QUERY_FILTER

BACKOFF = 1e-6  # [m] the robot stops this far short of the contact point


@dataclass
class MoveResult:
    x: float
    y: float
    heading: float
    fraction: float  # share of the action's duration completed before any contact
    collided: bool


def arc_pose(x: float, y: float, h: float, v: float, omega: float, t: float) -> tuple[float, float, float]:
    """Exact differential-drive pose after time t [s]."""
    if abs(omega) < 1e-12:
        return x + v * t * math.cos(h), y + v * t * math.sin(h), h
    h2 = h + omega * t
    rad = v / omega
    return x + rad * (math.sin(h2) - math.sin(h)), y - rad * (math.cos(h2) - math.cos(h)), h2


def move(space: pymunk.Space, radius: float, x: float, y: float, h: float, v: float, omega: float,
         duration: float, max_chord_angle: float) -> MoveResult:
    if v == 0.0:
        return MoveResult(x, y, h + omega * duration, 1.0, False)
    turn = abs(omega) * duration
    n = max(1, math.ceil(turn / max_chord_angle - 1e-12))
    dt = duration / n
    # Sagitta of one chord: |v/omega| * (1 - cos(turn / 2n)); zero for a straight move.
    sag = 0.0 if omega == 0.0 else abs(v / omega) * (1.0 - math.cos(turn / (2 * n)))
    query = space.segment_query_first
    px, py, ph = x, y, h
    for k in range(n):
        nx, ny, nh = arc_pose(x, y, h, v, omega, (k + 1) * dt)
        hit = query((px, py), (nx, ny), radius + sag, QUERY_FILTER)
        if hit is not None:
            length = math.hypot(nx - px, ny - py)
            alpha = max(0.0, hit.alpha - BACKOFF / length) if length > 0 else 0.0
            return MoveResult(px + alpha * (nx - px), py + alpha * (ny - py), ph + alpha * (nh - ph),
                              (k + alpha) / n, True)
        px, py, ph = nx, ny, nh
    return MoveResult(px, py, ph, 1.0, False)
