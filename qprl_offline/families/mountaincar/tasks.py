"""MountainCar tasks: where an episode starts and which position it must reach.

A task's start is a position at rest and its goal a target position (see ``goals`` for the
success rule). Random tasks, for collection and for protocols' random-goals mode, draw both
uniformly: starts in :data:`START_RANGE` (left of the right crest, so no start rolls into
the right wall), targets in :data:`TARGET_RANGE` (whose goal windows lie on the track), at
least ``min_gap`` apart so that no task is solved at its start.
"""

from __future__ import annotations

import numpy as np

from qprl_offline.families.mountaincar.track import MAX_POSITION, MIN_POSITION

START_RANGE = (MIN_POSITION, 0.5)
"""Where random tasks start (at rest): the left wall to just before the right crest."""
TARGET_RANGE = (MIN_POSITION + 0.05, MAX_POSITION - 0.05)
"""Where random targets lie: every point of the track a 0.05 window fits around."""


def draw_target(rng: np.random.Generator, position: float, min_gap: float) -> float:
    """A uniform target in TARGET_RANGE farther than ``min_gap`` from ``position``."""
    while True:
        target = float(rng.uniform(*TARGET_RANGE))
        if abs(target - position) > min_gap:
            return target


def draw_task(rng: np.random.Generator, min_gap: float) -> tuple[float, float]:
    """(start position, target): uniform in their ranges, farther apart than ``min_gap``."""
    start = float(rng.uniform(*START_RANGE))
    return start, draw_target(rng, start, min_gap)
