"""The PointMaze recipe: the shared recipe keys plus the maze and the D4RL waypoint expert."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from qprl_offline.families.base import RecipeBase
from qprl_offline.families.pointmaze.expert import ExpertConfig
from qprl_offline.families.pointmaze.geometry import STANDARD_ENV_IDS, MazeGeometry

EVAL_HORIZONS: dict[str, int] = {"umaze": 300, "medium": 600, "large": 800, "giant": 1000}
"""Eval env episode lengths of Minari's D4RL PointMaze datasets, per standard map (giant:
OGBench's pointmaze-giant limit)."""
DEFAULT_EVAL_HORIZON = 800
"""Eval episode length for custom maps."""


@dataclass(frozen=True)
class PointMazeRecipe(RecipeBase):
    """How to build one PointMaze dataset with the scripted D4RL Maze2D expert."""

    family: ClassVar[str] = "pointmaze"
    controller_type: ClassVar[type] = ExpertConfig

    maze_map: str | tuple[tuple[int, ...], ...] = "umaze"
    """Standard map name (umaze, medium, large) or rows of 0 (free) / 1 (wall)."""
    env_id: str = ""
    """gymnasium-robotics PointMaze id; empty = the standard id for the map (UMaze for custom)."""
    total_steps: int = 1_000_000
    """Environment steps in total (D4RL Maze2D size); ``--steps`` overrides."""
    max_episode_steps: int = 1000
    """Cap on one goal segment: an episode is truncated there if the goal is not reached."""
    eval_max_episode_steps: int = 0
    """Eval env horizon stored in the dataset; 0 = Minari's D4RL value (300/600/800)."""
    controller: ExpertConfig = field(default_factory=ExpertConfig)
    """PD gains, action noise and waypoint tolerance of the expert."""

    @classmethod
    def parse_keys(cls, data: Mapping[str, Any]) -> dict[str, Any]:
        if "maze_map" not in data:
            return {}
        raw = data["maze_map"]
        geometry = MazeGeometry.from_map(raw)  # validates names and lists alike
        return {"maze_map": geometry.name if isinstance(raw, str) else tuple(
            tuple(r) for r in geometry.to_list())}

    @property
    def geometry(self) -> MazeGeometry:
        return MazeGeometry.from_map(
            self.maze_map if isinstance(self.maze_map, str) else [list(r) for r in self.maze_map]
        )

    @property
    def resolved_env_id(self) -> str:
        if self.env_id:
            return self.env_id
        if isinstance(self.maze_map, str):
            return STANDARD_ENV_IDS[self.maze_map]
        return STANDARD_ENV_IDS["umaze"]

    @property
    def eval_horizon(self) -> int:
        if self.eval_max_episode_steps:
            return self.eval_max_episode_steps
        if isinstance(self.maze_map, str):
            return EVAL_HORIZONS.get(self.maze_map, DEFAULT_EVAL_HORIZON)
        return DEFAULT_EVAL_HORIZON
