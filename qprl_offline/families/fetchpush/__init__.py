"""The FetchPush family: gymnasium-robotics FetchPush with a virtual table incline.

- ``tasks``: placing the object and the goal of a task (``FetchTaskReset``);
- ``expert``, ``collect``, ``recipe``: the scripted line-up-and-push collection;
- ``costs``: the incline cost model (``type: incline``);
- ``scenario``: evaluation on table positions, with the expert's cost as C*.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import Family, Protocol, Scenario, Task, Worker
from qprl_offline.families.fetchpush import collect
from qprl_offline.families.fetchpush.costs import InclineCostModel, build_incline_model
from qprl_offline.families.fetchpush.recipe import FetchPushRecipe
from qprl_offline.families.fetchpush.scenario import FetchPushScenario, random_tasks
from qprl_offline.families.fetchpush.tasks import FetchTaskReset, check_table_xy, is_fetch_env
from qprl_offline.families.protocols import load_shipped_protocol

SUCCESS_RADIUS = 0.05
"""FetchPush's distance_threshold: the object within 5 cm of the goal."""


class FetchPushFamily(Family):
    name = "fetchpush"
    recipe_type = FetchPushRecipe
    env_prefixes = ("Fetch",)
    """Every Fetch id: a recipe for FetchReach or FetchSlide is a FetchPush-family recipe
    whose collection env then refuses it (the expert only pushes)."""
    cost_model_types = {InclineCostModel.type_name: build_incline_model}
    protocol_options = {"position_noise": 0.0}
    """Uniform +-offset (m) added to a task's object and goal per episode, drawn from the
    episode's seed (PointMaze tasks get the env's own +-0.25-cell noise)."""
    goal_radius = SUCCESS_RADIUS
    algorithm_name = "qprl-offline FetchPushExpert (scripted line-up-and-push)"
    summary_note = ("C* the noise-free scripted expert's cost on the same push (a reference, "
                    "not a bound: below 1.0 beats the expert)")

    # ----- environments and datasets --------------------------------------------------

    def register_envs(self) -> None:
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)

    def wrap_env(self, env: gym.Env) -> gym.Env:
        return FetchTaskReset(env) if is_fetch_env(env) else env

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return collect.make_fetchpush_env(env_id, env_kwargs, max_episode_steps)

    def worker(self) -> Worker:
        return collect.run_fetchpush_job

    def split(self, total_steps: int, num_workers: int, episode_steps: int) -> list[int]:
        return collect.split_episodes(total_steps, num_workers, episode_steps)

    def statistics(self, episodes: list[Any]) -> dict[str, Any]:
        return collect.fetchpush_statistics(episodes)

    def description(self, recipe: Any) -> str:
        return collect.description(recipe)

    # ----- evaluation -----------------------------------------------------------------

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        return check_table_xy(value, what)

    def check_protocol(self, protocol: Protocol, where: str) -> None:
        noise = protocol.options.get("position_noise")
        if (isinstance(noise, bool) or not isinstance(noise, (int, float))
                or not math.isfinite(noise) or noise < 0):
            raise QPRLError(f"Protocol{where}: position_noise must be a number >= 0, got "
                            f"{noise!r}.")
        for t in protocol.tasks:
            gap = float(np.linalg.norm(np.subtract(t.start, t.goal)))
            if gap <= protocol.success_threshold:
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} starts {gap:.3f} m from its goal, within "
                    f"the success threshold {protocol.success_threshold}; a task must move the "
                    "object."
                )

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        return random_tasks(protocol, count)

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        proto = load_shipped_protocol("fetchpush")
        if proto is None or not env_id or proto.env_id == env_id:
            return proto
        return proto.with_overrides(env_id=env_id)

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return FetchPushScenario(protocol, cost_model, env_id, env_kwargs,
                                 self.eval_env_kwargs(env_kwargs, protocol))


FAMILY = FetchPushFamily()
"""The FetchPush family, as the registry knows it."""
