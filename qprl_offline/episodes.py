"""``EpisodeArrays``: one episode in Minari's layout, as collectors make it and storage writes it.

Kept below the data and family layers, so a family's collector builds episodes without
depending on how datasets are stored.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
from minari.data_collector import EpisodeBuffer

from qprl_offline.errors import QPRLError


@dataclasses.dataclass(frozen=True, repr=False)
class EpisodeArrays:
    """One episode in Minari's layout: T steps, T + 1 observations and infos.

    Observations are a dict of arrays (goal datasets) or one array. ``infos[0]`` is the
    reset (or continuation) info, ``infos[t + 1]`` the info of step t, so every info key
    lines up with the observations, as Minari's DataCollector records them.
    """

    observations: dict[str, np.ndarray] | np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    seed: int | None = None
    id: int | None = None

    def __post_init__(self) -> None:
        steps = len(self.rewards)
        if steps < 1:
            raise QPRLError("An episode needs at least one step; got an empty episode.")
        for name in ("actions", "terminations", "truncations"):
            if len(getattr(self, name)) != steps:
                raise QPRLError(
                    f"Episode {name} has length {len(getattr(self, name))} but rewards has "
                    f"{steps}; every per-step array needs one entry per step."
                )
        for key, arr in leaves(self.observations, "observations"):
            if len(arr) != steps + 1:
                raise QPRLError(
                    f"Episode {key} has length {len(arr)}; Minari needs T + 1 = {steps + 1} "
                    "observations (the first one and one after every step)."
                )
        for key, arr in leaves(self.infos, "infos"):
            if len(arr) != steps + 1:
                raise QPRLError(
                    f"Episode {key} has length {len(arr)}; infos need T + 1 = {steps + 1} "
                    "entries (the reset info and one per step) so that they line up."
                )

    def __len__(self) -> int:
        return len(self.rewards)

    def __repr__(self) -> str:
        obs = {k: (a.shape, str(a.dtype)) for k, a in leaves(self.observations, "obs")}
        return f"EpisodeArrays(id={self.id}, steps={len(self)}, observations={obs})"

    def to_buffer(self) -> EpisodeBuffer:
        """Minari's write-side container (EpisodeBuffer accepts whole arrays)."""
        return EpisodeBuffer(
            id=None,
            seed=self.seed,
            observations=self.observations,
            actions=np.asarray(self.actions),
            rewards=np.asarray(self.rewards, dtype=np.float64),
            terminations=np.asarray(self.terminations, dtype=bool),
            truncations=np.asarray(self.truncations, dtype=bool),
            infos=self.infos or None,
        )


def leaves(value: Any, prefix: str) -> Iterator[tuple[str, np.ndarray]]:
    """(name, array) of every array in a (nested) dict of arrays, or of one array."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            yield from leaves(v, f"{prefix}[{k!r}]")
    else:
        yield prefix, np.asarray(value)
