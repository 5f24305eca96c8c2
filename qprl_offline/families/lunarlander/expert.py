"""The LunarLander expert: gymnasium's own ``heuristic(env, s)`` controller, with noise.

gymnasium ships a PD-style lander (``gymnasium.envs.box2d.lunar_lander.heuristic``) for
both action spaces: it tilts towards the pad, descends at a height target proportional to
the horizontal offset, and after touchdown only brakes the fall. This expert calls it on the
8-dim state of every row and adds D4RL-style noise: with probability ``epsilon`` a
uniformly random discrete action, or Gaussian noise of std ``action_noise_std`` on the
continuous [main, lateral] before clipping to [-1, 1]. It ignores the desired goal: there is
one pad, at the centre.

It implements the goal policy protocol ``act(observation (N, 10), desired_goal (N, 3))``,
returning (N,) int64 action indices (discrete) or (N, 2) float32 actions (continuous).

Measured with :func:`landing_rate` (success = landed at rest on both legs within 0.2 of the
pad's centre, ``goal_env``), 100 seeded episodes each, the env's 1000-step limit:

    discrete,   noise free: 18 of seeds 0..19, 86 of 0..99 (4 crash, 9 come to rest beside
                the pad, 1 hovers to the limit); 253 steps on average
    discrete,   epsilon 0.05 (the recipe's): 74 of 100 (16 crash); 0.1: 67 (29 crash)
    continuous, noise free: 20 of seeds 0..19, 99 of 0..99 (1 crash); 207 steps
    continuous, std 0.3 (the recipe's): 98 of 100 (1 crash, 250 steps); 0.4: 84 (484
                steps: the rest mostly hover to the limit); 0.45: 34

    .venv/bin/python -m qprl_offline.families.lunarlander.expert --episodes 100 [--continuous]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.lunarlander.goal_env import (
    CRASHED,
    GOAL_RADIUS,
    LANDED,
    OBS_DIM,
    STATE_DIM,
    LunarGoalEnv,
    lunar_module,
)

DISCRETE_ACTIONS = 4


@dataclass(frozen=True)
class LunarLanderExpertConfig:
    """Noise of the heuristic expert (the recipe's ``controller`` block); each setting acts
    on its own action space."""

    epsilon: float = 0.05
    """Discrete actions: probability of a uniformly random action instead of the heuristic's."""
    action_noise_std: float = 0.3
    """Continuous actions: std of the Gaussian noise on [main, lateral] before clipping."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < 0):
                raise QPRLError(f"LunarLander expert setting {f.name} must be a number >= 0, "
                                f"got {value!r}.")
        if self.epsilon > 1:
            raise QPRLError(f"LunarLander expert setting epsilon is a probability in [0, 1], "
                            f"got {self.epsilon!r}.")


class _HeuristicEnv:
    """What ``heuristic(env, s)`` reads of its env: ``env.unwrapped.continuous``."""

    def __init__(self, continuous: bool) -> None:
        self.continuous = continuous
        self.unwrapped = self


class LunarLanderExpert:
    """gymnasium's heuristic lander plus noise; a goal policy for LunarGoalEnv."""

    def __init__(self, config: LunarLanderExpertConfig | None = None, *, continuous: bool,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config or LunarLanderExpertConfig()
        self.continuous = bool(continuous)
        self.rng = rng if rng is not None else np.random.default_rng()
        self._env = _HeuristicEnv(self.continuous)
        self._heuristic = lunar_module().heuristic

    def noise_free(self) -> LunarLanderExpert:
        """The same controller without noise (evaluation, C*, tests)."""
        quiet = replace(self.config, epsilon=0.0, action_noise_std=0.0)
        return LunarLanderExpert(quiet, continuous=self.continuous, rng=self.rng)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] not in (STATE_DIM, OBS_DIM):
            raise QPRLError(f"LunarLanderExpert.act expects observations (N, {OBS_DIM}) (or the "
                            f"env's (N, {STATE_DIM}) states), got {obs.shape}.")
        rows = [self._heuristic(self._env, s[:STATE_DIM]) for s in obs]
        if self.continuous:
            action = np.asarray(rows, dtype=np.float64).reshape(len(obs), 2)
            if self.config.action_noise_std > 0:
                action = action + self.rng.normal(0.0, self.config.action_noise_std,
                                                  action.shape)
            return np.clip(action, -1.0, 1.0).astype(np.float32)
        action = np.asarray(rows, dtype=np.int64).reshape(len(obs))
        if self.config.epsilon > 0:
            explore = self.rng.random(len(obs)) < self.config.epsilon
            action = np.where(explore, self.rng.integers(DISCRETE_ACTIONS, size=len(obs)),
                              action)
        return action


# ----- rolling the expert out -----------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """How one episode ended."""

    success: bool
    """Landed within the radius of the pad's centre."""
    crashed: bool
    landed: bool
    """At rest on both legs, on the pad or not."""
    steps: int
    cost: float
    """Summed step cost under the cost model given (NaN without one)."""


def rollout(env: gym.Env, policy: Any, seed: int, options: dict[str, Any] | None = None,
            cost_model: CostModel | None = None, radius: float = GOAL_RADIUS) -> Outcome:
    """One episode of ``policy`` in a LunarGoalEnv until it ends (termination or the env's
    time limit), with its cost under ``cost_model``; success is the evaluator's test, the
    final achieved goal within ``radius`` of the desired one."""
    obs, _ = env.reset(seed=seed, options=options)
    total, steps = 0.0, 0
    while True:
        action = policy.act(obs["observation"][None], obs["desired_goal"][None])[0]
        before = obs["observation"]
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if cost_model is not None:
            total += float(cost_model.cost(before, action, obs["observation"]))
        if terminated or truncated:
            break
    gap = float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]))
    return Outcome(success=gap <= radius, crashed=bool(obs["observation"][CRASHED]),
                   landed=bool(obs["observation"][LANDED]), steps=steps,
                   cost=total if cost_model is not None else math.nan)


