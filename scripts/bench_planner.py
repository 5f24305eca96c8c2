"""What the waypoint planner costs on a checkpoint, apart from any evaluation.

    python scripts/bench_planner.py CKPT [--landmarks 1000 2000 4000] [--blocks 64 16]

For each landmark count and distance-matrix block size, builds the planner's graph over the
checkpoint's training states and prints where the build went (sampling landmarks, the learned
distance matrix, the edges), one Dijkstra per protocol task goal, and one waypoint choice for
a batch of task starts (the planner's own work in a control step, without the controller).
Block sizes change speed only: the script checks that every block gives the same distances. All
numbers come from this one run, on the threads asked for, so ratios between rows hold.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.evaluation.planner import PlannedPolicy, PlannerConfig


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--landmarks", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--blocks", type=int, nargs="+", default=[64, PlannerConfig.block])
    p.add_argument("--reach", type=float, default=3.0)
    p.add_argument("--steps", type=int, default=20, help="waypoint choices timed per row")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    loaded = load_checkpoint(args.checkpoint)
    context = context_for_checkpoint(loaded)
    geometry = context.scenario.geometry
    dm = GoalDataModule(loaded.dataset_id, batch_size=1)
    dm.setup()
    tasks = context.protocol.tasks
    starts = np.stack([np.concatenate([geometry.cell_to_xy(np.array(t.start)), [0.0, 0.0]])
                       for t in tasks]).astype(np.float32)
    goals = np.stack([geometry.cell_to_xy(np.array(t.goal)) for t in tasks]).astype(np.float32)
    print(f"{args.checkpoint}: {len(tasks)} task goals, {args.threads} thread(s), "
          f"torch {torch.__version__}")
    print(f"{'landmarks':>9} {'block':>5} {'build s':>8} {'sample':>7} {'distances':>9} "
          f"{'edges':>6} {'Dijkstra ms':>11} {'waypoints ms':>12}")
    for count in args.landmarks:
        reference = None
        for block in args.blocks:
            config = PlannerConfig(landmarks=count, reach=args.reach, block=block,
                                   update_every=1)
            policy = PlannedPolicy(loaded.model, dm, config)
            graph = policy.graph
            if reference is None:
                reference = graph.distance
            elif not np.allclose(graph.distance, reference, rtol=1e-5, atol=1e-5):
                print(f"block {block} changed the distance matrix", file=sys.stderr)
                return 1
            start = time.perf_counter()
            for goal in goals:
                policy.plan(goal)
            plan_ms = 1000 * (time.perf_counter() - start) / len(goals)
            policy.waypoints(starts, goals)  # plans each goal once, as an evaluation does
            start = time.perf_counter()
            for _ in range(args.steps):
                policy.routes.clear()  # every row chooses afresh, the worst case
                policy.waypoints(starts, goals)
            step_ms = 1000 * (time.perf_counter() - start) / args.steps
            stages = graph.stage_seconds
            print(f"{len(graph):9d} {block:5d} {graph.build_seconds:8.1f} "
                  f"{stages['landmarks']:7.1f} {stages['distances']:9.1f} "
                  f"{stages['edges']:6.1f} {plan_ms:11.0f} {step_ms:12.1f}")
            del policy, graph
    print(f"waypoints ms: one choice for all {len(tasks)} task starts at once (a control step "
          "of the evaluator, controller excluded)")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except QPRLError as err:  # a missing checkpoint or dataset: say so, no traceback
        print(f"bench_planner: {err}", file=sys.stderr)
        sys.exit(2)
