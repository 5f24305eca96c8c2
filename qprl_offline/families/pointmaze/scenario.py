"""Evaluating on PointMaze: tasks are maze cells, C* comes from the Dijkstra oracle on the
maze's free space, and the report draws trajectories and learned fields over the maze."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.pointmaze.diagnostics import model_diagnostics
from qprl_offline.families.pointmaze.expert import PointMazeExpert
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.families.pointmaze.oracle import CostOracle, OracleConfig
from qprl_offline.families.pointmaze.route import HazardAverseCost, OracleRoutePolicy


def maze_geometry(protocol: Protocol) -> MazeGeometry:
    """The maze a PointMaze protocol is for (its ``maze`` key)."""
    maze = protocol.options.get("maze")
    if maze is None:
        raise QPRLError(f"Protocol {protocol.name!r} ({protocol.family}) has no maze.")
    return MazeGeometry.from_map(maze)


class MazeScenario(Scenario):
    """PointMaze: reset cells, oracle C*, the D4RL waypoint expert, oracle diagnostics."""

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        self.geometry = _check_maze(protocol, env_kwargs, cost_model)
        self.oracle = CostOracle(
            self.geometry, cost_model,
            OracleConfig(resolution=int(protocol.option("oracle_resolution"))),
        )

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"reset_cell": np.array(task.start), "goal_cell": np.array(task.goal)}

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        return float(self.oracle.optimal_cost(start, goal, radius=radius))

    def expert(self) -> Any:
        return PointMazeExpert(self.geometry).noise_free()

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        out = model_diagnostics(policy, self.oracle, self.cost_model, obs_dim=obs_dim,
                                pairs=self.protocol.diagnostic_pairs, seed=self.protocol.seed)
        routes = self._planned_routes(policy)
        if routes:
            out.update(self._route_costs(routes))
        return out

    def _route_costs(self, routes: list[tuple[str, np.ndarray]]) -> dict[str, float]:
        """What each task's planned route costs before a controller follows it: its legs
        (start, waypoints, goal) priced by the oracle, against C* from start to goal, so 1 is
        a route along an optimal path. ``route_cost_ratio`` is the mean over the routes that
        arrive, ``route_arrivals`` their share (a route may never hand out the goal)."""
        ratios = []
        for task, (_, points) in zip(self.protocol.tasks, routes, strict=True):
            if not np.allclose(points[-1], self.geometry.cell_to_xy(np.array(task.goal))):
                continue
            legs = sum(self.oracle.optimal_cost(a, b)
                       for a, b in zip(points[:-1], points[1:], strict=True))
            ratios.append(legs / max(self.oracle.optimal_cost(points[0], points[-1]), 1e-12))
        out = {"route_arrivals": len(ratios) / len(routes)}
        if ratios:
            out["route_cost_ratio"] = float(np.mean(ratios))
            out["route_cost_ratio_max"] = float(np.max(ratios))
        return out

    def _planned_routes(self, policy: Any) -> list[tuple[str, np.ndarray]] | None:
        """Each task's route as a waypoint planner hands it out to an agent moved onto each
        waypoint in turn (None for a policy without ``waypoints``)."""
        waypoints = getattr(policy, "waypoints", None)
        if not callable(waypoints) or getattr(policy, "graph", None) is None:
            return None
        routes = []
        for task in self.protocol.tasks:
            start = self.geometry.cell_to_xy(np.array(task.start))
            goal = self.geometry.cell_to_xy(np.array(task.goal))
            policy.begin_episodes(goal[None])
            points, here = [start], start
            for _ in range(60):
                here = waypoints(np.array([[*here, 0.0, 0.0]]), goal[None])[0].astype(float)
                points.append(here)
                if np.allclose(here, goal):
                    break
            policy.begin_episodes(goal[None])
            routes.append((task.name, np.asarray(points)))
        return routes

    def route_policy(self, controller: Any, spacing: float, avoid_hazards: bool = False) -> Any:
        oracle = self.oracle
        if avoid_hazards:
            oracle = CostOracle(self.geometry, HazardAverseCost(self.cost_model),
                                self.oracle.config)
        policy = OracleRoutePolicy(controller, oracle, spacing)
        if avoid_hazards:
            policy.name += " (hazard-free)"
        return policy

    def figures(self, result: Any, policy: Any | None, out_dir: Path) -> dict[str, Path]:
        """Trajectories over the terrain, C* to the first goal, and Phi / d beside the truth."""
        from qprl_offline.families.pointmaze import figures as fig  # matplotlib: on demand

        cm, oracle, proto = self.cost_model, self.oracle, self.protocol
        paths: dict[str, Path] = {}
        title = f"{result.policy_name} on {proto.name}"
        paths["trajectories"] = fig.plot_trajectories(
            result.episodes, oracle, cm, out_dir / "trajectories.png", title=title,
            success_radius=proto.success_threshold,
        )
        cells = [t.goal for t in proto.tasks] or [e.goal_cell for e in result.episodes]
        goal_xy = self.geometry.cell_to_xy(cells[0]) if cells else None
        if goal_xy is not None:
            paths["optimal_cost"] = fig.plot_cost_to_goal(oracle, cm, goal_xy,
                                                          out_dir / "optimal_cost.png")
        planned = self._planned_routes(policy)
        if planned is not None:
            paths["planner"] = fig.plot_planned_routes(
                policy.graph.goal_values, planned, oracle, cm, out_dir / "planner.png",
                title=f"{result.policy_name}: landmarks and planned routes")
        if policy is not None:
            obs_dim = int(getattr(policy, "obs_dim", 0) or 4)
            if callable(getattr(policy, "potential", None)):
                paths["potential"] = fig.plot_potential(
                    policy, oracle, cm, out_dir / "potential.png", obs_dim=obs_dim,
                    spearman=result.diagnostics.get("potential_spearman"),
                )
            if callable(getattr(policy, "distance", None)) and goal_xy is not None:
                paths["distance"] = fig.plot_distance(policy, oracle, cm, goal_xy,
                                                      out_dir / "distance.png", obs_dim=obs_dim)
        return paths



def _check_maze(protocol: Protocol, env_kwargs: Mapping[str, Any] | None,
                cost_model: CostModel) -> MazeGeometry:
    geom = maze_geometry(protocol)
    if env_kwargs and "maze_map" in env_kwargs:
        env_geom = MazeGeometry.from_map(env_kwargs["maze_map"])
        if env_geom != geom:
            raise QPRLError(
                f"Protocol {protocol.name!r} is for the {geom!r} maze but the env (from the "
                f"dataset) uses {env_geom!r}. Pick the protocol of the dataset's maze."
            )
    cm_geom = getattr(cost_model, "geometry", None)
    if not isinstance(cm_geom, MazeGeometry):
        raise QPRLError(
            f"Protocol {protocol.name!r} is a PointMaze protocol but the cost model "
            f"{cost_model!r} is not defined on a maze. Evaluate with the cost model of the "
            "PointMaze dataset (e.g. datasets/costs/umaze-asym.yaml)."
        )
    if cm_geom != geom:
        raise QPRLError(
            f"Protocol {protocol.name!r} is for the {geom!r} maze but the cost model is "
            f"defined on {cm_geom!r}. Use the protocol that matches the cost model's maze."
        )
    return geom
