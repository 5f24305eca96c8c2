"""Evaluating on MountainCar: tasks are a start position (at rest) and a target position.

There is no exact optimal-cost oracle for the car (a grid dynamic programme over (position,
velocity) would be an approximation of its own), so C* is a reference: the cheaper of what
the **noise-free energy-pumping expert** pays on the same start and target under the same
cost model pumping along all the motion or pumping only on descents (``expert``), counting
only a mode that arrives within the protocol's step limit. Under the asymmetric cost the
descents-only mode is the cheap one (about a fifth of the other's cost), under the symmetric
cost the two are close (within about 10 % either way). It is not a lower bound:
``cost / C*`` below 1 beats the expert. The reference policy of the normalised return
(``expert()``, also what ``qprl eval expert`` runs) is the one of the two noise-free pumps
that costs less over the protocol's tasks under the evaluated cost model.

Task starts are at rest: the evaluator gives ``optimal_cost`` the episode's achieved goal,
the position, and C* is recomputed from it with velocity 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.envs import make_env
from qprl_offline.families.mountaincar.expert import MountainCarExpert
from qprl_offline.families.mountaincar.rollout import Rollout, run_task
from qprl_offline.families.mountaincar.tasks import START_RANGE, draw_task
from qprl_offline.families.mountaincar.track import DISCRETE_ENTRY
from qprl_offline.metrics import spearman

MOUNTAINCAR_DIAGNOSTIC_PAIRS = 64
"""Pairs for the distance diagnostic: each C* is one expert rollout (a few ms)."""
POTENTIAL_PROBES = 64
"""States at rest along the track at which Phi is compared with the height."""


def random_tasks(protocol: Protocol, count: int) -> list[Task]:
    """Starts at rest and targets drawn uniformly (``tasks.draw_task``), farther apart than
    twice the success radius."""
    rng = protocol.random_rng()
    out = []
    for k in range(count):
        start, target = draw_task(rng, min_gap=2 * protocol.success_threshold)
        out.append(Task(f"random-{k:03d}", (start,), (target,)))
    return out


class MountainCarScenario(Scenario):
    """MountainCar: a start at rest, a target, the noise-free expert's cost as C*."""

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None, eval_env_kwargs: Mapping[str, Any]) -> None:
        super().__init__(protocol, cost_model, env_id, env_kwargs)
        self.eval_env_kwargs = dict(eval_env_kwargs)
        along = MountainCarExpert(discrete=gym.spec(env_id).entry_point == DISCRETE_ENTRY)
        self.pumps = (along.noise_free(), along.other_pumping().noise_free())
        """The two noise-free experts: pumping along all the motion, and on descents only."""
        self._env: Any = None
        self._runs: dict[tuple[float, float, float], tuple[Rollout, Rollout]] = {}
        self._expert: MountainCarExpert | None = None

    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"start": [float(task.start[0]), 0.0], "target": float(task.goal[0]),
                "goal_radius": float(self.protocol.success_threshold),
                "start_noise": float(self.protocol.option("start_noise"))}

    def rollouts(self, start: float, goal: float, radius: float) -> tuple[Rollout, Rollout]:
        """Both noise-free experts' rollouts from ``start`` at rest to within ``radius`` of
        ``goal`` under this cost model, in the protocol's step limit (cached)."""
        key = (round(float(start), 6), round(float(goal), 6), float(radius))
        if key not in self._runs:
            if self._env is None:
                self._env = make_env(self.env_id, self.eval_env_kwargs)
            along, descents = (run_task(self._env, pump, self.cost_model, (key[0], 0.0),
                                        key[1], radius=radius,
                                        horizon=self.protocol.max_episode_steps)
                               for pump in self.pumps)
            self._runs[key] = (along, descents)
        return self._runs[key]

    def expert(self) -> MountainCarExpert:
        """The noise-free expert whose pumping costs less over the protocol's tasks (its
        random tasks if it has none) under this cost model, among those that reach every
        one: the descents-only pump under the asymmetric cost, as a rule."""
        if self._expert is None:
            tasks = self.protocol.tasks or tuple(random_tasks(self.protocol, 20))
            radius = self.protocol.success_threshold
            runs = [self.rollouts(t.start[0], t.goal[0], radius) for t in tasks]
            totals = [sum(r[k].cost if r[k].success else math.inf for r in runs)
                      for k in range(len(self.pumps))]
            self._expert = self.pumps[int(np.argmin(totals))]
        return self._expert

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """The cheaper noise-free expert's cost from ``start`` (position, at rest) to within
        ``radius`` of ``goal``; NaN if neither gets there in the protocol's step limit."""
        runs = self.rollouts(float(start[0]), float(goal[0]), radius)
        return min((r.cost for r in runs if r.success), default=math.nan)

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        """d against the expert's C* on random tasks, and Phi against the track's height
        (and the cost's potential, where it has one) at rest along the track."""
        out: dict[str, float] = {}
        pairs = min(self.protocol.diagnostic_pairs, MOUNTAINCAR_DIAGNOSTIC_PAIRS)
        distance = getattr(policy, "distance", None)
        if callable(distance) and pairs:
            tasks = random_tasks(self.protocol, pairs)
            starts = np.array([[t.start[0], 0.0] for t in tasks])
            goals = np.array([[t.goal[0]] for t in tasks])
            c_star = np.array([self.optimal_cost(s, g, radius=self.protocol.success_threshold)
                               for s, g in zip(starts, goals, strict=True)])
            d = np.asarray(distance(starts, goals)).reshape(-1)
            out["distance_spearman"] = spearman(d, c_star)
            out["distance_pairs"] = float(np.isfinite(c_star).sum())
        potential = getattr(policy, "potential", None)
        if callable(potential):
            x = np.linspace(*START_RANGE, POTENTIAL_PROBES)
            states = np.stack([x, np.zeros_like(x)], axis=1)
            phi = np.asarray(potential(states)).reshape(-1)
            u = self.cost_model.potential_at(x[:, None])
            if np.ptp(u) > 0:
                out["potential_spearman"] = spearman(phi, u)
            out["elevation_spearman"] = spearman(phi, self.cost_model.elevation_at(x[:, None]))
        return out

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None
