"""What each env family brings to evaluation, behind one interface the evaluator uses.

The evaluator's episode loop, metrics and reports are family-free. A ``Scenario`` supplies
the rest: the eval env's settings, the reset options that put a sub-env on a task, the
optimal-cost reference C* behind ``cost / C*``, the scripted expert for normalised
returns, and the ground-truth diagnostics of a learned model.

- ``MazeScenario`` (PointMaze): C* from the Dijkstra oracle on the maze's free space.
- ``FetchPushScenario``: no planner exists for pushing, so C* is the cost the noise-free
  scripted expert pays on the same task (object and goal placed, same cost model). It is
  a reference, not a lower bound: a learned policy can score ``cost / C*`` below 1.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.metrics import spearman
from qprl_offline.evaluation.protocol import Protocol, Task
from qprl_offline.maze import MazeGeometry


def eval_env_kwargs(env_kwargs: Mapping[str, Any] | None, protocol: Protocol) -> dict[str, Any]:
    """The dataset's env kwargs with evaluation settings forced: the protocol's horizon and,
    in mazes, one fixed goal per episode (no continuing task, no goal resampling)."""
    out = dict(env_kwargs or {})
    out["max_episode_steps"] = protocol.max_episode_steps
    if protocol.family == "pointmaze":
        out.update(continuing_task=False, reset_target=False)
        out.setdefault("maze_map", protocol.geometry().to_list())
    return out


class Scenario(ABC):
    """The family-specific half of an evaluation under one protocol and cost model."""

    family: ClassVar[str]
    action_dim: ClassVar[int]
    """The env's action size (for a random policy)."""

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> None:
        self.protocol = protocol
        self.cost_model = cost_model
        self.env_id = env_id
        self.dataset_env_kwargs = dict(env_kwargs or {})

    def eval_env_kwargs(self) -> dict[str, Any]:
        """The dataset's env kwargs with evaluation settings forced (one goal, the horizon)."""
        return eval_env_kwargs(self.dataset_env_kwargs, self.protocol)

    @abstractmethod
    def reset_options(self, task: Task) -> dict[str, Any]:
        """Reset options that put a sub-env on ``task``."""

    @abstractmethod
    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """C* from an episode's actual start (achieved goal) to within ``radius`` of its goal."""

    @abstractmethod
    def expert(self) -> Any:
        """The noise-free scripted expert (a goal policy), for normalised returns."""

    @abstractmethod
    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        """Rank correlations of the model's d and Phi with the ground truth, where it has them."""

    def close(self) -> None:  # noqa: B027 - most scenarios open nothing
        """Release what the scenario opened (an env for reference rollouts)."""


# --------------------------------------------------------------------------------------------
# PointMaze
# --------------------------------------------------------------------------------------------


class MazeScenario(Scenario):
    family = "pointmaze"
    action_dim = 2

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None, oracle: Any | None = None) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        from qprl_offline.oracle import CostOracle, OracleConfig

        self.geometry = _check_maze(protocol, env_kwargs, cost_model)
        self.oracle = oracle or CostOracle(
            self.geometry, cost_model, OracleConfig(resolution=protocol.oracle_resolution)
        )

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"reset_cell": np.array(task.start), "goal_cell": np.array(task.goal)}

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        return float(self.oracle.optimal_cost(start, goal, radius=radius))

    def expert(self) -> Any:
        from qprl_offline.data.pointmaze_expert import PointMazeExpert

        return PointMazeExpert(self.geometry).noise_free()

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        from qprl_offline.evaluation.evaluator import model_diagnostics

        return model_diagnostics(policy, self.oracle, self.cost_model, obs_dim=obs_dim,
                                 pairs=self.protocol.diagnostic_pairs, seed=self.protocol.seed)


def _check_maze(protocol: Protocol, env_kwargs: Mapping[str, Any] | None,
                cost_model: CostModel) -> MazeGeometry:
    geom = protocol.geometry()
    if env_kwargs and "maze_map" in env_kwargs:
        env_geom = MazeGeometry.from_map(env_kwargs["maze_map"])
        if env_geom != geom:
            raise QPRLError(
                f"Protocol {protocol.name!r} is for the {geom!r} maze but the env (from the "
                f"dataset) uses {env_geom!r}. Pick the protocol of the dataset's maze."
            )
    cm_geom = getattr(cost_model, "geometry", None)
    if isinstance(cm_geom, MazeGeometry) and cm_geom != geom:
        raise QPRLError(
            f"Protocol {protocol.name!r} is for the {geom!r} maze but the cost model is "
            f"defined on {cm_geom!r}. Use the protocol that matches the cost model's maze."
        )
    return geom


# --------------------------------------------------------------------------------------------
# FetchPush
# --------------------------------------------------------------------------------------------


