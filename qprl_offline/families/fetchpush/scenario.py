"""Evaluating on FetchPush: tasks are table positions of the object and the goal.

No planner exists for pushing, so C* is the cost the noise-free scripted expert pays on the
same task (object and goal placed, same cost model). It is a reference, not a lower bound: a
learned policy can score ``cost / C*`` below 1.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Mapping
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.envs import make_env
from qprl_offline.families.fetchpush.expert import FetchPushExpert
from qprl_offline.families.fetchpush.tasks import sample_task_xy
from qprl_offline.metrics import spearman

OBJECT_REL_POS_DIMS = slice(6, 8)
"""FetchPush's observation dims of the object's position relative to the gripper (x, y)."""


def random_tasks(protocol: Protocol, count: int) -> list[Task]:
    """Object and goal drawn as FetchPush draws them, farther apart than twice the radius."""
    rng = protocol.random_rng()
    out = []
    for k in range(count):
        obj, goal = sample_task_xy(rng, min_distance=2 * protocol.success_threshold)
        out.append(Task(f"random-{k:03d}", tuple(map(float, obj)), tuple(map(float, goal))))
    return out


FETCH_DIAGNOSTIC_PAIRS = 48
"""Pairs for the distance diagnostic on FetchPush: each C* is one expert rollout (~50 ms)."""


class FetchPushScenario(Scenario):
    """FetchPush: placed object and goal, the noise-free expert's cost as C*.

    Each C* is one expert rollout (about a fifth of an evaluation's time in one process).
    Where the evaluation steps its envs in processes, every episode's rollout starts in a
    worker process as the episode does, so the two cores share it with the episodes.
    """

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None, eval_env_kwargs: Mapping[str, Any]) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        self.eval_env_kwargs = dict(eval_env_kwargs)
        self._env: Any = None
        self._cache: dict[tuple[float, ...], float] = {}
        self._pending: dict[tuple[float, ...], Future[float]] = {}
        self._workers: ProcessPoolExecutor | None = None

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"object_xy": np.asarray(task.start, dtype=np.float64),
                "goal_xy": np.asarray(task.goal, dtype=np.float64),
                "position_noise": float(self.protocol.option("position_noise"))}

    def expert(self) -> Any:
        return FetchPushExpert().noise_free()

    @staticmethod
    def _key(start: np.ndarray, goal: np.ndarray, radius: float) -> tuple[float, ...]:
        return tuple(np.round(np.concatenate([start[:2], goal[:2]]), 6).tolist()) + (radius,)

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """Cost of the noise-free expert on the task; NaN if it does not succeed in time."""
        key = self._key(start, goal, radius)
        if key not in self._cache:
            pending = self._pending.pop(key, None)
            self._cache[key] = (pending.result() if pending is not None
                                else self._rollout_cost(start[:2], goal[:2], radius)[0])
        return self._cache[key]

    def prefetch_optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float,
                              processes: bool) -> None:
        key = self._key(start, goal, radius)
        if not processes or key in self._cache or key in self._pending:
            return
        if self._workers is None:
            # One worker: the env processes already keep both cores busy, and it only has
            # to keep ahead of the episodes' ends.
            self._workers = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context())
        self._pending[key] = self._workers.submit(
            _worker_rollout_cost, self.env_id, self.eval_env_kwargs, self.cost_model,
            self.protocol.seed, self.protocol.max_episode_steps,
            np.asarray(start[:2]), np.asarray(goal[:2]), radius)

    def _rollout_cost(self, start_xy: np.ndarray, goal_xy: np.ndarray, radius: float
                      ) -> tuple[float, np.ndarray]:
        """(summed cost until success or NaN, the observation the task starts from)."""
        if self._env is None:
            self._env = make_env(self.env_id, self.eval_env_kwargs)
        return expert_rollout_cost(self._env, self.cost_model, self.protocol.seed,
                                   self.protocol.max_episode_steps, start_xy, goal_xy, radius)

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        """d against the expert's C* on random pushes (from the states the env starts them
        in), and Phi against the cost model's potential at object positions on the table."""
        out: dict[str, float] = {}
        pairs = min(self.protocol.diagnostic_pairs, FETCH_DIAGNOSTIC_PAIRS)
        tasks = random_tasks(self.protocol, pairs) if pairs else []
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
            xy = np.asarray([t.start for t in random_tasks(self.protocol, 256)])
            states = np.repeat(np.asarray(starts[:1]), len(xy), axis=0)
            states[:, list(self.cost_model.position_dims)] = xy
            states[:, OBJECT_REL_POS_DIMS] = xy - states[:, 0:2]  # follows the object
            phi = np.asarray(potential(states)).reshape(-1)
            out["potential_spearman"] = spearman(phi, self.cost_model.potential_at(xy))
            out["elevation_spearman"] = spearman(phi, self.cost_model.elevation_at(xy))
        return out

    def close(self) -> None:
        if self._workers is not None:
            self._workers.shutdown(cancel_futures=True)
            self._workers = None
            self._pending.clear()
        if self._env is not None:
            self._env.close()
            self._env = None


def expert_rollout_cost(env: Any, cost_model: CostModel, seed: int, max_steps: int,
                        start_xy: np.ndarray, goal_xy: np.ndarray, radius: float
                        ) -> tuple[float, np.ndarray]:
    """The noise-free expert on one placed task in ``env``: (summed cost until success, or
    NaN if it does not succeed within ``max_steps``; the observation the task starts from)."""
    expert = FetchPushExpert().noise_free()
    obs, _ = env.reset(seed=seed, options={"object_xy": start_xy, "goal_xy": goal_xy})
    first = np.asarray(obs["observation"], dtype=np.float64).copy()
    total = 0.0
    for _ in range(max_steps):
        if np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) <= radius:
            return total, first
        action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
        before = obs["observation"]
        obs, _, terminated, truncated, _ = env.step(action)
        total += float(cost_model.cost(before, action, obs["observation"]))
        if terminated or truncated:
            break
    reached = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) <= radius
    return (total if reached else math.nan), first


_worker_envs: dict[tuple[str, str], Any] = {}
"""A worker process's env per (env id, kwargs), made on its first rollout."""


def _worker_rollout_cost(env_id: str, env_kwargs: dict[str, Any], cost_model: CostModel,
                         seed: int, max_steps: int, start_xy: np.ndarray, goal_xy: np.ndarray,
                         radius: float) -> float:
    key = (env_id, repr(sorted(env_kwargs.items())))
    if key not in _worker_envs:
        _worker_envs[key] = make_env(env_id, env_kwargs)
    return expert_rollout_cost(_worker_envs[key], cost_model, seed, max_steps,
                               start_xy, goal_xy, radius)[0]
