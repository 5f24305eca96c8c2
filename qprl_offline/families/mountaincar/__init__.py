"""The MountainCar family: gymnasium's MountainCar-v0 (Discrete(3)) and
MountainCarContinuous-v0 (Box(1)), goal-conditioned, with the paper's hill-effort costs.

- ``track``: the track's shape and physics (height, slope, energy);
- ``goals``: the goal-dict wrapper, any target, success within a radius (``GoalMountainCar``);
- ``costs``: the appendix's cost (``type: hill_effort``) and its symmetric twin;
- ``expert``, ``collect``, ``recipe``: the noisy energy-pumping collection of goal segments;
- ``tasks``, ``rollout``, ``scenario``: tasks, the expert's rollouts, and evaluation with the
  noise-free expert's cost as C*.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import Family, Protocol, Scenario, Task, Worker
from qprl_offline.families.mountaincar import collect
from qprl_offline.families.mountaincar.costs import HillEffortCostModel, build_hill_effort_model
from qprl_offline.families.mountaincar.goals import GOAL_RADIUS, GoalMountainCar, check_position
from qprl_offline.families.mountaincar.recipe import MountainCarRecipe
from qprl_offline.families.mountaincar.scenario import MountainCarScenario, random_tasks
from qprl_offline.families.mountaincar.tasks import START_RANGE
from qprl_offline.families.mountaincar.track import is_mountaincar
from qprl_offline.families.protocols import load_shipped_protocol

CONTINUOUS_ID = "MountainCarContinuous-v0"
"""The continuous env's id (its shipped protocol is eval/mountaincar-continuous.yaml)."""


class MountainCarFamily(Family):
    name = "mountaincar"
    recipe_type = MountainCarRecipe
    env_prefixes = ("MountainCar",)
    """MountainCar-v0 and MountainCarContinuous-v0 (gymnasium's own ids)."""
    cost_model_types = {HillEffortCostModel.type_name: build_hill_effort_model}
    protocol_options = {"start_noise": 0.0}
    """Uniform +-offset added to a task's start position per episode, drawn from the
    episode's seed (so the episodes of one task differ)."""
    goal_radius = GOAL_RADIUS
    algorithm_name = "qprl-offline MountainCarExpert (noisy energy pumping, D4RL goal segments)"
    summary_note = ("C* the noise-free energy-pumping expert's cost on the same start and "
                    "target, the cheaper of pumping along all the motion and on descents "
                    "only (a reference, not a bound: below 1.0 beats the expert)")

    # ----- environments and datasets --------------------------------------------------

    def wrap_env(self, env: gym.Env) -> gym.Env:
        if isinstance(env, GoalMountainCar) or not is_mountaincar(env):
            return env
        return GoalMountainCar(env)

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return collect.make_collection_env(env_id, env_kwargs, max_episode_steps)

    def worker(self) -> Worker:
        return collect.run_mountaincar_job

    def statistics(self, episodes: list[Any]) -> dict[str, Any]:
        return collect.mountaincar_statistics(episodes)

    def description(self, recipe: Any) -> str:
        return collect.description(recipe)

    # ----- evaluation -----------------------------------------------------------------

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        return (check_position(value, what),)

    def check_protocol(self, protocol: Protocol, where: str) -> None:
        noise = protocol.options.get("start_noise")
        if (isinstance(noise, bool) or not isinstance(noise, (int, float))
                or not math.isfinite(noise) or noise < 0):
            raise QPRLError(f"Protocol{where}: start_noise must be a number >= 0, got "
                            f"{noise!r}.")
        lo, hi = START_RANGE
        for t in protocol.tasks:
            start, goal = t.start[0], t.goal[0]
            if not lo <= start <= hi:
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} starts at {start}, past {hi}: a car at "
                    "rest beyond the right crest (0.524) rolls into the right wall and stays "
                    f"pressed there; start it in [{lo}, {hi}].")
            if abs(goal - start) <= protocol.success_threshold + noise:
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} starts within the success threshold "
                    f"{protocol.success_threshold} (plus start_noise {noise}) of its target "
                    f"{goal}; a task must move the car.")

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        return random_tasks(protocol, count)

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        continuous = env_id.startswith(CONTINUOUS_ID.removesuffix("-v0"))
        return load_shipped_protocol("mountaincar-continuous" if continuous else "mountaincar")

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return MountainCarScenario(protocol, cost_model, env_id, env_kwargs,
                                   self.eval_env_kwargs(env_kwargs, protocol))


FAMILY = MountainCarFamily()
"""The MountainCar family, as the registry knows it."""
