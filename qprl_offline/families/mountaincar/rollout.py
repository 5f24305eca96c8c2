"""Running a goal policy on one MountainCar task: the loop the scenario's C* reference, the
expert's measurement and the tests share."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.mountaincar.costs import HillEffortConfig, HillEffortCostModel
from qprl_offline.families.mountaincar.expert import MountainCarExpert, MountainCarExpertConfig
from qprl_offline.families.mountaincar.goals import GoalMountainCar
from qprl_offline.families.mountaincar.tasks import draw_task
from qprl_offline.families.mountaincar.track import is_discrete


@dataclass(frozen=True)
class Rollout:
    """One episode: whether it reached the target, its steps and its summed cost."""

    success: bool
    steps: int
    cost: float
    """Summed step cost up to and including the step that reached the target."""


def run_task(env: gym.Env, policy: Any, cost_model: CostModel, start: tuple[float, float],
             target: float, *, radius: float, horizon: int, seed: int = 0) -> Rollout:
    """Roll ``policy`` out in ``env`` (a GoalMountainCar) from ``start`` (position, velocity)
    until it reaches ``target`` or ``horizon`` steps pass, charging ``cost_model``."""
    obs, _ = env.reset(seed=seed, options={"start": list(start), "target": float(target),
                                           "goal_radius": float(radius)})
    total = 0.0
    for step in range(1, horizon + 1):
        action = policy.act(obs["observation"][None], obs["desired_goal"][None])
        before = obs["observation"]
        obs, _, terminated, truncated, _ = env.step(action[0])
        total += float(cost_model.cost(before[None], action, obs["observation"][None])[0])
        if terminated:
            return Rollout(True, step, total)
        if truncated:
            break
    return Rollout(False, horizon, total)


def expert_summary(env_id: str, episodes: int, horizon: int, noisy: bool, seed: int = 0
                   ) -> str:
    """Success rate, mean and largest steps and mean asymmetric cost of the default expert
    on ``episodes`` random tasks (random starts at rest, random targets)."""
    env = GoalMountainCar(gym.make(env_id, max_episode_steps=horizon))
    rng = np.random.default_rng(seed)
    expert = MountainCarExpert(discrete=is_discrete(env), rng=np.random.default_rng(seed + 1))
    if not noisy:
        expert = expert.noise_free()
    cost = HillEffortCostModel(HillEffortConfig())
    runs = []
    for _ in range(episodes):
        start, target = draw_task(rng, min_gap=2 * 0.05)
        runs.append(run_task(env, expert, cost, (start, 0.0), target, radius=0.05,
                             horizon=horizon))
    env.close()
    ok = [r for r in runs if r.success]
    steps = [r.steps for r in ok]
    mean_cost = float(np.mean([r.cost for r in ok])) if ok else math.nan
    return (f"{len(ok)} of {episodes} reached ({env_id}, {horizon} steps), "
            f"{np.mean(steps) if ok else math.nan:.1f} steps on average "
            f"(max {max(steps) if ok else 0}), cost {mean_cost:.2f} "
            f"(asymmetric; config {MountainCarExpertConfig()})")


def main(argv: list[str] | None = None) -> int:
    """Print the expert's success rate, steps and cost on random tasks, noise free and
    noisy."""
    parser = argparse.ArgumentParser(description="Measure the MountainCar expert.")
    parser.add_argument("--env", default="MountainCar-v0")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--horizon", type=int, default=300)
    args = parser.parse_args(argv)
    for noisy in (False, True):
        print(("noisy: " if noisy else "noise free: ")
              + expert_summary(args.env, args.episodes, args.horizon, noisy))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
