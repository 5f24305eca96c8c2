"""The PointMaze family: gymnasium-robotics PointMaze with terrain costs and hazard cells.

- ``geometry``: maze cells <-> MuJoCo coordinates, the standard maps;
- ``oracle``: exact optimal costs by Dijkstra over the free space (C* of every table);
- ``expert``, ``collect``, ``recipe``: the D4RL Maze2D collection;
- ``costs``: the terrain cost model (``type: terrain``);
- ``scenario``, ``diagnostics``, ``figures``: evaluation on maze cells against the oracle.

D4RL maze2d files are imported by ``qprl_offline.data.d4rl``, which writes datasets.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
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
from qprl_offline.families.pointmaze import collect
from qprl_offline.families.pointmaze.costs import TerrainCostModel, build_terrain_model
from qprl_offline.families.pointmaze.geometry import STANDARD_ENV_IDS, STANDARD_MAPS, MazeGeometry
from qprl_offline.families.pointmaze.recipe import PointMazeRecipe
from qprl_offline.families.pointmaze.scenario import MazeScenario, maze_geometry
from qprl_offline.families.protocols import load_shipped_protocol, protocol_from_dict

SUCCESS_RADIUS = collect.SUCCESS_RADIUS


def standard_maze_name(maze_map: Sequence[Sequence[object]] | str | None) -> str | None:
    """The standard name (umaze, medium, large) of a map, or None for a custom one."""
    if maze_map is None:
        return None
    geom = MazeGeometry.from_map(maze_map)
    for name in STANDARD_MAPS:
        if geom == MazeGeometry.from_map(name):
            return name
    return None


class PointMazeFamily(Family):
    name = "pointmaze"
    recipe_type = PointMazeRecipe
    env_prefixes = ("PointMaze",)
    cost_model_types = {TerrainCostModel.type_name: build_terrain_model}
    protocol_options = {"maze": None, "oracle_resolution": 9}
    """The maze (a standard name or rows), and the oracle's grid nodes per cell side (odd, so
    cell centres are nodes)."""
    goal_radius = SUCCESS_RADIUS
    algorithm_name = "qprl-offline PointMazeExpert (waypoint PD, D4RL Maze2D recipe)"
    summary_note = "C* the oracle's optimal cost to the goal region; Cost / C* is 1.0 at best"

    # ----- environments and datasets --------------------------------------------------

    def register_envs(self) -> None:
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return collect.make_collection_env(env_id, env_kwargs, max_episode_steps)

    def worker(self) -> Worker:
        return collect.run_job

    def env_kwargs(self, recipe: Any) -> dict[str, Any]:
        return collect.pointmaze_env_kwargs(recipe.geometry)

    def description(self, recipe: Any) -> str:
        return collect.description(recipe)

    def check_relabel(self, cost_model: CostModel, metadata: Mapping[str, Any],
                      dataset_id: str) -> None:
        geometry = getattr(cost_model, "geometry", None)
        maze_map = (metadata.get("env_kwargs") or {}).get("maze_map")
        if not isinstance(geometry, MazeGeometry) or maze_map is None:
            return
        try:
            data_geometry = MazeGeometry.from_map(maze_map, scaling=geometry.scaling)
        except QPRLError:
            return
        if data_geometry != geometry:
            raise QPRLError(
                f"The cost model's maze ({geometry!r}) differs from the maze {dataset_id!r} was "
                f"collected in ({json.dumps(data_geometry.to_list())}). Use the cost config "
                "made for that maze (datasets/costs/<maze>-asym.yaml or -sym.yaml)."
            )

    # ----- evaluation -----------------------------------------------------------------

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        return grid_cell(value, what)

    def check_protocol(self, protocol: Protocol, where: str) -> None:
        if protocol.options.get("maze") is None:
            raise QPRLError(f"Protocol{where} lacks required key(s) ['maze'].")
        resolution = protocol.options.get("oracle_resolution")
        if not isinstance(resolution, int) or isinstance(resolution, bool) or resolution < 1:
            raise QPRLError(f"Protocol{where}: oracle_resolution must be an integer >= 1, got "
                            f"{resolution!r}.")
        geom = maze_geometry(protocol)  # raises QPRLError for a bad map name or maze_map
        for t in protocol.tasks:
            for what, cell in (("start", t.start), ("goal", t.goal)):
                if not bool(geom.in_bounds(cell)):
                    raise QPRLError(
                        f"Protocol{where}: task {t.name!r} {what} cell {list(cell)} lies outside "
                        f"the {geom.rows}x{geom.cols} maze; rows run 0..{geom.rows - 1}, columns "
                        f"0..{geom.cols - 1}."
                    )
                if not bool(geom.is_free(cell)):
                    free = [list(map(int, c)) for c in geom.free_cells()[:6]]
                    raise QPRLError(
                        f"Protocol{where}: task {t.name!r} {what} cell {list(cell)} is a wall. "
                        f"Pick a free cell (value 0 in the maze map), e.g. one of {free}."
                    )
            if t.start == t.goal:
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} has the same start and goal cell "
                    f"{list(t.start)}; a task must move."
                )

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        """Distinct free start and goal cells."""
        rng = protocol.random_rng()
        free = maze_geometry(protocol).free_cells()
        out = []
        for k in range(count):
            i, j = rng.choice(len(free), size=2, replace=False)
            out.append(Task(f"random-{k:03d}", tuple(map(int, free[i])), tuple(map(int, free[j]))))
        return out

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        """The shipped protocol of a standard map; for a custom map, random goals over it."""
        maze_map = env_kwargs.get("maze_map")
        name = standard_maze_name(maze_map)
        if name is None and maze_map is None:
            name = next((k for k, std_id in STANDARD_ENV_IDS.items() if env_id == std_id), None)
        if name is not None:
            proto = load_shipped_protocol(f"pointmaze-{name}")
            if proto is not None:
                return proto if not env_id or proto.env_id == env_id else (
                    proto.with_overrides(env_id=env_id))
        if maze_map is None:
            return None
        geom = MazeGeometry.from_map(maze_map)
        return protocol_from_dict({
            "name": "random-goals", "family": self.name,
            "env_id": env_id or STANDARD_ENV_IDS["umaze"],  # maze_map overrides its map
            "maze": geom.describe_map(), "random_goals": 20,
            "max_episode_steps": max(300, 50 * (geom.rows + geom.cols)),
        })

    def eval_env_kwargs(self, env_kwargs: Mapping[str, Any] | None,
                        protocol: Protocol) -> dict[str, Any]:
        """One fixed goal per episode (no continuing task, no goal resampling)."""
        out = super().eval_env_kwargs(env_kwargs, protocol)
        out.update(continuing_task=False, reset_target=False)
        out.setdefault("maze_map", maze_geometry(protocol).to_list())
        return out

    def env_kwargs_of_cost(self, cost_model: CostModel) -> dict[str, Any]:
        geometry = getattr(cost_model, "geometry", None)
        return geometry.env_kwargs() if isinstance(geometry, MazeGeometry) else {}

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return MazeScenario(protocol, cost_model, env_id, env_kwargs)


FAMILY = PointMazeFamily()
"""The PointMaze family, as the registry knows it."""
