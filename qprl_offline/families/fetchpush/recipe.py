"""The FetchPush recipe: the shared recipe keys plus the scripted pushing expert."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from qprl_offline.families.base import RecipeBase
from qprl_offline.families.fetchpush.expert import FetchPushExpertConfig


@dataclass(frozen=True)
class FetchPushRecipe(RecipeBase):
    """How to build one FetchPush dataset with the scripted pushing expert."""

    family: ClassVar[str] = "fetchpush"
    controller_type: ClassVar[type] = FetchPushExpertConfig

    env_id: str = "FetchPush-v4"
    """gymnasium-robotics FetchPush id (FetchPush-v4, or FetchPushDense-v4 for dense rewards)."""
    total_steps: int = 500_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 50
    """Length of every episode (one env reset each, truncated at the end; the env id's
    default is 50). Only the last episode of a worker's share may be shorter."""
    eval_max_episode_steps: int = 0
    """Eval env horizon stored in the dataset; 0 = max_episode_steps."""
    controller: FetchPushExpertConfig = field(default_factory=FetchPushExpertConfig)
    """Gains, line-up geometry, action noise and random-episode share of the expert."""
