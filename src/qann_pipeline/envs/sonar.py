"""The Pioneer 3's front sonar ring: 8 transducers on the body rim, ARIA numbering.

Sonar #0 points at +90 deg (left) ... #7 at -90 deg (right), counter-clockwise positive from the
heading. Each reading is a distance [m] from the transducer (on the rim, at the sonar's angle),
clipped to [min_range, max_range] (max_range when nothing is in range). ``model: cone`` (the
default) reads the exact nearest point of any obstacle or wall inside the sonar's sector (a
sonar's echo comes from the nearest surface in its cone; :mod:`.cone`). ``model: ray`` reads the
first hit along the beam axis, or with ``rays_per_cone = k > 1`` the nearest of k rays spread
evenly across the cone.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from .cone import ConeWorld
from .config import SonarConfig
from .physics import WorldBank
from .space import QUERY_FILTER


class SonarArray:
    def __init__(self, cfg: SonarConfig, robot_radius: float):
        self.cfg = cfg
        self.radius = robot_radius
        self.mount = [math.radians(a) for a in cfg.angles_deg]  # [rad] transducer positions
        half = math.radians(cfg.cone_deg) / 2.0
        k = cfg.rays_per_cone
        self.offsets = [0.0] if k == 1 else [-half + 2 * half * j / (k - 1) for j in range(k)]
        self.spec = np.array([robot_radius, half, cfg.min_range, cfg.max_range, *self.mount])  # see cone_ranges
        self._out = np.empty(len(self.mount))
        self._space: pymunk.Space | None = None  # the space whose shapes self._cone / self._bank hold
        self._cone: ConeWorld | None = None
        self._bank: WorldBank | None = None

    def bank(self, space: pymunk.Space) -> WorldBank | None:
        """The grid of ``space``'s (static) shapes, built on first use; None for a space that
        is not a world's (its 4 border walls)."""
        if space is not self._space:
            self._space, self._cone, self._bank = space, None, None
            try:
                self._bank = WorldBank([space], self.radius + self.cfg.max_range)
            except ValueError:
                self._cone = ConeWorld.from_space(space)
        return self._bank

    def read(self, space: pymunk.Space, x: float, y: float, heading: float) -> list[float]:
        """Noise-free readings [m] of the 8 sonars for a robot at (x [m], y [m], heading [rad]).
        The cone model reads the space's (static) shapes once, on its first reading, into a grid
        (:class:`.physics.WorldBank`): each cone visits only the shapes of the cells it meets."""
        if self.cfg.model == "ray":
            return self.read_rays(space, x, y, heading)
        bank = self.bank(space)
        if bank is None:
            return self._cone.ranges(x, y, heading, self.spec, self._out).tolist()
        return bank.cone(0, x, y, heading, self.spec, self._out).tolist()

    def read_rays(self, space: pymunk.Space, x: float, y: float, heading: float) -> list[float]:
        """The ray model's readings [m]: the nearest first hit of the rays across each cone."""
        cfg = self.cfg
        rmax, rmin, r = cfg.max_range, cfg.min_range, self.radius
        query = space.segment_query_first
        out = []
        for mount in self.mount:
            a = heading + mount
            ox, oy = x + r * math.cos(a), y + r * math.sin(a)  # transducer on the rim
            best = rmax
            for off in self.offsets:
                b = a + off
                hit = query((ox, oy), (ox + rmax * math.cos(b), oy + rmax * math.sin(b)), 0.0, QUERY_FILTER)
                if hit is not None and hit.alpha * rmax < best:
                    best = hit.alpha * rmax
            out.append(rmin if best < rmin else best)
        return out
