"""The LunarLander recipe: the shared recipe keys, the action space and the expert's noise."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from qprl_offline.errors import QPRLError
from qprl_offline.families.base import RecipeBase
from qprl_offline.families.lunarlander.expert import LunarLanderExpertConfig


@dataclass(frozen=True)
class LunarLanderRecipe(RecipeBase):
    """How to build one LunarLander dataset with the noisy heuristic expert."""

    family: ClassVar[str] = "lunarlander"
    controller_type: ClassVar[type] = LunarLanderExpertConfig

    env_id: str = "LunarLander-v3"
    """gymnasium's LunarLander id."""
    continuous: bool = False
    """Continuous actions (Box(2): main, lateral throttle) instead of the 4 discrete ones; the
    env kwarg of the same name."""
    total_steps: int = 1_000_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 1000
    """Longest landing attempt (LunarLander-v3's own limit)."""
    controller: LunarLanderExpertConfig = field(default_factory=LunarLanderExpertConfig)
    """Noise of the heuristic expert (epsilon for discrete, a std for continuous actions)."""

    @classmethod
    def parse_keys(cls, data: Mapping[str, Any]) -> dict[str, Any]:
        if "continuous" not in data:
            return {}
        if not isinstance(data["continuous"], bool):
            raise QPRLError(f"'continuous' must be true or false, got {data['continuous']!r}.")
        return {"continuous": data["continuous"]}
