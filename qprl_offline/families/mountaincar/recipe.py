"""The MountainCar recipe: the shared recipe keys plus the energy-pumping expert."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from qprl_offline.families.base import RecipeBase
from qprl_offline.families.mountaincar.expert import MountainCarExpertConfig


@dataclass(frozen=True)
class MountainCarRecipe(RecipeBase):
    """How to build one MountainCar dataset (either action space) with the noisy expert."""

    family: ClassVar[str] = "mountaincar"
    controller_type: ClassVar[type] = MountainCarExpertConfig

    env_id: str = "MountainCar-v0"
    """MountainCar-v0 (Discrete(3) actions) or MountainCarContinuous-v0 (Box(1))."""
    total_steps: int = 200_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 400
    """Longest goal segment (the noisy expert pumping on descents only needs up to ~380)."""
    controller: MountainCarExpertConfig = field(default_factory=MountainCarExpertConfig)
    """Energy margin and noise of the expert."""
