"""Goal-conditioned MountainCar: any target position on the track, reached within a radius.

gymnasium's MountainCar envs have one goal, the flag (``goal_position``: 0.5 in
MountainCar-v0, 0.45 in MountainCarContinuous-v0), and terminate when ``x >= goal_position``.
``GoalMountainCar`` makes the target a per-episode choice and the observation a goal dict:

- ``observation``: float32 [position, velocity], the env's own observation;
- ``achieved_goal``: float32 [position];
- ``desired_goal``: float32 [target position].

**Success** is one rule for every target: ``|position - target| <= goal_radius`` (default
:data:`GOAL_RADIUS`, 0.05), the test the evaluator and HER relabelling apply to
(achieved_goal, desired_goal). The car moves at most 0.07 per step, less than the window's
width 2 * 0.05, so a car cannot jump over a target it passes: passing through is reaching.
The episode terminates on success, for any target; the inner env's own flag termination
is ignored (a car aiming for the left hill may cross the flag). The **flag task** is the
target :func:`flag_target` = goal_position + goal_radius, whose window starts exactly at the
flag: [0.5, 0.6] in MountainCar-v0, which is the env's own test ``x >= 0.5`` (the track ends
at 0.6), and [0.45, 0.55] in MountainCarContinuous-v0, which a car arriving from the left
enters at x < 0.52, exactly when the env's own test first holds. Without reset options the
wrapper is the classic task: the env's own random start, the flag as target.

Reset options (all optional): ``start`` = [position] or [position, velocity] (default: the
env's own start, uniform in [-0.6, -0.4] at rest), ``start_noise`` = r (a uniform offset
in [-r, r] added to the start position, drawn from the env's seeded generator, so episodes
of one task differ reproducibly), ``target`` = position (default: the flag), and
``goal_radius``. The reward is the paper's sparse one, 1 on the step that reaches the target,
else 0 (cost relabelling replaces it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.families.mountaincar.track import (
    MAX_POSITION,
    MAX_SPEED,
    MIN_POSITION,
    is_mountaincar,
)

GOAL_RADIUS = 0.05
"""Default success radius: more than half the largest step (0.07), so no target is skipped."""


def flag_target(env: gym.Env, goal_radius: float = GOAL_RADIUS) -> float:
    """The flag task's target: the window [goal_position, goal_position + 2 r] starts at the
    env's own flag (0.55 for MountainCar-v0, 0.5 for MountainCarContinuous-v0 at r = 0.05)."""
    return float(env.unwrapped.goal_position) + float(goal_radius)


def check_position(value: Any, what: str) -> float:
    """A position on the track, as a float."""
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str) \
            and len(value) == 1:
        value = value[0]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
            or not np.isfinite(value) or not MIN_POSITION <= float(value) <= MAX_POSITION:
        raise QPRLError(f"{what} must be a MountainCar position, a number in "
                        f"[{MIN_POSITION}, {MAX_POSITION}], got {value!r}.")
    return float(value)


def check_start(value: Any, what: str = "The 'start' reset option") -> tuple[float, float]:
    """[position] or [position, velocity] -> (position, velocity), checked against the track
    and the speed limit."""
    items = list(value) if isinstance(value, (Sequence, np.ndarray)) \
        and not isinstance(value, str) else [value]
    if len(items) not in (1, 2):
        raise QPRLError(f"{what} must be [position] or [position, velocity], got {value!r}.")
    x = check_position(items[0], f"{what}'s position")
    v = items[1] if len(items) == 2 else 0.0
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)) \
            or not np.isfinite(v) or abs(float(v)) > MAX_SPEED:
        raise QPRLError(f"{what}'s velocity must be a number in [-{MAX_SPEED}, {MAX_SPEED}], "
                        f"got {v!r}.")
    return x, float(v)


class GoalMountainCar(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A MountainCar env with goal-dict observations, any target and termination on success
    (the rules are in the module docstring). It records its arguments, so ``env.spec.make()``
    rebuilds the wrapped env (gymnasium's env checker does)."""

    def __init__(self, env: gym.Env, goal_radius: float = GOAL_RADIUS) -> None:
        if not is_mountaincar(env):
            raise QPRLError(f"GoalMountainCar wraps gymnasium's MountainCar-v0 or "
                            f"MountainCarContinuous-v0, got {env.unwrapped!r}.")
        gym.utils.RecordConstructorArgs.__init__(self, goal_radius=goal_radius)
        gym.Wrapper.__init__(self, env)
        track = gym.spaces.Box(np.float32(MIN_POSITION), np.float32(MAX_POSITION), (1,),
                               np.float32)
        self.observation_space = gym.spaces.Dict({
            "observation": env.observation_space,
            "achieved_goal": track,
            "desired_goal": track,
        })
        self.default_radius = _radius(goal_radius)
        self.goal_radius = self.default_radius
        self.target = flag_target(env, self.goal_radius)

    # ----- the episode --------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is not None and not isinstance(options, Mapping):
            raise QPRLError(f"GoalMountainCar reset options must be a mapping, got {options!r}.")
        options = dict(options or {})
        _, info = self.env.reset(seed=seed, options=options)  # its low/high bounds still work
        inner: Any = self.env.unwrapped
        self.goal_radius = _radius(options.get("goal_radius", self.default_radius))
        if "start" in options:
            x, v = check_start(options["start"])
        else:
            x, v = (float(s) for s in inner.state)
        noise = options.get("start_noise", 0.0)
        if isinstance(noise, bool) or not isinstance(noise, (int, float)) or noise < 0:
            raise QPRLError(f"The 'start_noise' reset option must be a number >= 0, got "
                            f"{noise!r}.")
        if noise > 0:
            x = float(np.clip(x + inner.np_random.uniform(-noise, noise), MIN_POSITION,
                              MAX_POSITION))
        inner.state = np.array([x, v], dtype=np.float64)
        self.target = (check_position(options["target"], "The 'target' reset option")
                       if "target" in options else flag_target(self.env, self.goal_radius))
        return self._observation(), {**info, "success": self.success()}

    def step(self, action: Any):
        _, _, _, truncated, info = self.env.step(action)  # the flag's termination is not ours
        reached = self.success()
        return (self._observation(), float(reached), reached, truncated,
                {**info, "success": reached})

    def set_target(self, target: float) -> dict[str, np.ndarray]:
        """A new target from the current state, without a reset (a continuing collection);
        returns the observation with it."""
        self.target = check_position(target, "The target")
        return self._observation()

    # ----- reading the state --------------------------------------------------------------

    @property
    def position(self) -> float:
        return float(self.env.unwrapped.state[0])

    def success(self) -> bool:
        """Whether the car is within the goal radius of the target, computed on the float32
        (achieved_goal, desired_goal) of the observation as the evaluator computes it."""
        obs = self._observation()
        gap = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])
        return bool(gap <= self.goal_radius)

    def _observation(self) -> dict[str, np.ndarray]:
        state = np.asarray(self.env.unwrapped.state, dtype=np.float32)
        return {"observation": state.copy(), "achieved_goal": state[:1].copy(),
                "desired_goal": np.array([self.target], dtype=np.float32)}


def _radius(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
            or not np.isfinite(value) or value <= 0:
        raise QPRLError(f"The goal radius must be a number > 0, got {value!r}.")
    return float(value)
