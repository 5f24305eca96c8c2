"""How well a learned model knows a maze: its d and Phi against the oracle's ground truth."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.pointmaze.oracle import CostOracle
from qprl_offline.metrics import spearman


def _capability(policy: Any, name: str) -> Callable[..., Any] | None:
    fn = getattr(policy, name, None)
    return fn if callable(fn) else None


def states_at(
    policy: Any, xy: np.ndarray, obs_dim: int, position_dims: Sequence[int]
) -> np.ndarray:
    """Observations at rest at positions xy: the policy's own goal lifting if it has one."""
    lift = _capability(policy, "lift_goals")
    if lift is not None:
        states = np.asarray(lift(xy), dtype=np.float64)
        if states.shape == (len(xy), obs_dim):
            states = states.copy()
            states[:, list(position_dims)] = xy
            vel = [d for d in range(obs_dim) if d not in position_dims]
            states[:, vel] = 0.0
            return states
    states = np.zeros((len(xy), obs_dim))
    states[:, list(position_dims)] = xy
    return states


def model_diagnostics(
    policy: Any,
    oracle: CostOracle,
    cost_model: CostModel,
    *,
    obs_dim: int,
    pairs: int = 512,
    seed: int = 0,
) -> dict[str, float]:
    """Rank correlations of the model with the ground truth, where the model exposes them.

    - ``distance_spearman``: learned d(s, g) against the oracle's C*(s -> g) on random
      free-space pairs (quasimetric fidelity; 1 is perfect).
    - ``potential_spearman``: learned Phi against the cost model's potential (the part of
      the cost that only depends on the end points), and ``elevation_spearman`` against h.
    """
    out: dict[str, float] = {}
    dims = list(getattr(cost_model, "position_dims", (0, 1)))
    rng = np.random.default_rng(seed)
    distance = _capability(policy, "distance")
    if distance is not None and pairs > 0:
        s_xy = oracle.sample_free(pairs, rng)
        g_xy = oracle.sample_free(pairs, rng)
        c_star = oracle.paired(s_xy, g_xy)
        d = np.asarray(distance(states_at(policy, s_xy, obs_dim, dims), g_xy)).reshape(-1)
        out["distance_spearman"] = spearman(d, c_star)
        out["distance_pairs"] = float(pairs)
    potential = _capability(policy, "potential")
    if potential is not None:
        xy = oracle.node_xy
        phi = np.asarray(potential(states_at(policy, xy, obs_dim, dims))).reshape(-1)
        out["potential_spearman"] = spearman(phi, cost_model.potential_at(xy))
        out["elevation_spearman"] = spearman(phi, cost_model.elevation_at(xy))
    return out
