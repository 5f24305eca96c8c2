"""The GridWorld recipe: the shared recipe keys plus the map and the noisy expert."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from qprl_offline.families.base import RecipeBase
from qprl_offline.families.gridworld.env import DEFAULT_HORIZON, ENV_ID
from qprl_offline.families.gridworld.expert import GridExpertConfig
from qprl_offline.families.gridworld.geometry import GridGeometry


@dataclass(frozen=True)
class GridWorldRecipe(RecipeBase):
    """How to build one GridWorld dataset with the noisy shortest-path expert."""

    family: ClassVar[str] = "gridworld"
    controller_type: ClassVar[type] = GridExpertConfig

    grid_map: str | tuple[str, ...] = "asym20"
    """Standard map name (asym20) or the map's rows ('.' free, '#' wall)."""
    env_id: str = ENV_ID
    """The GridWorld env id."""
    total_steps: int = 200_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 300
    """Cap on one goal segment: an episode is truncated there if the goal is not reached."""
    eval_max_episode_steps: int = DEFAULT_HORIZON
    """Eval env horizon stored in the dataset."""
    controller: GridExpertConfig = field(default_factory=GridExpertConfig)
    """The expert's random-action probability."""

    @classmethod
    def parse_keys(cls, data: Mapping[str, Any]) -> dict[str, Any]:
        if "grid_map" not in data:
            return {}
        raw = data["grid_map"]
        geometry = GridGeometry.from_map(raw)  # validates names and rows alike
        return {"grid_map": raw if isinstance(raw, str) else tuple(geometry.to_list())}

    @property
    def geometry(self) -> GridGeometry:
        grid_map = self.grid_map
        return GridGeometry.from_map(grid_map if isinstance(grid_map, str) else list(grid_map))
