"""What the waypoint planner plans on a maze, apart from how well the controller follows it.

For a QPRL or QRL checkpoint on PointMaze:

    python scripts/planner_routes.py CKPT [--reach 3] [--landmarks 2000] [--avoid-hazards]
        [--data-support CELL]

prints (1) how the learned distance between landmarks compares with the oracle's C*, by
distance band (a planner needs short distances right, not long ones), and (2) for each task
of the dataset's protocol, the planned route: the waypoints handed out when the agent is
moved onto each waypoint in turn, their cells, and the route's cost under the oracle against
C*. Needs the checkpoint's training dataset (the landmarks are its states).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.evaluation.planner import PlannedPolicy, PlannerConfig

BANDS = ((0, 3), (3, 6), (6, 10), (10, 20), (20, 60))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--reach", type=float, default=PlannerConfig.reach)
    p.add_argument("--landmarks", type=int, default=PlannerConfig.landmarks)
    p.add_argument("--pairs", type=int, default=500, help="landmark pairs for the calibration")
    p.add_argument("--avoid-hazards", action="store_true",
                   help="routes round the hazards, as `qprl eval --planner --avoid-hazards`")
    p.add_argument("--data-support", type=float, default=None, metavar="CELL",
                   help="cut edges that leave the data, as `qprl eval --data-support`")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    loaded = load_checkpoint(args.checkpoint)
    context = context_for_checkpoint(loaded)
    geometry, oracle = context.scenario.geometry, context.scenario.oracle
    dm = GoalDataModule(loaded.dataset_id, batch_size=1)
    dm.setup()
    policy = PlannedPolicy(loaded.model, dm, PlannerConfig(
        landmarks=args.landmarks, reach=args.reach, update_every=1,
        avoid_hazards=args.avoid_hazards, data_support=args.data_support),
        hazards=context.cost_model)
    graph = policy.graph
    print(f"{len(graph)} landmarks, graph built in {graph.build_seconds:.1f} s")
    rng = np.random.default_rng(0)
    i, j = rng.integers(0, len(graph), (2, args.pairs))
    d = graph.distance[i, j]
    c_star = oracle.paired(graph.goal_values[i], graph.goal_values[j])
    print("learned d against C* between landmarks:")
    for lo, hi in BANDS:
        band = (c_star >= lo) & (c_star < hi)
        if band.any():
            print(f"  C* in [{lo}, {hi}): {band.sum():4d} pairs, "
                  f"mean C* {c_star[band].mean():5.2f}, mean d {d[band].mean():5.2f}")
    print("planned routes (the agent moved onto each waypoint in turn):")
    for task in context.protocol.tasks:
        start = geometry.cell_to_xy(np.array(task.start))
        goal = geometry.cell_to_xy(np.array(task.goal))
        here, cells, cost = start, [tuple(task.start)], 0.0
        for _ in range(60):
            target = policy.waypoints(np.array([[*here, 0.0, 0.0]]), goal[None])[0]
            cost += oracle.optimal_cost(here, target)
            here = target.astype(np.float64)
            cells.append(tuple(int(v) for v in geometry.xy_to_cell(target)))
            if np.allclose(target, goal):
                break
        arrived = np.allclose(here, goal)
        c = oracle.optimal_cost(start, goal)
        print(f"  {task.name}: {'arrives' if arrived else 'does not arrive'} in "
              f"{len(cells) - 1} waypoints, route cost / C* {cost / c:.2f}; cells {cells}")
    context.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
