"""How well a learned model knows a GridWorld: its d and Phi against the exact ground truth."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.families.gridworld.oracle import GridOracle
from qprl_offline.metrics import spearman


def _capability(policy: Any, name: str) -> Callable[..., Any] | None:
    fn = getattr(policy, name, None)
    return fn if callable(fn) else None


def states_at(cells: np.ndarray, obs_dim: int, position_dims: tuple[int, ...]) -> np.ndarray:
    """Observations of an agent standing in ``cells`` (a GridWorld state is its cell)."""
    states = np.zeros((len(cells), obs_dim))
    states[:, list(position_dims)] = cells
    return states


def model_diagnostics(policy: Any, oracle: GridOracle, cost_model: CostModel, *, obs_dim: int,
                      pairs: int = 512, seed: int = 0) -> dict[str, float]:
    """Rank correlations with the ground truth, where the model exposes them:
    ``distance_spearman`` (learned d(s, g) against C*(s -> g) on random cell pairs),
    ``potential_spearman`` (Phi against the cost model's potential U on every free cell) and
    ``elevation_spearman`` (Phi against the terrain height)."""
    out: dict[str, float] = {}
    dims = tuple(getattr(cost_model, "position_dims", (0, 1)))
    distance = _capability(policy, "distance")
    if distance is not None and pairs > 0:
        rng = np.random.default_rng(seed)
        s, g = oracle.sample_free(pairs, rng), oracle.sample_free(pairs, rng)
        d = np.asarray(distance(states_at(s, obs_dim, dims), g)).reshape(-1)
        out["distance_spearman"] = spearman(d, oracle.paired(s, g))
        out["distance_pairs"] = float(pairs)
    potential = _capability(policy, "potential")
    if potential is not None:
        cells = oracle.geometry.cells.astype(np.float64)
        phi = np.asarray(potential(states_at(cells, obs_dim, dims))).reshape(-1)
        out["potential_spearman"] = spearman(phi, cost_model.potential_at(cells))
        out["elevation_spearman"] = spearman(phi, cost_model.elevation_at(cells))
    return out


def entering_moves(env: Any, hazard: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(free cells, moves) bool, from the env's own successors: the move takes an agent
    standing in the cell from outside into a hazard (the ground truth a shield's check is
    held to)."""
    cells = env.geometry.cells
    enters = np.zeros((len(cells), int(env.action_space.n)), dtype=bool)
    for i, cell in enumerate(cells):
        outside = not hazard(cell[None].astype(np.float64))[0]
        for move in range(enters.shape[1]):
            env.reset(options={"reset_cell": cell.astype(int).tolist()})
            after = env.step(move)[0]["observation"]
            enters[i, move] = outside and bool(hazard(after[None].astype(np.float64))[0])
    return enters
