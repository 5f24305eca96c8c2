"""Evaluating on the GridWorld: tasks are cells, C* is the exact Dijkstra optimum under the
evaluation's cost model, and the reference expert is that optimum's own policy."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.gridworld.costs import GridTerrainCostModel
from qprl_offline.families.gridworld.diagnostics import model_diagnostics
from qprl_offline.families.gridworld.expert import GridExpert, GridExpertConfig
from qprl_offline.families.gridworld.geometry import GridGeometry
from qprl_offline.families.gridworld.oracle import GridOracle


def grid_geometry(protocol: Protocol) -> GridGeometry:
    """The map a GridWorld protocol is for (its ``grid_map`` key)."""
    return GridGeometry.from_map(protocol.option("grid_map"))


class GridScenario(Scenario):
    """GridWorld: reset cells, exact C*, the optimal policy as the expert, exact diagnostics."""

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        self.geometry = _check_grid(protocol, env_kwargs, cost_model)
        self.oracle = GridOracle(self.geometry, cost_model)

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"reset_cell": np.array(task.start), "goal_cell": np.array(task.goal)}

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        return self.oracle.optimal_cost(start, goal, radius=radius)

    def expert(self) -> GridExpert:
        """The oracle's optimal policy, noise-free: cost / C* is exactly 1 on every task."""
        return GridExpert(self.oracle, GridExpertConfig(epsilon=0.0))

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        return model_diagnostics(policy, self.oracle, self.cost_model, obs_dim=obs_dim,
                                 pairs=self.protocol.diagnostic_pairs, seed=self.protocol.seed)


def _check_grid(protocol: Protocol, env_kwargs: Mapping[str, Any] | None,
                cost_model: CostModel) -> GridGeometry:
    geometry = grid_geometry(protocol)
    if env_kwargs and "grid_map" in env_kwargs:
        env_geometry = GridGeometry.from_map(env_kwargs["grid_map"])
        if env_geometry != geometry:
            raise QPRLError(
                f"Protocol {protocol.name!r} is for the {geometry!r} map but the env (from the "
                f"dataset) uses {env_geometry!r}. Pick the protocol of the dataset's map."
            )
    if not isinstance(cost_model, GridTerrainCostModel):
        raise QPRLError(
            f"Protocol {protocol.name!r} is a GridWorld protocol but the cost model "
            f"{cost_model!r} is not a GridWorld one. Evaluate with the cost model of the "
            "GridWorld dataset (e.g. datasets/costs/gridworld-asym.yaml)."
        )
    if cost_model.geometry != geometry:
        raise QPRLError(
            f"Protocol {protocol.name!r} is for the {geometry!r} map but the cost model is "
            f"defined on {cost_model.geometry!r}. Use the protocol that matches the cost "
            "model's grid_map."
        )
    return geometry