def landing_rate(expert: LunarLanderExpert, episodes: int, first_seed: int = 0,
                 horizon: int = 1000) -> dict[str, float]:
    """Run ``episodes`` seeded episodes (seeds first_seed, first_seed + 1, ...) of the env's
    own starts: the share that landed on the pad, crashed, came to rest elsewhere, and the
    mean episode length."""
    env = LunarGoalEnv(gym.make("LunarLander-v3", continuous=expert.continuous,
                                max_episode_steps=horizon))
    try:
        runs = [rollout(env, expert, first_seed + k) for k in range(episodes)]
    finally:
        env.close()
    return {"success": float(np.mean([r.success for r in runs])),
            "crashed": float(np.mean([r.crashed for r in runs])),
            "off_pad": float(np.mean([r.landed and not r.success for r in runs])),
            "steps": float(np.mean([r.steps for r in runs]))}


def main(argv: list[str] | None = None) -> int:
    """Print the expert's landing rates, noise free and at the given noise."""
    parser = argparse.ArgumentParser(description="Measure the LunarLander heuristic expert.")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--continuous", action="store_true")
    parser.add_argument("--noise", type=float, default=None,
                        help="epsilon (discrete) or action_noise_std (continuous)")
    args = parser.parse_args(argv)
    config = LunarLanderExpertConfig()
    if args.noise is not None:
        key = "action_noise_std" if args.continuous else "epsilon"
        config = replace(config, **{key: args.noise})
    noisy = LunarLanderExpert(config, continuous=args.continuous, rng=np.random.default_rng(0))
    noise = config.action_noise_std if args.continuous else config.epsilon
    for name, expert in (("noise free", noisy.noise_free()), (f"noise {noise}", noisy)):
        r = landing_rate(expert, args.episodes)
        print(f"{name}: landed on the pad {r['success']:.2f}, crashed {r['crashed']:.2f}, at "
              f"rest off the pad {r['off_pad']:.2f}, {r['steps']:.0f} steps on average over "
              f"{args.episodes} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
