"""Drawing worlds, robots and paths with matplotlib (Agg, no display needed).

``draw_world`` puts a world on an axes; ``render_state`` is the env's ``rgb_array`` frame;
``render_world_png`` is ``qann world render``. The report's trajectory figures reuse
``draw_world``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

OBSTACLE = "#5b6770"
GOAL = "#2a9d47"
START = "#1f5fbf"
ROBOT = "#e07b24"


def _figure(size, dpi: int = 80, inches: float = 6.0):
    from matplotlib.figure import Figure

    w, h = size
    fig = Figure(figsize=(inches, inches * h / w), dpi=dpi)
    ax = fig.add_axes([0.09, 0.08, 0.88, 0.87])
    return fig, ax


def draw_world(ax, world, show_tasks: bool = True) -> None:
    from matplotlib import patches

    w, h = world.size
    ax.add_patch(patches.Rectangle((0, 0), w, h, fill=False, lw=2.5, ec="black"))
    for ob in world.obstacles:
        if ob.type == "circle":
            ax.add_patch(patches.Circle(ob.center, ob.radius, fc=OBSTACLE, ec="none"))
        else:
            ax.add_patch(patches.Polygon(ob.vertices(), closed=True, fc=OBSTACLE, ec="none"))
    if show_tasks:
        for i, t in enumerate(world.tasks):
            ax.plot(*t.start, "o", color=START, ms=5)
            ax.annotate("", xy=(t.start[0] + 0.4 * math.cos(t.heading), t.start[1] + 0.4 * math.sin(t.heading)),
                        xytext=t.start, arrowprops=dict(arrowstyle="->", color=START, lw=1))
            ax.plot(*t.goal, "*", color=GOAL, ms=12)
            ax.annotate(str(i), t.start, textcoords="offset points", xytext=(4, 4), fontsize=7, color=START)
    ax.set_xlim(-0.2, w + 0.2)
    ax.set_ylim(-0.2, h + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _to_rgb(fig) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def render_state(env) -> np.ndarray:
    """An RGB frame of the env: world, trail, goal, sonar beams, robot and heading."""
    from matplotlib import patches

    fig, ax = _figure(env.world.size)
    draw_world(ax, env.world, show_tasks=False)
    ax.add_patch(patches.Circle(env.goal, env.cfg.goal_radius, fc=GOAL, alpha=0.3, ec=GOAL))
    ax.plot(*env.goal, "*", color=GOAL, ms=12)
    trail = np.array(env.trail)
    ax.plot(trail[:, 0], trail[:, 1], "-", color=ROBOT, lw=1.2)
    r = env.radius
    for mount, d in zip(env.sonar.mount, env.sonar_ranges):
        a = env.heading + mount
        ox, oy = env.x + r * math.cos(a), env.y + r * math.sin(a)
        ax.plot([ox, ox + d * math.cos(a)], [oy, oy + d * math.sin(a)], "-", color="#c0392b", lw=0.6, alpha=0.7)
    ax.add_patch(patches.Circle((env.x, env.y), r, fc=ROBOT, ec="black", lw=0.8))
    ax.plot([env.x, env.x + r * math.cos(env.heading)], [env.y, env.y + r * math.sin(env.heading)], "k-", lw=1.5)
    ax.set_title(f"step {env.steps}  d_rg {env.goal_distance:.2f} m  path {env.path_length:.2f} m", fontsize=9)
    return _to_rgb(fig)


def render_world_png(world, out: str | Path, robot_radius: float = 0.25, with_paths: bool = True,
                     title: str | None = None) -> None:
    """The world, its tasks and (optionally) each task's optimal path, saved atomically as PNG."""
    from ..core.io import atomic_path

    fig, ax = _figure(world.size, dpi=100)
    draw_world(ax, world)
    if with_paths and world.tasks:
        from ..worlds.planners import VisibilityGraphPlanner

        planner = VisibilityGraphPlanner(world, robot_radius)
        for t in world.tasks:
            res = planner.plan(t.start, t.goal)
            if res.reachable:
                p = np.array(res.waypoints)
                ax.plot(p[:, 0], p[:, 1], "--", color=GOAL, lw=1, alpha=0.8)
    if title:
        ax.set_title(title, fontsize=9)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png")
