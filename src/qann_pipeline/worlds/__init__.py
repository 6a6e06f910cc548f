"""Worlds: the model (:mod:`.model`), the ``qann-world/1`` file format and its validation
(:mod:`.fileformat`), a seeded generator (:mod:`.generator`) and the pipeline's splits
(:mod:`.splits`), the structured family, ROS map import, the geometry and the shortest-path
planner (:mod:`.planners`). The model, the format and the splits are importable from here."""

from .fileformat import (
    SCHEMA,
    WorldError,
    WorldLimits,
    load_world,
    parse_world,
    save_world,
    world_files,
    world_from_json,
    world_problems,
)
from .generator import GenerationError, GeneratorConfig, ShapeMix, generate_world
from .model import (
    CLEARANCE_MARGIN,
    DEFAULT_ROBOT_RADIUS,
    Circle,
    Obstacle,
    Polygon,
    Rect,
    Task,
    World,
    task_cycle,
)
from .splits import (
    FAMILIES,
    SPLITS,
    SplitConfig,
    WorldsConfig,
    family_kind,
    generate_split,
    load_split,
    split_rng,
    split_summary,
)

__all__ = [
    "CLEARANCE_MARGIN", "DEFAULT_ROBOT_RADIUS", "FAMILIES", "SCHEMA", "SPLITS", "Circle", "GenerationError", "GeneratorConfig",
    "Obstacle", "Polygon", "Rect", "ShapeMix", "SplitConfig", "Task", "World", "WorldError", "WorldLimits", "WorldsConfig",
    "family_kind", "generate_split", "generate_world", "load_split", "load_world", "parse_world", "save_world", "split_rng",
    "split_summary", "task_cycle", "world_files", "world_from_json", "world_problems",
]
