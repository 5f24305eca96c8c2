"""Does a PointMaze controller head for a near goal from rest, or only at the data's speed?

    MINARI_DATASETS_PATH=... python scripts/start_from_rest.py CKPT [CKPT ...]
        [--protocol eval/pointmaze-giant-short.yaml] [--speeds 0 1 3 5] [--ahead 40]

Every evaluation episode starts at rest, but a noisy expert's data may pass a cell only at
top speed in one direction. A controller that learned to read its direction from the
velocity then pushes the wrong way from rest and stalls below a goal one cell away. After the
share of the training data's goal segments that start at rest (speed under the expert's
REST_SPEED), this prints for each task of the protocol (start and goal cells), per
checkpoint, the actor's action along the start-to-goal direction (positive: towards the
goal) from the start cell's centre at each speed along that direction, and, from the
checkpoint's training data, how many logged states in the start cell reach the goal cell
within ``--ahead`` steps and their median speed along the direction. PointMaze only
(observations are x, y, vx, vy).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.families.pointmaze.expert import REST_SPEED
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.families.protocols import load_protocol


def logged_approaches(dm: GoalDataModule, cells: np.ndarray, start: tuple[int, int],
                      goal: tuple[int, int], direction: np.ndarray, ahead: int
                      ) -> tuple[int, float]:
    """Logged states in the start cell whose trajectory is in the goal cell ``ahead`` steps
    later (or at its end, if sooner), and their median speed along ``direction`` (``cells``:
    each training state's cell)."""
    t = dm.train_transitions
    here = np.flatnonzero((cells == start).all(axis=1))
    later = np.minimum(here + ahead, t.trajectory_end[here])
    heading = here[(cells[later] == goal).all(axis=1)]
    if not heading.size:
        return 0, float("nan")
    return int(heading.size), float(np.median(t.observations[heading, 2:4] @ direction))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--protocol", default="eval/pointmaze-giant-short.yaml")
    p.add_argument("--speeds", type=float, nargs="+", default=[0.0, 1.0, 3.0, 5.0])
    p.add_argument("--ahead", type=int, default=40, help="steps within which a logged state "
                   "must reach the goal cell to count as heading there")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    try:
        protocol = load_protocol(args.protocol)
        loaded = [load_checkpoint(c) for c in args.checkpoints]
        geometry = getattr(context_for_checkpoint(loaded[0], protocol).scenario, "geometry",
                           None)
        if not isinstance(geometry, MazeGeometry):
            raise QPRLError(f"{args.checkpoints[0]!r} was not trained on PointMaze data; this "
                            "study reads PointMaze positions and velocities. Pass PointMaze "
                            "checkpoints.")
        dm = GoalDataModule(loaded[0].dataset_id, batch_size=1)
        dm.setup()
    except QPRLError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    names = [f"{type(c.model).__name__}:{c.path}" for c in loaded]
    t = dm.train_transitions
    firsts = np.flatnonzero(np.r_[True, np.diff(t.trajectory_index) != 0])
    resting = np.linalg.norm(t.observations[firsts, 2:4], axis=1) < REST_SPEED
    cells = geometry.xy_to_cell(t.observations[:, :2])
    print(f"{loaded[0].dataset_id}: {resting.mean():.1%} of its {firsts.size} training "
          "segments start at rest")
    print(f"protocol {args.protocol}; data {loaded[0].dataset_id}; action along the "
          "start-to-goal direction (positive: towards the goal), per speed along it")
    for task in protocol.tasks:
        start, goal = tuple(task.start), tuple(task.goal)
        a, b = geometry.cell_to_xy(np.asarray(start)), geometry.cell_to_xy(np.asarray(goal))
        direction = (b - a) / np.linalg.norm(b - a)
        count, speed = logged_approaches(dm, cells, start, goal, direction, args.ahead)
        print(f"{task.name}: {start} -> {goal}; {count} logged states head there, median "
              f"speed {speed:.2f} along the way")
        obs = np.array([[*a, *(v * direction)] for v in args.speeds], dtype=np.float32)
        goals = np.repeat(b[None].astype(np.float32), len(obs), axis=0)
        for name, ckpt in zip(names, loaded, strict=True):
            along = np.asarray(ckpt.model.act(obs, goals)) @ direction
            cells = "  ".join(f"v={v:g}: {x:+.2f}" for v, x in zip(args.speeds, along,
                                                                   strict=True))
            print(f"  {name}\n    {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
