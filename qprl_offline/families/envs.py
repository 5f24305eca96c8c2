"""Live environments with the same cost model that relabelled the data.

``make_env`` builds a registered env, adds its family's wrappers (e.g. FetchPush's
``FetchTaskReset``, so a reset can place the object and the goal of a fixed evaluation
task) and, given a cost model, wraps it in ``CostWrapper`` so that reward = -cost and the
info dict carries the same per-step quantities a relabelled dataset stores. Evaluation
therefore measures exactly what training optimised. ``make_env_spec`` is the spec Minari
stores with a dataset, so ``recover_environment`` rebuilds the same env.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.registry import build_cost_model, family_for_env, register_envs
from qprl_offline.plain import to_plain


def _flat_observation(obs: Any) -> np.ndarray:
    """The flat state of a goal-dict observation ('observation'), or the observation itself."""
    if isinstance(obs, Mapping):
        if "observation" not in obs:
            raise QPRLError(
                f"CostWrapper got a dict observation with keys {sorted(obs)}, without "
                "'observation'; it needs goal-dict observations (observation, achieved_goal, "
                "desired_goal) or flat arrays."
            )
        obs = obs["observation"]
    return np.asarray(obs, dtype=np.float64)


class CostWrapper(gym.Wrapper):
    """Replace the env reward by -cost under a cost model and report the cost in ``info``.

    info gains: cost (float), hazard (next state in a hazard), hazard_entry (this step
    entered one: one constraint violation), elevation (of the next state) and env_reward
    (the env's own reward, kept for reference).
    """

    def __init__(self, env: gym.Env, cost_model: CostModel | Mapping[str, Any]) -> None:
        super().__init__(env)
        self.cost_model = build_cost_model(cost_model)
        self._prev: np.ndarray | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._prev = _flat_observation(obs)
        p = self.cost_model.positions(self._prev)
        info = dict(info)
        info["hazard"] = bool(self.cost_model.hazard_at(p))
        info["elevation"] = float(self.cost_model.elevation_at(p))
        return obs, info

    def step(self, action: Any):
        if self._prev is None:
            raise gym.error.ResetNeeded("Call reset() before step() on a CostWrapper.")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        flat = _flat_observation(obs)
        step = self.cost_model.step_info(self._prev, np.asarray(action), flat)
        self._prev = flat
        info = dict(info)
        info["env_reward"] = float(env_reward)
        info["cost"] = float(step["cost"])
        info["hazard"] = bool(step["hazard"])
        info["hazard_entry"] = bool(step["hazard_entry"])
        info["elevation"] = float(step["elevation"])
        return obs, -info["cost"], terminated, truncated, info


def make_env(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    cost_model: CostModel | Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> gym.Env:
    """``gym.make(env_id, **env_kwargs, **kwargs)``, wrapped in CostWrapper if a cost model
    (or its config dict) is given. Unknown ids and bad keyword arguments raise QPRLError."""
    register_envs()
    if env_id not in gym.registry:
        close = difflib.get_close_matches(env_id, list(gym.registry), n=3, cutoff=0.6)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise QPRLError(
            f"Unknown environment id {env_id!r}.{hint} PointMaze ids look like "
            "'PointMaze_UMaze-v3'; list all registered ids with "
            "`python -c \"import gymnasium as gym, gymnasium_robotics; gym.pprint_registry()\"`."
        )
    all_kwargs = {**dict(env_kwargs or {}), **kwargs}
    try:
        env = gym.make(env_id, **all_kwargs)
    except TypeError as exc:
        if "argument" not in str(exc):
            raise
        raise QPRLError(
            f"Environment {env_id!r} rejected the keyword arguments {sorted(all_kwargs)}: "
            f"{exc}. Check env_kwargs in the recipe."
        ) from None
    family = family_for_env(env_id)
    if family is not None:
        env = family.wrap_env(env)
    if cost_model is not None:
        env = CostWrapper(env, cost_model)
    return env


def _make_from_config(
    env_id: str, env_kwargs: dict[str, Any] | None, cost_config: dict[str, Any] | None,
    kwargs: dict[str, Any],
) -> gym.Env:
    return make_env(env_id, env_kwargs, cost_config, **kwargs)


def env_factory(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    cost_config: CostModel | Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> Callable[[], gym.Env]:
    """A picklable thunk that builds the (wrapped) env, for gymnasium vector envs:
    ``gym.vector.AsyncVectorEnv([env_factory(id, kw, cost) for _ in range(n)])``."""
    if isinstance(cost_config, CostModel):
        cost_config = cost_config.describe()
    return functools.partial(
        _make_from_config, env_id, dict(env_kwargs or {}),
        dict(cost_config) if cost_config is not None else None, dict(kwargs),
    )


def make_env_spec(
    env_id: str, kwargs: Mapping[str, Any] | None = None, max_episode_steps: int | None = None
) -> EnvSpec:
    """A registered env's spec with ``kwargs`` merged in (JSON-serialisable, for metadata).

    The spec is what Minari stores, so ``recover_environment`` rebuilds exactly this env
    (maze map included) with nothing but the env's own package installed.
    """
    register_envs()
    try:
        base = gym.spec(env_id)
    except gym.error.Error as err:
        raise QPRLError(
            f"Unknown gymnasium env id {env_id!r} ({err}). PointMaze ids look like "
            "'PointMaze_UMaze-v3', 'PointMaze_Medium-v3', 'PointMaze_Large-v3'."
        ) from None
    merged = dict(base.kwargs)
    merged.update(to_plain(dict(kwargs or {})))
    return dataclasses.replace(
        base,
        kwargs=merged,
        max_episode_steps=max_episode_steps if max_episode_steps else base.max_episode_steps,
        disable_env_checker=True,
    )


def make_expert_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int,
                    entry_point: str, refusal: str) -> gym.Env:
    """The collection env, refused with ``refusal`` unless its entry point is the one the
    family's scripted expert drives."""
    spec = make_env_spec(env_id, env_kwargs, max_episode_steps)
    if spec.entry_point != entry_point:
        raise QPRLError(f"Env {env_id!r} is not {refusal}")
    return gym.make(spec)
