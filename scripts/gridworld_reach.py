"""How well a GridWorld policy reaches nearby cells: the local skill a waypoint planner needs.

For each Manhattan radius, draws (start, goal) pairs of free cells that far apart (seeded),
runs the checkpoint greedily for 4 x radius + 10 steps and prints the share that arrives.
A goal across a wall needs a detour, so even a perfect policy needs more moves than the
radius; the step allowance covers the shipped map's detours.

    python scripts/gridworld_reach.py CKPT [--pairs 150] [--radii 1 2 3 5 8]
"""

from __future__ import annotations

import argparse

import numpy as np

from qprl_offline.evaluation.context import load_checkpoint
from qprl_offline.evaluation.policies import ModelPolicy
from qprl_offline.families.gridworld.env import AsymGridWorldEnv


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--pairs", type=int, default=150, help="pairs per radius")
    parser.add_argument("--radii", type=int, nargs="+", default=[1, 2, 3, 5, 8])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    policy = ModelPolicy(load_checkpoint(args.checkpoint).model)
    env = AsymGridWorldEnv()
    cells = env.geometry.cells.astype(np.int64)
    rng = np.random.default_rng(args.seed)
    print(f"{args.checkpoint}: greedy, {args.pairs} pairs per radius, seed {args.seed}")
    for radius in args.radii:
        arrived = tried = 0
        for _ in range(args.pairs):
            start = cells[rng.integers(len(cells))]
            ring = cells[np.abs(cells - start).sum(axis=1) == radius]
            if not len(ring):
                continue
            goal = ring[rng.integers(len(ring))]
            obs, _ = env.reset(options={"reset_cell": start.tolist(), "goal_cell": goal.tolist()})
            terminated = False
            for _ in range(4 * radius + 10):
                action = policy.act(obs["observation"][None], obs["desired_goal"][None])
                obs, _, terminated, _, _ = env.step(np.asarray(action).reshape(-1)[0])
                if terminated:
                    break
            arrived += int(terminated)
            tried += 1
        print(f"  Manhattan radius {radius}: {arrived}/{tried} arrive ({arrived / tried:.0%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