FETCH_DIAGNOSTIC_PAIRS = 48
"""Pairs for the distance diagnostic on FetchPush: each C* is one expert rollout (~50 ms)."""


class FetchPushScenario(Scenario):
    family = "fetchpush"
    action_dim = 4

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        if getattr(cost_model, "geometry", None) is not None:
            raise QPRLError(
                f"Protocol {protocol.name!r} is a FetchPush protocol but the cost model "
                f"{cost_model!r} is defined on a maze. Evaluate with the cost model of the "
                "FetchPush dataset (e.g. datasets/costs/fetchpush-asym.yaml)."
            )
        self._env: Any = None
        self._cache: dict[tuple[float, ...], float] = {}

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"object_xy": np.asarray(task.start, dtype=np.float64),
                "goal_xy": np.asarray(task.goal, dtype=np.float64),
                "position_noise": self.protocol.position_noise}

    def expert(self) -> Any:
        from qprl_offline.data.fetchpush_expert import FetchPushExpert

        return FetchPushExpert().noise_free()

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """Cost of the noise-free expert on the task; NaN if it does not succeed in time."""
        key = tuple(np.round(np.concatenate([start[:2], goal[:2]]), 6).tolist()) + (radius,)
        if key not in self._cache:
            self._cache[key] = self._rollout_cost(start[:2], goal[:2], radius)[0]
        return self._cache[key]

    def _rollout_cost(self, start_xy: np.ndarray, goal_xy: np.ndarray, radius: float
                      ) -> tuple[float, np.ndarray]:
        """(summed cost until success or NaN, the observation the task starts from)."""
        if self._env is None:
            from qprl_offline.envs import make_env

            self._env = make_env(self.env_id, self.eval_env_kwargs())
        expert = self.expert()
        obs, _ = self._env.reset(seed=self.protocol.seed,
                                 options={"object_xy": start_xy, "goal_xy": goal_xy})
        first = np.asarray(obs["observation"], dtype=np.float64).copy()
        total = 0.0
        for _ in range(self.protocol.max_episode_steps):
            if np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) <= radius:
                return total, first
            action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            before = obs["observation"]
            obs, _, terminated, truncated, _ = self._env.step(action)
            total += float(self.cost_model.cost(before, action, obs["observation"]))
            if terminated or truncated:
                break
        reached = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) <= radius
        return (total if reached else math.nan), first

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        """d against the expert's C* on random pushes (from the states the env starts them
        in), and Phi against the cost model's potential at object positions on the table."""
        out: dict[str, float] = {}
        pairs = min(self.protocol.diagnostic_pairs, FETCH_DIAGNOSTIC_PAIRS)
        tasks = self.protocol.random_goal_tasks(pairs) if pairs else []
        if not tasks:
            return out
        starts, c_star = [], []
        for task in tasks:
            cost, first = self._rollout_cost(np.asarray(task.start), np.asarray(task.goal),
                                             self.protocol.success_threshold)
            starts.append(first)
            c_star.append(cost)
        table_z = float(self._env.unwrapped.height_offset)
        goals = np.array([[*t.goal, table_z] for t in tasks])
        distance = getattr(policy, "distance", None)
        if callable(distance):
            d = np.asarray(distance(np.asarray(starts), goals)).reshape(-1)
            out["distance_spearman"] = spearman(d, np.asarray(c_star))
            out["distance_pairs"] = float(np.isfinite(c_star).sum())
        potential = getattr(policy, "potential", None)
        if callable(potential):
            # The first start state with the object moved: gripper and the rest as at reset.
            xy = np.asarray([t.start for t in self.protocol.random_goal_tasks(256)])
            states = np.repeat(np.asarray(starts[:1]), len(xy), axis=0)
            states[:, list(self.cost_model.position_dims)] = xy
            states[:, 6:8] = xy - states[:, 0:2]  # FetchPush's object_rel_pos follows the object
            phi = np.asarray(potential(states)).reshape(-1)
            out["potential_spearman"] = spearman(phi, self.cost_model.potential_at(xy))
            out["elevation_spearman"] = spearman(phi, self.cost_model.elevation_at(xy))
        return out

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None


SCENARIOS: dict[str, type[Scenario]] = {"pointmaze": MazeScenario, "fetchpush": FetchPushScenario}


def scenario_for(protocol: Protocol, cost_model: CostModel, env_id: str | None = None,
                 env_kwargs: Mapping[str, Any] | None = None, *, oracle: Any | None = None
                 ) -> Scenario:
    """The scenario of ``protocol.family``; ``oracle`` reuses a maze oracle already built."""
    env_id = env_id or protocol.env_id
    if protocol.family == "pointmaze":
        return MazeScenario(protocol, cost_model, env_id, env_kwargs, oracle=oracle)
    return SCENARIOS[protocol.family](protocol, cost_model, env_id, env_kwargs)
