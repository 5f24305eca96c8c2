"""Live environments with the same cost model that relabelled the data.

``make_env`` builds a gymnasium-robotics env and, given a cost model, wraps it in
``CostWrapper`` so that reward = -cost and the info dict carries the same per-step
quantities a relabelled dataset stores. Evaluation therefore measures exactly what
training optimised. Fetch envs with an object also get ``FetchTaskReset`` (inside the cost
wrapper), so a reset can place the object and the goal of a fixed evaluation task.
"""

from __future__ import annotations

import difflib
import functools
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import gymnasium_robotics
import numpy as np

from qprl_offline.costs import CostModel, build_cost_model
from qprl_offline.errors import QPRLError
from qprl_offline.fetch_tasks import FetchTaskReset, is_fetch_env

_registered = False


def register_robotics_envs() -> None:
    """Make gymnasium-robotics ids (PointMaze_*, Fetch*) known to ``gym.make``, once."""
    global _registered
    if not _registered:
        gym.register_envs(gymnasium_robotics)
        _registered = True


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
    register_robotics_envs()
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
    if is_fetch_env(env):
        env = FetchTaskReset(env)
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
