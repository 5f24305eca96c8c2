"""The LunarLander family: gymnasium's LunarLander-v3 (Box2D) with asymmetric fuel costs.

The paper's appendix B LunarLander: main-engine fuel costs 3 per unit, side-engine fuel 1,
and a crash is a hazard entry. Both action spaces (the env kwarg ``continuous``).

- ``goal_env``: goal-dict observations with landed and crashed flags, the landing test,
  initial pushes as reset options (``LunarGoalEnv``);
- ``expert``, ``collect``, ``recipe``: gymnasium's heuristic lander with D4RL-style noise,
  one landing attempt per episode;
- ``costs``: the fuel cost model (``type: fuel``) and its symmetric twin;
- ``scenario``: evaluation on pushed starts, with the noise-free heuristic's cost as C*.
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
from qprl_offline.families.lunarlander import collect
from qprl_offline.families.lunarlander.costs import FuelCostModel, build_fuel_model
from qprl_offline.families.lunarlander.goal_env import (
    GOAL_RADIUS,
    PAD,
    LunarGoalEnv,
    check_push,
    is_lunar_lander,
)
from qprl_offline.families.lunarlander.recipe import LunarLanderRecipe
from qprl_offline.families.lunarlander.scenario import LunarLanderScenario, random_tasks
from qprl_offline.families.protocols import load_shipped_protocol

PROTOCOLS = {False: "lunarlander", True: "lunarlander-continuous"}
"""The shipped protocol of each action space (continuous or not)."""


class LunarLanderFamily(Family):
    name = "lunarlander"
    recipe_type = LunarLanderRecipe
    env_prefixes = ("LunarLander",)
    cost_model_types = {FuelCostModel.type_name: build_fuel_model}
    protocol_options = {"continuous": False, "push_noise": 0.1}
    """The action space evaluated in (the env kwarg), and the share of the env's own random
    push added to a task's push per episode (drawn from the episode's seed)."""
    goal_radius = GOAL_RADIUS
    algorithm_name = "qprl-offline LunarLanderExpert (gymnasium's heuristic with D4RL-style noise)"
    summary_note = ("C* the noise-free heuristic lander's cost in the same episode (a "
                    "reference, not a bound: below 1.0 beats gymnasium's heuristic)")

    # ----- environments and datasets --------------------------------------------------

    def wrap_env(self, env: gym.Env) -> gym.Env:
        if isinstance(env, LunarGoalEnv) or not is_lunar_lander(env):
            return env
        return LunarGoalEnv(env)

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return collect.make_lunarlander_env(env_id, env_kwargs, max_episode_steps)

    def worker(self) -> Worker:
        return collect.run_lunarlander_job

    def env_kwargs(self, recipe: Any) -> dict[str, Any]:
        return {"continuous": bool(recipe.continuous)}

    def statistics(self, episodes: list[Any]) -> dict[str, Any]:
        return collect.lunarlander_statistics(episodes)

    def description(self, recipe: Any) -> str:
        return collect.description(recipe)

    # ----- evaluation -----------------------------------------------------------------

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        """Two numbers in [-1, 1]: a start is the initial push [fx, fy]; a goal a point
        [x, y], of which only the pad's centre passes ``check_protocol``."""
        try:
            return check_push(value, what)
        except QPRLError:
            raise QPRLError(
                f"{what} must be two numbers in [-1, 1]: a task's start is the initial push "
                "[fx, fy] on the lander (units of LunarLander's INITIAL_RANDOM, 1000 N; +x "
                f"right, +y up), its goal the pad, [0, 0]. Got {value!r}."
            ) from None

    def check_protocol(self, protocol: Protocol, where: str) -> None:
        continuous = protocol.options.get("continuous")
        if not isinstance(continuous, bool):
            raise QPRLError(f"Protocol{where}: continuous must be true or false, got "
                            f"{continuous!r}.")
        noise = protocol.options.get("push_noise")
        if (isinstance(noise, bool) or not isinstance(noise, (int, float))
                or not math.isfinite(noise) or noise < 0):
            raise QPRLError(f"Protocol{where}: push_noise must be a number >= 0, got {noise!r}.")
        if protocol.success_threshold > GOAL_RADIUS:
            raise QPRLError(
                f"Protocol{where}: success_threshold {protocol.success_threshold} is wider than "
                f"the pad (half width {GOAL_RADIUS}); a landing beside the pad would count. Use "
                f"at most {GOAL_RADIUS}."
            )
        for t in protocol.tasks:
            if not np.allclose(t.goal, PAD):
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} has goal {list(t.goal)}, but "
                    f"LunarLander-v3 has one pad, at {list(PAD)}, and flat ground only there; "
                    "tasks differ by their start (the initial push). Set goal: [0, 0]."
                )

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        return random_tasks(protocol, count)

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        proto = load_shipped_protocol(PROTOCOLS[collect.is_continuous(env_kwargs)])
        if proto is None or not env_id or proto.env_id == env_id:
            return proto
        return proto.with_overrides(env_id=env_id)

    def eval_env_kwargs(self, env_kwargs: Mapping[str, Any] | None,
                        protocol: Protocol) -> dict[str, Any]:
        """The protocol's action space, which must be the data's."""
        out = super().eval_env_kwargs(env_kwargs, protocol)
        wanted = bool(protocol.option("continuous"))
        if "continuous" in out and collect.is_continuous(out) != wanted:
            raise QPRLError(
                f"Protocol {protocol.name!r} evaluates {'continuous' if wanted else 'discrete'} "
                f"actions, but the data was collected with continuous={out['continuous']}. Use "
                f"eval/{PROTOCOLS[collect.is_continuous(out)]}.yaml (or a protocol with "
                f"continuous: {str(not wanted).lower()})."
            )
        out["continuous"] = wanted
        return out

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return LunarLanderScenario(protocol, cost_model, env_id, env_kwargs,
                                   self.eval_env_kwargs(env_kwargs, protocol))


FAMILY = LunarLanderFamily()
"""The LunarLander family, as the registry knows it."""
