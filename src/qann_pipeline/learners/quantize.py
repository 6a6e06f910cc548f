"""Quantization of the continuous observation into the paper's coarse discrete state.

Xiao, Liao, Zhou, section IV.A: each sonar distance d_roi is near/far (2 levels), d_rg has 3
levels (very near, near, far) and theta_rg 3 levels (very small, small, big): 2^8 * 3 * 3 = 2304
states. The paper's bearing levels carry no sign; the ``signed`` preset adds it (docs/design.md
section 2).

Each variable is cut by a sorted list of edges into ``len(edges) + 1`` levels: a value v gets
level k when ``edges[k-1] <= v < edges[k]``. The state id is the mixed-radix number of the 10
levels, sonar #0 the least significant digit, then #1..#7, d_rg, theta_rg.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numba
import numpy as np

from ..core.config import require

VARIABLES = tuple(f"sonar{i}" for i in range(8)) + ("goal_distance", "goal_bearing")
MAX_STATES = 1_000_000  # a table's states (the finest preset, fine: 183,708); the Q-table loader's limit too


@dataclass(frozen=True)
class QuantizationConfig:
    name: str = "paper"  # preset name, recorded with the table
    sonar_edges: tuple[float, ...] = (0.75,)  # [m] shared by the 8 sonars: near < 0.75 <= far
    goal_distance_edges: tuple[float, ...] = (1.0, 3.0)  # [m] very near < 1 <= near < 3 <= far
    bearing_edges: tuple[float, ...] = (0.3, math.pi / 2)  # [rad] on |theta_rg| (or theta_rg if signed)
    bearing_signed: bool = False  # False: levels of |theta_rg| (the paper); True: of theta_rg

    def check(self, prefix: str) -> None:
        def edges_ok(edges, key, lo, hi):
            require(all(lo < e < hi for e in edges), f"{prefix}.{key}",
                    f"edges must lie strictly inside ({lo:g}, {hi:g}), got {list(edges)}")
            require(all(a < b for a, b in zip(edges, edges[1:])), f"{prefix}.{key}",
                    f"edges must be strictly increasing, got {list(edges)}")

        edges_ok(self.sonar_edges, "sonar_edges", 0.0, math.inf)
        edges_ok(self.goal_distance_edges, "goal_distance_edges", 0.0, math.inf)
        lo = -math.pi if self.bearing_signed else 0.0
        edges_ok(self.bearing_edges, "bearing_edges", lo, math.pi)
        n = (len(self.sonar_edges) + 1) ** 8 * (len(self.goal_distance_edges) + 1) * (len(self.bearing_edges) + 1)
        require(n <= MAX_STATES, prefix, f"{n:,} states, over the limit of {MAX_STATES:,} (a table the loader refuses)")


@numba.njit(cache=True)
def state_of(row, table, counts, radix, signed):
    """:meth:`Quantizer.state_id` of one observation row (float32 or float64) in compiled code:
    bisect_right of each variable into its edges (``table``, padded with inf), mixed radix."""
    s = 0
    for k in range(10):
        v = np.float64(row[k])
        if k == 9 and not signed:
            v = abs(v)
        lv = 0
        while lv < counts[k] and not v < table[k, lv]:
            lv += 1
        s += lv * radix[k]
    return s


@numba.njit(cache=True)
def _state_ids(obs, table, counts, radix, signed, out):
    for i in range(obs.shape[0]):
        out[i] = state_of(obs[i], table, counts, radix, signed)


class Quantizer:
    """Observation (10 values, the env's units) -> state id in [0, n_states), and back."""

    def __init__(self, cfg: QuantizationConfig, sonar_range: tuple[float, float] = (0.1, 5.0),
                 max_goal_distance: float = 15.0):
        self.cfg = cfg
        self.sonar_range = sonar_range
        self.max_goal_distance = max_goal_distance
        self.edges = [list(cfg.sonar_edges)] * 8 + [list(cfg.goal_distance_edges), list(cfg.bearing_edges)]
        self.n_levels = [len(e) + 1 for e in self.edges]
        self.radix = [int(np.prod(self.n_levels[:k])) for k in range(10)]
        self.n_states = int(np.prod(self.n_levels))
        self._signed = cfg.bearing_signed

    def levels(self, obs) -> list[int]:
        """The 10 levels of one observation."""
        v = list(obs)
        if not self._signed:
            v[9] = abs(v[9])
        return [bisect_right(e, x) for e, x in zip(self.edges, v)]

    def state_id(self, obs) -> int:
        """Mixed-radix id of one observation (a list, tuple or 1-d array of 10 values)."""
        edges, radix = self.edges, self.radix
        s = 0
        for k in range(9):
            s += bisect_right(edges[k], obs[k]) * radix[k]
        bearing = obs[9] if self._signed else abs(obs[9])
        return s + bisect_right(edges[9], bearing) * radix[9]

    def state_ids(self, obs: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`state_id` for an ``(n, 10)`` array (one compiled loop: the same
        comparisons as ``bisect_right``)."""
        obs = np.ascontiguousarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != 10:
            raise ValueError(f"state_ids needs an (n, 10) array, got shape {obs.shape}")
        out = np.empty(len(obs), dtype=np.int64)
        _state_ids(obs, *self.edge_table(), out)
        return out

    def edge_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(edges (10, k) padded with inf, edges per variable, radix, signed): what the compiled
        :func:`state_of` reads; built once."""
        if not hasattr(self, "_table"):
            width = max(len(e) for e in self.edges)
            table = np.full((10, width), np.inf)
            for k, e in enumerate(self.edges):
                table[k, :len(e)] = e
            self._table = table
            self._counts = np.array([len(e) for e in self.edges], dtype=np.int64)
            self._radix = np.array(self.radix, dtype=np.int64)
        return self._table, self._counts, self._radix, self._signed

    def decode(self, state_id: int) -> list[int]:
        """The 10 levels of a state id (inverse of the mixed radix)."""
        if not 0 <= state_id < self.n_states:
            raise ValueError(f"state id {state_id} out of range [0, {self.n_states})")
        out = []
        for n in self.n_levels:
            out.append(state_id % n)
            state_id //= n
        return out

    def encode(self, levels) -> int:
        return int(sum(int(lv) * r for lv, r in zip(levels, self.radix)))

    def all_levels(self) -> np.ndarray:
        """``(n_states, 10)`` levels of every state id, in id order."""
        ids = np.arange(self.n_states)
        return np.stack([(ids // r) % n for r, n in zip(self.radix, self.n_levels)], axis=1)

    def centres(self) -> list[list[float]]:
        """Level centres per variable: midpoints between edges; the outer levels take the
        midpoint to the variable's bound (sonar range, ``max_goal_distance``, pi)."""
        bearing_lo = -math.pi if self._signed else 0.0
        bounds = [self.sonar_range] * 8 + [(0.0, self.max_goal_distance), (bearing_lo, math.pi)]
        out = []
        for e, (lo, hi) in zip(self.edges, bounds):
            pts = [lo] + list(e) + [hi]
            out.append([(a + b) / 2 for a, b in zip(pts, pts[1:])])
        return out

    def describe(self) -> dict:
        return {
            "name": self.cfg.name,
            "n_states": self.n_states,
            "n_levels": dict(zip(VARIABLES, self.n_levels)),
        }
