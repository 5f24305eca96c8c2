"""What the waypoint planner costs on a checkpoint, apart from any evaluation.

    python scripts/bench_planner.py CKPT [--landmarks 1000 2000 4000] [--walk 40] [--block 16]
                                         [--avoid-hazards]

For each landmark count, builds the planner's graph over the checkpoint's training states twice,
exhaustive (every edge searched, every landmark's distance computed at each waypoint choice:
``bound=False, prune_through=0``) and as shipped (dominated edges pruned, waypoints chosen by
branch and bound), and prints where the build went (sampling landmarks, the learned distance
matrix, the edges), the edges searched, one Dijkstra per protocol task goal, and the
planner's own work in a control step for a batch of task starts: the first choice (no
waypoint yet) and the average over a walk in which every start moves halfway to its waypoint
each step. The script checks that both builds give the same costs to every goal and hand out
the same waypoints along the walk. ``--block`` sets the distance matrix's rows per block (speed
only; run twice to compare). ``--avoid-hazards`` builds both graphs round the cost model's
hazards, whose segment tests then join the edges stage. All numbers come from this one run,
on the threads asked for, so ratios between rows hold.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import torch

from qprl_offline.costs import CostModel
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.evaluation.planner import PlannedPolicy, PlannerConfig


def measure(model: object, dm: GoalDataModule, config: PlannerConfig, starts: np.ndarray,
            goals: np.ndarray, walk: int, hazards: CostModel) -> dict[str, object]:
    """Build one planner and time its build, its plans and its waypoint choices."""
    policy = PlannedPolicy(model, dm, config, hazards=hazards)
    graph = policy.graph
    start = time.perf_counter()
    costs = [policy.plan(goal).cost_to_goal for goal in goals]
    plan_ms = 1000 * (time.perf_counter() - start) / len(goals)
    policy.waypoints(starts, goals)  # plans each goal once, as an evaluation does
    repeats = 5
    start = time.perf_counter()
    for _ in range(repeats):
        policy.routes.clear()  # every row chooses afresh
        policy.waypoints(starts, goals)
    first_ms = 1000 * (time.perf_counter() - start) / repeats
    policy.routes.clear()
    policy.stats.update(choices=0, distances=0)  # d/choice: the walk's own
    obs, handed = starts.copy(), []
    start = time.perf_counter()
    for _ in range(walk):
        targets = policy.waypoints(obs, goals)
        handed.append(targets)
        obs = obs.copy()
        obs[:, graph.goal_dims] += 0.5 * (targets - obs[:, graph.goal_dims])
    walk_ms = 1000 * (time.perf_counter() - start) / walk
    return {"build_s": graph.build_seconds, "stages": graph.stage_seconds,
            "edges": int(graph.reversed.nnz), "plan_ms": plan_ms, "first_ms": first_ms,
            "walk_ms": walk_ms, "per_choice": policy.summary()["distances_per_choice"],
            "costs": costs, "walk": np.stack(handed)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--landmarks", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--reach", type=float, default=3.0)
    p.add_argument("--walk", type=int, default=40, help="control steps of the walk")
    p.add_argument("--block", type=int, default=PlannerConfig.block,
                   help="landmark rows per block of the distance matrix")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--avoid-hazards", action="store_true",
                   help="route round the cost model's hazards (segment tests on every edge)")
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
          f"torch {torch.__version__}"
          + (", routes round hazards" if args.avoid_hazards else ""))
    print(f"{'landmarks':>9} {'search':>10} {'build s':>8} {'sample':>7} {'distances':>9} "
          f"{'edges':>6} {'edges kept':>10} {'Dijkstra ms':>11} {'first ms':>8} "
          f"{'walk ms':>7} {'d/choice':>8}")
    for count in args.landmarks:
        shipped = PlannerConfig(landmarks=count, reach=args.reach, update_every=1,
                                block=args.block, avoid_hazards=args.avoid_hazards)
        runs = {name: measure(loaded.model, dm, config, starts, goals, args.walk,
                              context.cost_model)
                for name, config in (("exhaustive", dataclasses.replace(
                    shipped, bound=False, prune_through=0)), ("bounded", shipped))}
        reference, other = runs.values()
        if not all(np.allclose(a, b, rtol=1e-9, atol=1e-9)
                   for a, b in zip(reference["costs"], other["costs"], strict=True)):
            print(f"{count} landmarks: pruning the graph changed a cost to a goal",
                  file=sys.stderr)
            return 1
        if not np.array_equal(reference["walk"], other["walk"]):
            print(f"{count} landmarks: the bounded choice handed out other waypoints",
                  file=sys.stderr)
            return 1
        for name, row in runs.items():
            stages = row["stages"]
            print(f"{count:9d} {name:>10} {row['build_s']:8.1f} {stages['landmarks']:7.1f} "
                  f"{stages['distances']:9.1f} {stages['edges']:6.1f} {row['edges']:10d} "
                  f"{row['plan_ms']:11.0f} {row['first_ms']:8.1f} {row['walk_ms']:7.2f} "
                  f"{row['per_choice']:8.0f}")
    print(f"first ms: one waypoint choice for all {len(tasks)} task starts at once, none "
          f"heading anywhere yet; walk ms: the mean control step over {args.walk} steps of a "
          "walk halfway to each waypoint (the controller excluded); d/choice: landmarks whose "
          "distance a choice computed")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except QPRLError as err:  # a missing checkpoint or dataset: say so, no traceback
        print(f"bench_planner: {err}", file=sys.stderr)
        sys.exit(2)
