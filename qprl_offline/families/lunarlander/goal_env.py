"""LunarLander-v3 as a goal env: goal-dict observations, a landing test, pushes as tasks.

gymnasium's LunarLander observes an 8-dim state (x, y, vx, vy, angle, angular velocity,
leg 1 contact, leg 2 contact; the pad's centre is (0, 0)). Two things this library needs
are not in that state: whether the episode just ended in a landing (the lander at rest)
and whether it ended in a crash. The cost model prices a crash, and it reads only the
``observation`` array (relabelling a logged dataset sees nothing else), so
``LunarGoalEnv`` adds both as flags, 1.0 only on the observation that ends the episode:

    observation   (10,) float32: the env's 8-dim state, then LANDED, then CRASHED
    achieved_goal (3,)  float32: [x, y, landed]           (observation dims 0, 1, 8)
    desired_goal  (3,)  float32: [0, 0, 1], the pad's centre, at rest

**Landed** = the lander came to rest (Box2D put its body to sleep, the env's own "not
awake" termination), not crashed, with both legs touching the ground. Leg contact is read
from the Box2D contacts, not from state dims 6-7: the env sets a leg's flag when one of its
contacts begins and clears it when *any* one ends, so a leg that slides from one terrain
edge onto the next reads 0 while it still stands (on seeds 0..39, 13 of the 35 noise-free
discrete landings on the pad end with a 0 there). **Crashed** = the env's game over (the
lander's body touched the ground) or leaving the screen (|x| >= 1): a termination while
awake.

**Success** is the shared test ``|achieved_goal - desired_goal| <= radius``. With the
landed flag as the third coordinate it is exactly "landed with the centre within
``radius`` of the pad's centre" for any radius < 1: a lander flying over the pad is at
least 1 away. The family's radius, 0.2, is the pad's half width (its flags stand at x = +-0.2),
so success = landed on the pad. A landing elsewhere, a crash or the time limit end the
episode unsuccessfully.

**Tasks** vary the start: gymnasium cannot move the pad (the terrain is flat only there),
but every episode begins with a random push on the lander. ``reset(options={"push":
[fx, fy], "push_noise": r})`` makes that push ``INITIAL_RANDOM * [fx, fy] + r * (the env's
own draw)``, the terrain and every later random draw staying those of the seed: the
episode is the env's own for that seed, but for its push. It works by standing in for the
env's generator during that one reset (``_PushDraw``); ``push [0, 0]`` with ``push_noise
1`` is exactly the env's own reset.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from qprl_offline.errors import QPRLError

LUNAR_MODULE = "gymnasium.envs.box2d.lunar_lander"
"""gymnasium's LunarLander module (imported lazily: it needs Box2D and pygame)."""
LUNAR_ENTRY = f"{LUNAR_MODULE}:LunarLander"
"""Entry point of LunarLander-v3."""
STATE_DIM = 8
"""The env's own state vector."""
LANDED, CRASHED = 8, 9
"""Observation dims of the two flags this wrapper adds."""
OBS_DIM = 10
GOAL_DIMS = (0, 1, LANDED)
"""Observation dims the achieved goal [x, y, landed] occupies."""
PAD = (0.0, 0.0)
"""The landing pad's centre in state units (x, y)."""
PAD_HALF_WIDTH = 0.2
"""Half the pad's width in state units: its flags stand at x = +-0.2 (world x 8 and 12)."""
GOAL_RADIUS = PAD_HALF_WIDTH
"""The family's success radius: the lander's centre over the pad."""
INITIAL_RANDOM = 1000.0
"""LunarLander's INITIAL_RANDOM: each push component is drawn from U(-1000, 1000) N."""


def lunar_module() -> Any:
    """gymnasium's lunar_lander module, or a QPRLError saying what to install."""
    try:
        import importlib

        return importlib.import_module(LUNAR_MODULE)
    except (ImportError, gym.error.DependencyNotInstalled) as err:
        raise QPRLError(
            f"LunarLander needs Box2D and pygame ({err}). Install them with "
            "`pip install box2d==2.3.10 pygame-ce` (both are dependencies of qprl-offline; "
            "`pip install -e .` brings them)."
        ) from None


def is_lunar_lander(env: gym.Env) -> bool:
    """Whether ``env`` is (a wrapped) gymnasium LunarLander."""
    module = sys.modules.get(LUNAR_MODULE)
    return module is not None and isinstance(env.unwrapped, module.LunarLander)


def legs_touching(lander_env: Any) -> int:
    """How many of the lander's legs touch the ground now, from the Box2D contacts."""
    return sum(any(edge.contact.touching for edge in leg.contacts) for leg in lander_env.legs)


