"""Exact optimal costs on a GridWorld: Dijkstra over the grid graph under a cost model.

The graph's nodes are the free cells and its directed edges the four moves between free
neighbours, each charged what the cost model charges for that step (climbing and
descending differ, so C*(s -> g) and C*(g -> s) do too). A policy that only moves between
cells can do nothing the graph lacks (a bump only adds cost), so C* is the exact optimum of
the env, not an approximation, and ``cost / C*`` is exactly 1 for an optimal episode.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.gridworld.geometry import GridGeometry

_TIE_TOLERANCE = 1e-9
"""Relative slack within which two actions count as equally good (the first one wins)."""
_GOALS_PER_CHUNK = 256
"""Goals per block when the greedy-action table is built (bounds its memory)."""


class GridOracle:
    """C* between every pair of free cells under one cost model (all pairs, computed once)."""

    def __init__(self, geometry: GridGeometry, cost_model: CostModel) -> None:
        self.geometry = geometry
        self.cost_model = cost_model
        cells = geometry.cells.astype(np.float64)
        succ = geometry.successors
        self.step_costs = np.asarray(
            cost_model.segment_cost(np.broadcast_to(cells[:, None, :], (*succ.shape, 2)),
                                    cells[succ]), dtype=np.float64)
        """(N, 4): what each action costs from each cell (a bump's cost where it bumps)."""
        if not (np.isfinite(self.step_costs).all() and (self.step_costs > 0).all()):
            raise QPRLError(f"Cost model {cost_model!r} charges a non-positive or non-finite "
                            "cost for some move of the map; shortest paths need every step to "
                            "cost more than 0.")
        n = len(cells)
        moves = succ != np.arange(n)[:, None]
        src = np.repeat(np.arange(n), succ.shape[1]).reshape(succ.shape)
        graph = csr_matrix((self.step_costs[moves], (src[moves], succ[moves])), shape=(n, n))
        self.costs = dijkstra(graph, directed=True)
        """(N, N): ``costs[s, g]`` = C* from cell s to cell g (cell indices of the geometry)."""

    # ----- C* -------------------------------------------------------------------------------

    def cell_indices(self, positions: np.ndarray, what: str) -> np.ndarray:
        """Indices of the free cells at positions (..., 2), refusing walls and off-grid ones."""
        ids = self.geometry.cell_ids(positions)
        if (ids < 0).any():
            bad = np.asarray(positions)[ids < 0][:3].tolist()
            raise QPRLError(f"The GridWorld oracle got {what} {bad} outside the free cells of "
                            f"{self.geometry!r}; positions are [row, col] of '.' cells.")
        return ids

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """C* from the cell at ``start`` to the nearest-in-cost free cell within ``radius`` of
        ``goal`` (radius 0.5: the goal cell itself); 0 if the start already lies there."""
        s = int(self.cell_indices(np.asarray(start, dtype=np.float64)[:2], "start"))
        gap = np.linalg.norm(self.geometry.cells - np.asarray(goal, dtype=np.float64)[:2], axis=1)
        region = np.flatnonzero(gap <= radius)
        if region.size == 0:
            raise QPRLError(f"No free cell lies within {radius} of the goal {list(goal)}; a "
                            "GridWorld goal is a free cell [row, col].")
        return float(self.costs[s, region].min())

    def paired(self, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """C* for each (start cell, goal cell) row pair."""
        return self.costs[self.cell_indices(starts, "starts"), self.cell_indices(goals, "goals")]

    def sample_free(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` free cells as float [row, col], uniformly with replacement."""
        cells = self.geometry.cells
        return cells[rng.integers(len(cells), size=count)].astype(np.float64)

    # ----- the optimal policy ---------------------------------------------------------------

    @cached_property
    def greedy_actions(self) -> np.ndarray:
        """(N, N) int: ``greedy_actions[s, g]`` is the first action (up, down, left, right
        order) whose cost plus C* from where it leads is the least, i.e. a step of an optimal
        path from s to g (action 0 where s == g)."""
        succ = self.geometry.successors
        n = len(succ)
        out = np.zeros((n, n), dtype=np.int64)
        for lo in range(0, n, _GOALS_PER_CHUNK):
            ahead = self.costs[:, lo:lo + _GOALS_PER_CHUNK][succ]  # (N, 4, chunk)
            q = self.step_costs[:, :, None] + ahead
            best = q.min(axis=1, keepdims=True)
            out[:, lo:lo + _GOALS_PER_CHUNK] = np.argmax(
                q <= best + _TIE_TOLERANCE * np.maximum(best, 1.0), axis=1)
        return out

    def route(self, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
        """The cells of the optimal path ``greedy_actions`` follows from start to goal."""
        g = self.geometry
        s, t = (int(self.cell_indices(np.asarray(c, dtype=np.float64), "cell"))
                for c in (start, goal))
        path = [s]
        for _ in range(len(g.cells)):
            if s == t:
                break
            s = int(g.successors[s, self.greedy_actions[s, t]])
            path.append(s)
        return [tuple(int(v) for v in g.cells[i]) for i in path]
