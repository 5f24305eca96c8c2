"""The braking lookahead's linear model of a dataset, fitted over every logged step and
trimmed of the steps it explains worst (wall contacts): gain, damping, and how hard each fit
thinks the agent can brake at a given speed.

    python scripts/fit_dynamics.py --dataset qprl/pointmaze-medium-asym-v0 [--speed 4.6]
"""

from __future__ import annotations

import argparse

import numpy as np

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.lookahead import LinearDynamics
from qprl_offline.families.registry import resolve_cost_model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataset", default="qprl/pointmaze-medium-asym-v0",
                        help="a relabelled dataset (its cost model names the position dims)")
    parser.add_argument("--speed", type=float, default=4.6,
                        help="speed (m/s) at which to compare the braking each fit predicts")
    args = parser.parse_args(argv)
    dm = GoalDataModule(args.dataset, batch_size=1)
    dm.setup()
    if dm.cost_model_config is None:
        parser.error(f"{args.dataset} carries no cost model; name a relabelled dataset.")
    dims = tuple(resolve_cost_model(dm.cost_model_config).position_dims)
    braking = {}
    for name, passes in (("every step", 0), ("trimmed (the shield's)", 3)):
        model = LinearDynamics.fit(dm.train_transitions, dims, passes=passes)
        w_obs, w_act = model.weights[:model.obs_dim], model.weights[model.obs_dim:-1]
        # the velocity along the first position axis: the other dim that position integrates
        drives = np.abs(w_obs[:, dims[0]])
        drives[dims[0]] = -1.0
        vel = int(drives.argmax())
        gain = float(np.abs(w_act[:, vel]).max())
        damping = float(-w_obs[vel, vel])
        braking[name] = gain + damping * args.speed
        print(f"{name}: dv = {gain:.4f} a - {damping:.4f} v per step; full braking at "
              f"{args.speed} m/s takes {braking[name]:.4f} m/s off per step")
    ratio = braking["every step"] / braking["trimmed (the shield's)"]
    print(f"the fit over every step brakes {100 * (ratio - 1):.0f}% harder than the trimmed one")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except QPRLError as exc:
        raise SystemExit(f"error: {exc}") from None