def check_push(value: Any, what: str) -> tuple[float, float]:
    """A task push [fx, fy] in units of INITIAL_RANDOM, each in [-1, 1]."""
    try:
        numbers = not isinstance(value, (str, bytes)) and not any(
            isinstance(v, bool) for v in value)
        push = tuple(float(v) for v in value) if numbers else ()
    except (TypeError, ValueError):
        push = ()
    if len(push) != 2 or not all(np.isfinite(push)) or max(map(abs, push)) > 1.0:
        raise QPRLError(
            f"{what} must be an initial push [fx, fy] of two numbers in [-1, 1] (units of "
            f"LunarLander's INITIAL_RANDOM, {INITIAL_RANDOM:g} N; +x right, +y up), got "
            f"{value!r}."
        )
    return push


class _PushDraw:
    """The env's generator during one reset, but for the two initial-push draws.

    Every call goes to the real generator, so the stream (terrain, engine dispersion)
    stays the seed's; the two ``uniform(-INITIAL_RANDOM, INITIAL_RANDOM)`` scalar draws of
    the push come back as ``INITIAL_RANDOM * push + noise * draw``.
    """

    def __init__(self, rng: np.random.Generator, push: Sequence[float], noise: float) -> None:
        self._rng = rng
        self._push = [float(p) for p in push]
        self._noise = float(noise)
        self.replaced = 0

    def uniform(self, low: Any = 0.0, high: Any = 1.0, size: Any = None) -> Any:
        value = self._rng.uniform(low, high, size)
        if (size is None and self.replaced < 2 and low == -INITIAL_RANDOM
                and high == INITIAL_RANDOM):
            value = INITIAL_RANDOM * self._push[self.replaced] + self._noise * value
            self.replaced += 1
        return value

    def __getattr__(self, name: str) -> Any:
        return getattr(self._rng, name)


class LunarGoalEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """LunarLander with goal-dict observations, the landing and crash flags, the landing
    test (``info["is_success"]``) and pushes as reset options (module docstring). It
    records its (empty) constructor arguments, so ``env.spec.make()`` rebuilds it."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        inner = env.observation_space
        if not isinstance(inner, gym.spaces.Box) or inner.shape != (STATE_DIM,):
            raise QPRLError(f"LunarGoalEnv wraps LunarLander's 8-dim state, got {inner}.")
        low = np.concatenate([inner.low, [0.0, 0.0]]).astype(np.float32)
        high = np.concatenate([inner.high, [1.0, 1.0]]).astype(np.float32)
        goal = gym.spaces.Box(low[list(GOAL_DIMS)], high[list(GOAL_DIMS)], dtype=np.float32)
        self.observation_space = gym.spaces.Dict({
            "observation": gym.spaces.Box(low, high, dtype=np.float32),
            "achieved_goal": goal,
            "desired_goal": goal,
        })
        self._goal = np.array([*PAD, 1.0], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        push = options.get("push") if isinstance(options, Mapping) else None
        if push is None:
            state, info = self.env.reset(seed=seed, options=options)
        else:
            state, info = self._pushed_reset(seed, options or {}, check_push(push, "push"))
        return self._observe(state, landed=False, crashed=False), {**info, "is_success": 0.0}

    def _pushed_reset(self, seed: int | None, options: Mapping[str, Any],
                      push: tuple[float, float]) -> tuple[Any, dict[str, Any]]:
        noise = float(options.get("push_noise", 0.0))
        if not np.isfinite(noise) or noise < 0:
            raise QPRLError(f"push_noise must be a number >= 0, got {noise!r}.")
        inner: Any = self.env.unwrapped
        if seed is not None:  # what Env.reset(seed=seed) does, before the env draws anything
            inner._np_random, inner._np_random_seed = seeding.np_random(seed)
        real = inner.np_random
        draw = _PushDraw(real, push, noise)
        inner._np_random = draw
        try:
            state, info = self.env.reset(seed=None, options=options)
        finally:
            inner._np_random = real
        if draw.replaced != 2:
            raise QPRLError("LunarGoalEnv could not place the push: this gymnasium's "
                            "LunarLander no longer draws it as uniform(-1000, 1000).")
        return state, info

    def step(self, action: Any):
        state, reward, terminated, truncated, info = self.env.step(action)
        inner: Any = self.env.unwrapped
        crashed = bool(inner.game_over or (terminated and inner.lander.awake))
        landed = bool(not crashed and not inner.lander.awake and legs_touching(inner) == 2)
        obs = self._observe(state, landed=landed, crashed=crashed)
        success = float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])) <= GOAL_RADIUS
        return obs, reward, terminated, truncated, {**info, "is_success": float(success)}

    def _observe(self, state: Any, *, landed: bool, crashed: bool) -> dict[str, np.ndarray]:
        obs = np.empty(OBS_DIM, dtype=np.float32)
        obs[:STATE_DIM] = state
        obs[LANDED], obs[CRASHED] = float(landed), float(crashed)
        return {"observation": obs, "achieved_goal": obs[list(GOAL_DIMS)],
                "desired_goal": self._goal.copy()}
