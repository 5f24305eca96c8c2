"""The GridWorld family: the paper's Asymmetric GridWorld (its Figure 4 and appendix B).

- ``geometry``: the map (walls, free cells, the four moves), the shipped 20x20 ``asym20``;
- ``terrain``: the height of each cell (a slope rising one unit per row towards row 0);
- ``env``: the gymnasium env ``qprl/AsymGridWorld-v0`` (``Discrete(4)`` actions, goal dicts);
- ``costs``: the per-move terrain cost (``type: grid_terrain``): 1 flat, 2 up, 0.5 down;
- ``oracle``: exact C* by Dijkstra on the grid graph, and its optimal policy;
- ``expert``, ``collect``, ``recipe``: the noisy shortest-path expert's goal segments;
- ``scenario``, ``diagnostics``: evaluation on cells against the exact oracle.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import (
    Family,
    Protocol,
    Scenario,
    Task,
    Worker,
    grid_cell,
)
from qprl_offline.families.gridworld import collect
from qprl_offline.families.gridworld.costs import GridTerrainCostModel, build_grid_cost
from qprl_offline.families.gridworld.env import DEFAULT_HORIZON, ENV_ID, register
from qprl_offline.families.gridworld.geometry import GridGeometry
from qprl_offline.families.gridworld.recipe import GridWorldRecipe
from qprl_offline.families.gridworld.scenario import GridScenario, grid_geometry
from qprl_offline.families.protocols import load_shipped_protocol, protocol_from_dict

SUCCESS_RADIUS = 0.5
"""Goal radius in cells: the agent must stand in the goal cell (neighbours are 1 away)."""


class GridWorldFamily(Family):
    name = "gridworld"
    recipe_type = GridWorldRecipe
    env_prefixes = ("qprl/AsymGridWorld",)
    cost_model_types = {GridTerrainCostModel.type_name: build_grid_cost}
    protocol_options = {"grid_map": "asym20"}
    """The map (a standard name or rows) the tasks' cells refer to."""
    goal_radius = SUCCESS_RADIUS
    algorithm_name = "qprl-offline GridExpert (epsilon-greedy shortest paths, D4RL style)"
    summary_note = "C* the exact optimal cost (Dijkstra on the grid); Cost / C* is 1.0 at best"

    # ----- environments and datasets --------------------------------------------------

    def register_envs(self) -> None:
        register()

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return collect.make_collection_env(env_id, env_kwargs, max_episode_steps)

    def worker(self) -> Worker:
        return collect.run_job

    def env_kwargs(self, recipe: Any) -> dict[str, Any]:
        return {"grid_map": recipe.geometry.to_list()}

    def description(self, recipe: Any) -> str:
        return collect.description(recipe)

    def check_relabel(self, cost_model: CostModel, metadata: Mapping[str, Any],
                      dataset_id: str) -> None:
        grid_map = (metadata.get("env_kwargs") or {}).get("grid_map")
        if not isinstance(cost_model, GridTerrainCostModel) or grid_map is None:
            return
        data_geometry = GridGeometry.from_map(grid_map)
        if data_geometry != cost_model.geometry:
            raise QPRLError(
                f"The cost model's map ({cost_model.geometry!r}) differs from the map "
                f"{dataset_id!r} was collected on ({json.dumps(data_geometry.to_list())}). Use "
                "a cost config whose grid_map is that map (datasets/costs/gridworld-*.yaml "
                "for asym20)."
            )

    # ----- evaluation -----------------------------------------------------------------

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        return grid_cell(value, what)

    def check_protocol(self, protocol: Protocol, where: str) -> None:
        geometry = grid_geometry(protocol)  # raises QPRLError for a bad name or rows
        for t in protocol.tasks:
            for what, cell in (("start", t.start), ("goal", t.goal)):
                if not bool(geometry.is_free(cell)):
                    free = [list(map(int, c)) for c in geometry.cells[:4]]
                    place = "a wall" if bool(geometry.in_bounds(cell)) else "off the map"
                    raise QPRLError(
                        f"Protocol{where}: task {t.name!r} {what} cell {list(cell)} is {place} "
                        f"of the {geometry.rows}x{geometry.cols} map; pick a free ('.') cell, "
                        f"e.g. one of {free}."
                    )
            if t.start == t.goal:
                raise QPRLError(f"Protocol{where}: task {t.name!r} has the same start and goal "
                                f"cell {list(t.start)}; a task must move.")

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        """Distinct free start and goal cells, uniformly."""
        rng = protocol.random_rng()
        cells = grid_geometry(protocol).cells
        out = []
        for k in range(count):
            i, j = rng.choice(len(cells), size=2, replace=False)
            out.append(Task(f"random-{k:03d}", tuple(map(int, cells[i])),
                            tuple(map(int, cells[j]))))
        return out

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        """The shipped protocol on the standard map; random goals over a custom one."""
        geometry = GridGeometry.from_map(env_kwargs.get("grid_map", "asym20"))
        if geometry.name is not None:
            proto = load_shipped_protocol("gridworld")
            if proto is not None:
                return proto if not env_id or proto.env_id == env_id else (
                    proto.with_overrides(env_id=env_id))
        return protocol_from_dict({
            "name": "random-goals", "family": self.name, "env_id": env_id or ENV_ID,
            "grid_map": geometry.to_list(), "random_goals": 20,
            "max_episode_steps": max(DEFAULT_HORIZON, 4 * len(geometry.cells)),
        })

    def eval_env_kwargs(self, env_kwargs: Mapping[str, Any] | None,
                        protocol: Protocol) -> dict[str, Any]:
        out = super().eval_env_kwargs(env_kwargs, protocol)
        out.setdefault("grid_map", grid_geometry(protocol).to_list())
        return out

    def env_kwargs_of_cost(self, cost_model: CostModel) -> dict[str, Any]:
        if isinstance(cost_model, GridTerrainCostModel):
            return {"grid_map": cost_model.geometry.to_list()}
        return {}

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return GridScenario(protocol, cost_model, env_id, env_kwargs)


FAMILY = GridWorldFamily()
"""The GridWorld family, as the registry knows it."""
