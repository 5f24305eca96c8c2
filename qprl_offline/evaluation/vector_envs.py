"""Vector envs for evaluation: one task per sub-env, autoreset off, in-process or not."""

from __future__ import annotations

import functools
import os
import statistics
import time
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


VECTOR_MODES = ("auto", "sync", "async")
DEFAULT_NUM_ENVS = 8
DEFAULT_VECTOR_MODE = "auto"
"""``auto`` times a few steps of one env and takes async only where a step is slow enough
to pay for the processes (``ASYNC_MIN_STEP_S``), on a machine with more than one core.
Measured with ``scripts/bench_vector_env.py`` (2 cores, 8 envs, 100 episodes a call, one
batched policy call per vector step, each call's C* computed in it; episode loop, median of
3 rounds; eval/results/speed/): async/sync 0.63x for PointMaze Medium (GCBC), 1.43x for
FetchPush. Inter-process traffic outweighs the second core unless a step is slow. Splitting
the episodes over forked workers (``evaluator.episodes_in_workers``, ``qprl eval --workers``)
takes the policy along and gives 1.80x and 1.77x on the same runs; this mode only decides
how one process steps its envs, so it applies with ``workers=1``."""
ASYNC_MIN_STEP_S = 0.0003
"""A single env's median step time from which ``auto`` steps the envs in processes. One step
takes 0.02-0.05 ms for PointMaze, LunarLander, MountainCar and the GridWorld here, 0.8-1.1 ms
for FetchPush (20 MuJoCo substeps)."""
_PROBE_STEPS = 20


def seconds_per_step(env: gym.Env, steps: int = _PROBE_STEPS, seed: int = 0) -> float:
    """Median wall time of one ``env.step`` with random actions, after a seeded reset: the
    median, so that a few steps slowed by other processes do not decide the mode."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    times = []
    for action in actions:
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        times.append(time.perf_counter() - start)
        if terminated or truncated:
            env.reset(seed=seed)
    return statistics.median(times)


def choose_mode(mode: str, probe: gym.Env, num_envs: int) -> str:
    """``sync`` or ``async`` for a requested mode (``auto``: measured on ``probe``)."""
    if mode != "auto":
        return mode
    if num_envs < 2 or (os.cpu_count() or 1) < 2:
        return "sync"
    return "async" if seconds_per_step(probe) >= ASYNC_MIN_STEP_S else "sync"


def make_vector_env(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    num_envs: int = DEFAULT_NUM_ENVS,
    mode: str = DEFAULT_VECTOR_MODE,
) -> gym.vector.VectorEnv:
    """``num_envs`` envs with autoreset disabled, in this process (``mode="sync"``), one
    process each (``"async"``, falling back to sync if processes cannot start), or whichever
    ``choose_mode`` measures faster here (``"auto"``). Env id and kwargs errors surface as
    QPRLError, from this process.

    The envs carry no CostWrapper: ``run_episodes`` charges the cost model once per vector
    step for all sub-envs together (the same function the wrapper calls, vectorised; per env
    it was about half of the evaluation's time)."""
    if mode not in VECTOR_MODES:
        raise QPRLError(f"Unknown vector env mode {mode!r}; use one of {VECTOR_MODES}.")
    kwargs = dict(env_kwargs)
    # Fail fast, in this process, with the envs module's clear messages (unknown id, kwargs).
    probe = make_env(env_id, kwargs)
    try:
        mode = choose_mode(mode, probe, num_envs)
    finally:
        probe.close()
    fns = [functools.partial(_make_indexed_env, env_id, kwargs, i) for i in range(num_envs)]
    if mode == "async" and num_envs > 1:
        try:
            return AsyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED)
        except (OSError, RuntimeError, EOFError) as err:  # pragma: no cover - platform specific
            warnings.warn(f"AsyncVectorEnv failed ({err}); evaluating in-process.", stacklevel=2)
    return SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED)
