"""`GoalBatch`: the one typed container every learner trains on.

Shapes and dtypes are checked once, when a batch is built, so a loss never has to guess
what it was given and a wrong shape fails where it was made, not three modules later.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

# field -> (number of dims, "obs" | "act" | None for the trailing dim, dtype)
_SPEC: dict[str, tuple[int, str | None, torch.dtype]] = {
    "observations": (2, "obs", torch.float32),
    "actions": (2, "act", torch.float32),
    "next_observations": (2, "obs", torch.float32),
    "costs": (1, None, torch.float32),
    "goals": (2, "obs", torch.float32),
    "goal_costs": (1, None, torch.float32),
    "goal_in_trajectory": (1, None, torch.bool),
    "random_goals": (2, "obs", torch.float32),
    "actor_goals": (2, "obs", torch.float32),
    "hazard_entries": (1, None, torch.bool),
}
_OPTIONAL = frozenset({"actor_goals", "hazard_entries"})
"""Fields that may be None (no actor goals of its own; data without hazard flags)."""


@dataclasses.dataclass(frozen=True, repr=False)
class GoalBatch:
    """A batch of transitions with relabelled goals; all goals are lifted to observation space.

    Attributes:
        observations: (B, obs_dim) states s.
        actions: (B, act_dim) logged actions a.
        next_observations: (B, obs_dim) successor states s'.
        costs: (B,) step cost c(s, a, s') > 0.
        goals: (B, obs_dim) goal states from the current/future/random mixture, lifted.
        goal_costs: (B,) observed trajectory cost from s to the goal (0 where not in trajectory).
        goal_in_trajectory: (B,) bool, True where the goal lies later in s's own episode, so
            goal_costs is an upper bound on the optimal cost from s to the goal.
        random_goals: (B, obs_dim) uniformly random dataset states, lifted (global push).
        actor_goals: (B, obs_dim) goals the actor trains on (future goals of s's own
            trajectory), lifted; None when the actor trains on ``goals``.
        hazard_entries: (B,) bool, whether s -> s' entered a hazard (a constraint violation);
            None where the batch carries no hazard flags.
    """

    observations: torch.Tensor
    actions: torch.Tensor
    next_observations: torch.Tensor
    costs: torch.Tensor
    goals: torch.Tensor
    goal_costs: torch.Tensor
    goal_in_trajectory: torch.Tensor
    random_goals: torch.Tensor
    actor_goals: torch.Tensor | None = None
    hazard_entries: torch.Tensor | None = None

    def __post_init__(self) -> None:
        batch_size: int | None = None
        dims: dict[str, int] = {}
        for name, (ndim, dim_key, dtype) in _SPEC.items():
            value = getattr(self, name)
            if value is None and name in _OPTIONAL:
                continue
            if not isinstance(value, torch.Tensor):
                raise ValueError(
                    f"GoalBatch.{name} must be a torch.Tensor, got {type(value).__name__}."
                )
            if value.ndim != ndim:
                raise ValueError(
                    f"GoalBatch.{name} must have {ndim} dims, got shape {tuple(value.shape)}."
                )
            if value.dtype != dtype:
                raise ValueError(f"GoalBatch.{name} must be {dtype}, got {value.dtype}.")
            if batch_size is None:
                batch_size = value.shape[0]
            elif value.shape[0] != batch_size:
                raise ValueError(
                    f"GoalBatch.{name} has batch size {value.shape[0]}, expected {batch_size} "
                    "(the batch size of 'observations')."
                )
            if dim_key is not None:
                expected = dims.setdefault(dim_key, value.shape[1])
                if value.shape[1] != expected:
                    raise ValueError(
                        f"GoalBatch.{name} has trailing dim {value.shape[1]}, expected {expected} "
                        f"(the {dim_key}_dim of 'observations'/'actions')."
                    )
        device = self.observations.device
        for name in self._present():
            if getattr(self, name).device != device:
                raise ValueError(
                    f"GoalBatch.{name} is on {getattr(self, name).device}, the rest on {device}."
                )

    def _present(self) -> list[str]:
        return [name for name in _SPEC if getattr(self, name) is not None]

    @property
    def policy_goals(self) -> torch.Tensor:
        """The goals the actor trains on: ``actor_goals`` where the batch has them."""
        return self.goals if self.actor_goals is None else self.actor_goals

    @property
    def batch_size(self) -> int:
        return int(self.observations.shape[0])

    @property
    def obs_dim(self) -> int:
        return int(self.observations.shape[1])

    @property
    def action_dim(self) -> int:
        return int(self.actions.shape[1])

    @property
    def device(self) -> torch.device:
        return self.observations.device

    def to(self, device: torch.device | str, non_blocking: bool = False) -> GoalBatch:
        """A copy on `device`; Lightning's batch transfer calls this."""
        return GoalBatch(**{name: getattr(self, name).to(device, non_blocking=non_blocking)
                            for name in self._present()})

    @classmethod
    def from_numpy(cls, arrays: Mapping[str, Any]) -> GoalBatch:
        """Build from a dict of numpy arrays (as `GoalSampler.sample` returns), without copying
        where the dtype already matches. Keys beyond the batch fields are an error."""
        missing = [name for name in _SPEC if name not in arrays and name not in _OPTIONAL]
        extra = [name for name in arrays if name not in _SPEC]
        if missing or extra:
            raise ValueError(
                f"GoalBatch.from_numpy: missing fields {missing}, unknown fields {extra}."
            )
        tensors = {}
        for name, (_, _, dtype) in _SPEC.items():
            if name not in arrays:
                continue
            np_dtype = np.bool_ if dtype == torch.bool else np.float32
            tensors[name] = torch.from_numpy(np.ascontiguousarray(arrays[name], dtype=np_dtype))
        return cls(**tensors)

    def __repr__(self) -> str:
        parts = [
            f"{name}={tuple(getattr(self, name).shape)}{_short_dtype(getattr(self, name))}"
            for name in self._present()
        ]
        return f"GoalBatch(device={self.device}, " + ", ".join(parts) + ")"


def _short_dtype(t: torch.Tensor) -> str:
    return "" if t.dtype == torch.float32 else f":{str(t.dtype).removeprefix('torch.')}"


GOAL_BATCH_FIELDS: tuple[str, ...] = tuple(name for name in _SPEC if name not in _OPTIONAL)
"""The field names every `GoalBatch` has, in order (``actor_goals`` and ``hazard_entries``
are optional)."""
