"""The MountainCar track and its physics, shared by the goal wrapper, the cost, the expert
and the scenario: one place for the numbers of gymnasium's two MountainCar envs.

Both envs (``MountainCar-v0``: Discrete(3) actions; ``MountainCarContinuous-v0``: Box(1))
move a car on the curve y = sin(3 x), x in [-1.2, 0.6], with

    v' = clip(v + force_term - GRAVITY * cos(3 x), -0.07, 0.07),   x' = clip(x + v', -1.2, 0.6)

(force_term = (a - 1) * 0.001 for action a in {0, 1, 2}, or clip(a, -1, 1) * 0.0015), the
velocity zeroed at the left wall only. ``height`` h = sin(3 x) is the track's shape (the
renderer draws 0.45 h + 0.55), its ``slope`` dh/dx = 3 cos(3 x), and gravity derives from the
potential V = GRAVITY / 3 * h, so ``energy`` E = v^2 / 2 + V is what the engine pumps up and
what a coasting car keeps (up to the integrator's drift). The valley bottom is at
x = -pi/6, the right hill's crest at x = pi/6 (0.524): beyond it the track falls again
towards the right wall at 0.6, where the env clips the position but keeps the velocity, so
a car that crosses the crest sits pressed against the wall until it pushes back for tens of
steps (the env never meant it to go there: it stops at the flag).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

MIN_POSITION = -1.2
"""The left wall (inelastic: the velocity is zeroed there)."""
MAX_POSITION = 0.6
"""The right wall (the position is clipped, the velocity kept)."""
MAX_SPEED = 0.07
"""|v| is clipped to this."""
GRAVITY = 0.0025
"""Both envs' gravity term: v' gets - GRAVITY * cos(3 x) per step."""
VALLEY_BOTTOM = -math.pi / 6
"""Where h = sin(3 x) is lowest (-1)."""
RIGHT_CREST = math.pi / 6
"""The right hill's crest, h = 1; the flag of either env lies just before it."""
WEAKEST_PUSH = 0.001
"""Velocity change of a full push in MountainCar-v0 (the continuous env's is 0.0015)."""

DISCRETE_ENTRY = "gymnasium.envs.classic_control.mountain_car:MountainCarEnv"
CONTINUOUS_ENTRY = (
    "gymnasium.envs.classic_control.continuous_mountain_car:Continuous_MountainCarEnv")
ENTRY_POINTS = (DISCRETE_ENTRY, CONTINUOUS_ENTRY)
"""Entry points of the two envs this family drives."""


def height(x: np.ndarray | float) -> np.ndarray:
    """h = sin(3 x): the track's shape, -1 at the valley bottom, 1 on the right crest."""
    return np.sin(3.0 * np.asarray(x, dtype=np.float64))


def slope(x: np.ndarray | float) -> np.ndarray:
    """dh/dx = 3 cos(3 x): > 0 where the track rises to the right, < 0 where it rises to
    the left (on the left hill and past the right crest)."""
    return 3.0 * np.cos(3.0 * np.asarray(x, dtype=np.float64))


def potential_energy(x: np.ndarray | float) -> np.ndarray:
    """V = GRAVITY / 3 * sin(3 x), the potential of the envs' gravity term (per unit mass)."""
    return GRAVITY / 3.0 * height(x)


def energy(x: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
    """E = v^2 / 2 + V(x): what the engine adds when it pushes along the motion."""
    v = np.asarray(v, dtype=np.float64)
    return 0.5 * v * v + potential_energy(x)


def highest_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The largest V on the track between positions a and b (elementwise): the energy a car
    needs to coast from one to the other. V has one interior maximum on the track, the
    right crest; elsewhere it is largest at an end."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    top = np.maximum(potential_energy(lo), potential_energy(hi))
    crest = (lo < RIGHT_CREST) & (RIGHT_CREST < hi)
    return np.where(crest, potential_energy(RIGHT_CREST), top)


def runs_over_the_crest(x: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
    """Whether a car at (x, v) ends up past the right crest even braking at full force all
    the way (the weaker engine's): it is past the crest already, or moving right with more
    energy above the crest's level than braking can take off before it."""
    x = np.asarray(x, dtype=np.float64)
    surplus = energy(x, v) - potential_energy(RIGHT_CREST)
    before = (np.asarray(v) > 0) & (surplus > WEAKEST_PUSH * (RIGHT_CREST - x))
    return (x >= RIGHT_CREST) | before


def is_mountaincar(env: gym.Env) -> bool:
    """Whether ``env`` is (a wrapper of) one of gymnasium's two MountainCar envs."""
    from gymnasium.envs.classic_control.continuous_mountain_car import (
        Continuous_MountainCarEnv,
    )
    from gymnasium.envs.classic_control.mountain_car import MountainCarEnv

    return isinstance(env.unwrapped, (MountainCarEnv, Continuous_MountainCarEnv))


def is_discrete(env: gym.Env) -> bool:
    """Whether the env takes the Discrete(3) actions of MountainCar-v0."""
    return isinstance(env.action_space, gym.spaces.Discrete)
