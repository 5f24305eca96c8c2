"""Placing the object and the goal of a FetchPush episode, so evaluation tasks can be fixed.

FetchPush draws the object's start within ``obj_range`` of the gripper's start (never
closer than 0.1 m to it) and the goal within ``target_range``, both on the table. A
protocol task instead names both points (``object_xy``, ``goal_xy``), so that pushes can be
chosen by direction on the cost model's incline (uphill, downhill, across) and every method
faces the same pushes. ``FetchTaskReset`` does the placing after the env's own reset;
without those options it changes nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.errors import QPRLError

GRIPPER_START_XY = (1.3631, 0.7491)
"""The gripper's xy after reset in FetchPush-v4 (``initial_gripper_xpos``; a test checks it)."""
SAMPLE_RANGE = 0.15
"""FetchPush's obj_range and target_range: object and goal lie within this of GRIPPER_START_XY."""
MIN_OBJECT_TO_GRIPPER = 0.1
"""FetchPush never starts the object closer than this to the gripper."""


def is_fetch_env(env: gym.Env) -> bool:
    """Whether ``env`` is a gymnasium-robotics Fetch task with an object (Push, Slide, ...)."""
    inner = env.unwrapped
    return bool(getattr(inner, "has_object", False)) and hasattr(inner, "initial_gripper_xpos")


def check_table_xy(value: Any, what: str) -> tuple[float, float]:
    """A point on the part of the table FetchPush samples from, as two floats."""
    try:
        xy = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        xy = ()
    if len(xy) != 2 or not all(np.isfinite(xy)):
        raise QPRLError(f"{what} must be a table position [x, y] of two numbers, got {value!r}.")
    offset = np.abs(np.subtract(xy, GRIPPER_START_XY))
    if (offset > SAMPLE_RANGE + 1e-9).any():
        lo = np.subtract(GRIPPER_START_XY, SAMPLE_RANGE).round(3).tolist()
        hi = np.add(GRIPPER_START_XY, SAMPLE_RANGE).round(3).tolist()
        raise QPRLError(
            f"{what} {list(xy)} lies outside the region FetchPush samples objects and goals "
            f"from (x in [{lo[0]}, {hi[0]}], y in [{lo[1]}, {hi[1]}]); the data has nothing there."
        )
    return xy


def sample_task_xy(rng: np.random.Generator, min_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """An (object, goal) pair drawn the way FetchPush draws them, at least ``min_distance``
    apart (so the task is not solved at reset)."""
    centre = np.asarray(GRIPPER_START_XY)
    while True:
        obj = centre + rng.uniform(-SAMPLE_RANGE, SAMPLE_RANGE, size=2)
        if np.linalg.norm(obj - centre) < MIN_OBJECT_TO_GRIPPER:
            continue
        goal = centre + rng.uniform(-SAMPLE_RANGE, SAMPLE_RANGE, size=2)
        if np.linalg.norm(goal - obj) > min_distance:
            return obj, goal


class FetchTaskReset(gym.Wrapper):
    """``reset(options={"object_xy": [x, y], "goal_xy": [x, y]})`` puts the object and the
    goal there (on the table, at rest) after the env's own seeded reset. With
    ``"position_noise": r`` each is moved by a uniform offset in [-r, r]^2 drawn from the
    env's seeded generator, so episodes of one task differ as PointMaze's do."""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if not isinstance(options, Mapping) or not {"object_xy", "goal_xy"} & set(options):
            return obs, info
        inner: Any = self.env.unwrapped
        noise = float(options.get("position_noise", 0.0))

        def jittered(xy: Any) -> np.ndarray:
            offset = inner.np_random.uniform(-noise, noise, size=2) if noise > 0 else 0.0
            return np.asarray(xy, dtype=np.float64) + offset

        if "object_xy" in options:
            qpos = inner._utils.get_joint_qpos(inner.model, inner.data, "object0:joint").copy()
            qpos[:2] = jittered(options["object_xy"])
            inner._utils.set_joint_qpos(inner.model, inner.data, "object0:joint", qpos)
            inner._utils.set_joint_qvel(inner.model, inner.data, "object0:joint", np.zeros(6))
            inner._mujoco.mj_forward(inner.model, inner.data)
        if "goal_xy" in options:
            goal = np.array(inner.goal, dtype=np.float64)
            goal[:2] = jittered(options["goal_xy"])
            goal[2] = inner.height_offset
            inner.goal = goal
        return inner._get_obs(), info
