"""Vector envs for evaluation: one task per sub-env, autoreset off, in-process or not."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import make_env


class PerEnvResetOptions(gym.Wrapper):
    """Lets a vector env give each sub-env its own reset options.

    Vector envs pass one options dict to every sub-env; this wrapper picks entry ``index``
    of ``options["per_env"]`` (so each sub-env can get its own start and goal cell).
    """

    def __init__(self, env: gym.Env, index: int) -> None:
        super().__init__(env)
        self.index = int(index)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and "per_env" in options:
            options = options["per_env"][self.index]
        return self.env.reset(seed=seed, options=options)


def _make_indexed_env(env_id: str, env_kwargs: dict[str, Any], index: int) -> gym.Env:
    return PerEnvResetOptions(make_env(env_id, env_kwargs), index)


VECTOR_MODES = ("sync", "async")
DEFAULT_NUM_ENVS = 8
DEFAULT_VECTOR_MODE = "sync"
"""Measured on this 2-core machine (UMaze, 40 episodes, other jobs running): a default-size
QPRL policy ran 1418-1646 env steps/s with 4-8 envs in one process (SyncVectorEnv: one
batched policy call per step for all envs) but 782-883 with AsyncVectorEnv over 2-4
processes, and the scripted expert 2325 vs 1085-1303. A PointMaze step costs well under a
millisecond, so inter-process traffic outweighs the second core; batching the policy wins."""


def make_vector_env(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    num_envs: int = DEFAULT_NUM_ENVS,
    mode: str = DEFAULT_VECTOR_MODE,
) -> gym.vector.VectorEnv:
    """``num_envs`` envs with autoreset disabled, in this process (``mode="sync"``) or one
    process each (``"async"``, falling back to sync if processes cannot start). Env id and
    kwargs errors surface as QPRLError, from this process.

    The envs carry no CostWrapper: ``run_episodes`` charges the cost model once per vector
    step for all sub-envs together (the same function the wrapper calls, vectorised; per env
    it was about half of the evaluation's time)."""
    if mode not in VECTOR_MODES:
        raise QPRLError(f"Unknown vector env mode {mode!r}; use one of {VECTOR_MODES}.")
    kwargs = dict(env_kwargs)
    # Fail fast, in this process, with the envs module's clear messages (unknown id, kwargs).
    probe = make_env(env_id, kwargs)
    probe.close()
    fns = [functools.partial(_make_indexed_env, env_id, kwargs, i) for i in range(num_envs)]
    if mode == "async" and num_envs > 1:
        try:
            return AsyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED)
        except (OSError, RuntimeError, EOFError) as err:  # pragma: no cover - platform specific
            warnings.warn(f"AsyncVectorEnv failed ({err}); evaluating in-process.", stacklevel=2)
    return SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED)
