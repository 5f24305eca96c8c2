"""The oracle's route as waypoints: the upper bound of any planner on a maze.

``OracleRoutePolicy`` hands its controller the point ``spacing`` units ahead along the
oracle's cheapest path from the episode's start to its goal, and the goal itself at the end.
Its success separates what the low-level policy can do from what a learned route costs.
With ``avoid_hazards`` the route is the cheapest one that enters no hazard where one exists
(``HazardAverseCost``), the route a safety layer should be measured on: the cheapest route
itself may cut through a hazard when its penalty is smaller than the detour.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.oracle import CostOracle

AVOIDANCE_PENALTY = 1e4
"""Extra cost of a hazard entry on a hazard-averse route: above any route's cost, so a route
enters a hazard only where no other way exists."""


class HazardAverseCost(CostModel):
    """``base``'s costs plus ``AVOIDANCE_PENALTY`` on every step that enters a hazard."""

    def __init__(self, base: CostModel) -> None:
        self.base = base
        self.position_dims = base.position_dims
        self.time_cost = base.time_cost

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        entered = self.base.hazard_at(p_next) & ~self.base.hazard_at(p)
        return self.base.segment_cost(p, p_next) + AVOIDANCE_PENALTY * entered

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        return self.base.elevation_at(positions)

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        return self.base.hazard_at(positions)

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        return self.base.potential_at(positions)

    def describe(self) -> dict[str, Any]:
        return {**self.base.describe(), "avoidance_penalty": AVOIDANCE_PENALTY}


class OracleRoutePolicy:
    """Waypoints ``spacing`` ahead along the oracle's optimal path, followed by ``controller``."""

    def __init__(self, controller: Any, oracle: CostOracle, spacing: float = 1.5) -> None:
        if not spacing > 0:
            raise QPRLError(f"The oracle route's waypoint spacing must be > 0, got {spacing}.")
        self.controller, self.oracle, self.spacing = controller, oracle, float(spacing)
        self.name = f"{getattr(controller, 'name', type(controller).__name__)} + oracle route"
        for attr in ("obs_dim", "action_dim", "goal_dim", "action_space"):
            if hasattr(controller, attr):
                setattr(self, attr, getattr(controller, attr))
        self._routes: dict[int, tuple[Hashable, np.ndarray, np.ndarray, list[int]]] = {}
        """Per row of the batches ``act`` gets (a sub-env): goal, path, arc length, progress."""

    def begin_episodes(self, desired_goals: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Start afresh the given ``rows`` (sub-envs), or every row heading for one of
        ``desired_goals``."""
        if rows is not None:
            for row in np.atleast_1d(rows):
                self._routes.pop(int(row), None)
            return
        keys = {_key(goal) for goal in np.atleast_2d(desired_goals)}
        for row in [r for r, route in self._routes.items() if route[0] in keys]:
            del self._routes[row]

    def _target(self, row: int, xy: np.ndarray, goal: np.ndarray) -> np.ndarray:
        key = _key(goal)
        if row not in self._routes or self._routes[row][0] != key:
            path = self.oracle.optimal_path(xy, goal)
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
            self._routes[row] = (key, path, arc, [0])
        _, path, arc, progress = self._routes[row]
        ahead = np.arange(progress[0], len(path))
        nearest = int(ahead[np.argmin(np.linalg.norm(path[ahead] - xy, axis=1))])
        progress[0] = nearest  # never back along the path
        k = int(np.searchsorted(arc, arc[nearest] + self.spacing))
        return path[k] if k < len(path) - 1 else np.asarray(goal, dtype=np.float64)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float32))
        goals = np.atleast_2d(np.asarray(desired_goal, dtype=np.float32))
        targets = np.stack([self._target(row, o[:2].astype(np.float64), g) for row, (o, g) in
                            enumerate(zip(obs, goals, strict=True))]).astype(np.float32)
        actions = np.asarray(self.controller.act(obs, targets))
        return actions[0] if np.asarray(observation).ndim == 1 else actions


def _key(goal: np.ndarray) -> Hashable:
    return tuple(np.asarray(goal, dtype=np.float32).tolist())
