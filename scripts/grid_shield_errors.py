"""Which GridWorld moves a shield's check gets wrong, against the env's own successors.

For every free cell and move, the env says whether the move enters a hazard; each check
(a learned Q_c at each delta, and the one-step lookahead through a linear model of the
dataset's logged moves) says whether it would block it. A blocked safe move beside a hazard
is a detour the shield forces on the route; a passed entering move is an entry it lets
through.

    python scripts/grid_shield_errors.py --dataset qprl/gridworld-asym-v0 \\
        --critic QC0.ckpt [QC1.ckpt ...] [--deltas 0.1 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import load_checkpoint
from qprl_offline.evaluation.lookahead import BrakingLookahead, LinearDynamics
from qprl_offline.families.gridworld.diagnostics import entering_moves
from qprl_offline.families.gridworld.env import AsymGridWorldEnv
from qprl_offline.families.registry import resolve_cost_model


def report(name: str, blocked: np.ndarray, enters: np.ndarray) -> None:
    print(f"| {name} | {int((blocked & ~enters).sum())} | {int((~blocked & enters).sum())} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataset", default="qprl/gridworld-asym-v0",
                        help="the relabelled dataset (its cost model gives the hazards)")
    parser.add_argument("--critic", nargs="*", default=[], help="constraint-critic checkpoints")
    parser.add_argument("--deltas", type=float, nargs="+", default=[0.1, 0.5])
    args = parser.parse_args(argv)
    dm = GoalDataModule(args.dataset, batch_size=1)
    dm.setup()
    if dm.cost_model_config is None:
        parser.error(f"{args.dataset} carries no cost model; name a relabelled dataset.")
    cost = resolve_cost_model(dm.cost_model_config)
    env = AsymGridWorldEnv()
    enters = entering_moves(env, cost.hazard)
    cells = env.geometry.cells.astype(np.float32)
    every = np.broadcast_to(np.eye(4, dtype=np.float32), (len(cells), 4, 4)).copy()
    print(f"{args.dataset}: {enters.size} (cell, move) pairs, {int(enters.sum())} enter a hazard")
    print("\n| Check | Safe moves blocked | Entering moves passed |\n| --- | --- | --- |")
    logged = dm.train_transitions
    dynamics = LinearDynamics.fit(logged, tuple(cost.position_dims))
    lookahead = BrakingLookahead(dynamics, cost.hazard, horizon=1)
    report("one-step lookahead", lookahead.constraint_values(cells, every) > 0.5, enters)
    for path in args.critic:
        values = load_checkpoint(path).model.constraint_values(cells, every)
        for delta in args.deltas:
            report(f"Q_c {path} at delta {delta}", values > delta, enters)
    # the same model on the logged steps themselves: predicted entries against the logged ones
    rows = logged.valid_indices
    now = cost.hazard(logged.observations[rows].astype(np.float64))
    truly = cost.hazard(logged.observations[rows + 1].astype(np.float64)) & ~now
    foreseen = cost.hazard(dynamics.step(logged.observations[rows].astype(np.float64),
                                         logged.actions[rows].astype(np.float64))) & ~now
    print(f"\nLogged steps: {len(rows)}, {int(truly.sum())} enter a hazard; the lookahead's "
          f"model predicts {int((truly & foreseen).sum())} of them, and "
          f"{int((foreseen & ~truly).sum())} entries that did not happen.")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except QPRLError as exc:  # a missing checkpoint or dataset: one paragraph, no traceback
        raise SystemExit(f"error: {exc}") from None
