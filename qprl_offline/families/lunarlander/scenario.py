"""Evaluating on LunarLander: tasks are initial pushes, C* is the heuristic's cost.

A task's start is the initial push [fx, fy] (units of INITIAL_RANDOM; ``goal_env``), its
goal the pad. Each episode adds ``push_noise`` times the env's own push draw and takes its
terrain and engine dispersion from its seed.

No planner exists for landing, so C* is the cost the noise-free heuristic pays in the same
episode: the same seed and the same task, under the same cost model, until it ends; NaN when
the heuristic does not land on the pad there. It is a reference, not a lower bound. The
evaluator hands ``optimal_cost`` only the episode's start (its first achieved goal), so the
scenario finds the seed by replaying starts: it resets its own env on the protocol's episodes
(task seeds round by round, random-goal seeds beside them) until one starts exactly there
(float32 positions; a few tenths of a millisecond per reset). With ``push_noise`` 0 the
episodes of one task all start alike, and C* is the heuristic's mean over those that landed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.envs import make_env
from qprl_offline.families.lunarlander.expert import LunarLanderExpert, rollout
from qprl_offline.families.lunarlander.goal_env import PAD

SEARCH_ROUNDS = 1000
"""Episodes per task searched for a start beyond the protocol's own (``--episodes`` may ask
for more than the protocol file says)."""


def random_tasks(protocol: Protocol, count: int) -> list[Task]:
    """Pushes drawn uniformly from [-1, 1]^2, as LunarLander draws them; the goal is the pad.
    Two draws per task, so the first tasks do not depend on ``count``."""
    rng = protocol.random_rng()
    return [Task(f"random-{k:03d}", tuple(float(v) for v in rng.uniform(-1.0, 1.0, 2)), PAD)
            for k in range(count)]


def _start_key(start: Any) -> bytes:
    return np.asarray(start, dtype=np.float32).tobytes()


class LunarLanderScenario(Scenario):
    """LunarLander: pushed starts, the pad as goal, the noise-free heuristic's cost as C*."""

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None, eval_env_kwargs: Mapping[str, Any]) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        self.eval_env_kwargs = dict(eval_env_kwargs)
        self.continuous = bool(self.eval_env_kwargs.get("continuous", False))
        self._env: Any = None
        self._starts: dict[bytes, list[tuple[int, Task]]] = {}
        self._rounds = 0
        self._random: list[Task] = []
        self._c_star: dict[tuple[bytes, float], float] = {}

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"push": list(task.start),
                "push_noise": float(self.protocol.option("push_noise"))}

    def expert(self) -> Any:
        return LunarLanderExpert(continuous=self.continuous).noise_free()

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """Mean cost of the noise-free heuristic over the episodes that start at ``start``;
        NaN if none is found or the heuristic lands on the pad in none of them."""
        key = (_start_key(start), float(radius))
        if key not in self._c_star:
            costs = [self._expert_cost(seed, task, radius)
                     for seed, task in self._episodes_starting_at(key[0])]
            landed = [c for c in costs if math.isfinite(c)]
            self._c_star[key] = float(np.mean(landed)) if landed else math.nan
        return self._c_star[key]

    def _expert_cost(self, seed: int, task: Task, radius: float) -> float:
        outcome = rollout(self._eval_env(), self.expert(), seed, self.reset_options(task),
                          self.cost_model, radius=radius)
        return outcome.cost if outcome.success else math.nan

    def _episodes_starting_at(self, key: bytes) -> list[tuple[int, Task]]:
        """The (seed, task) of every searched episode that starts at ``key``: the protocol's
        own episodes first, then later rounds until one matches."""
        own = max(self.protocol.episodes_per_task, self.protocol.random_goals)
        while self._rounds < own or (key not in self._starts
                                     and self._rounds < own + SEARCH_ROUNDS):
            self._index_round(self._rounds)
            self._rounds += 1
        return self._starts.get(key, [])

    def _index_round(self, k: int) -> None:
        """Reset onto episode k of every task and onto random-goal episode k; note the starts."""
        p = self.protocol
        while len(self._random) <= k:
            self._random = random_tasks(p, max(2 * len(self._random), k + 1))
        episodes = [(p.task_seed(i, k), t) for i, t in enumerate(p.tasks)]
        episodes.append((p.random_seed(k), self._random[k]))
        env = self._eval_env()
        for seed, task in episodes:
            obs, _ = env.reset(seed=seed, options=self.reset_options(task))
            self._starts.setdefault(_start_key(obs["achieved_goal"]), []).append((seed, task))

    def _eval_env(self) -> Any:
        if self._env is None:
            self._env = make_env(self.env_id, self.eval_env_kwargs)
        return self._env

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None
