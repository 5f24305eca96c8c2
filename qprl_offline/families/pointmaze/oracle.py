"""Optimal-cost oracle for mazes: Dijkstra over a fine free-space grid under a cost model.

Evaluation divides a policy's traversal cost by ``C*`` (so 1.0 is the limit) and checks that
learned distances rank like ``C*``. The grid keeps the ball's radius clear of walls, edges
are directed (uphill and downhill differ) and cost what the cost model charges for moving
along them, so ``C*`` is what an ideal controller would pay in the real env, up to the
grid's discretisation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.geometry import MazeGeometry

# Moves of the 16-connected neighbourhood (row, col offsets in fine-grid nodes), each with the
# nodes a ball on that segment passes next to, which must be free too (no corner cutting).
_STRAIGHT = [((0, 1), ()), ((1, 0), ()), ((0, -1), ()), ((-1, 0), ())]
_DIAGONAL = [
    ((dr, dc), ((dr, 0), (0, dc))) for dr in (-1, 1) for dc in (-1, 1)
]

def _knight_moves() -> list[tuple[tuple[int, int], tuple[tuple[int, int], ...]]]:
    out = []
    for dr, dc in [(1, 2), (2, 1)]:
        for sr in (-1, 1):
            for sc in (-1, 1):
                r, c = dr * sr, dc * sc
                # The segment to (r, c) crosses the two nodes halfway along its long axis.
                if abs(c) == 2:
                    mid = ((0, sc), (r, sc))
                else:
                    mid = ((sr, 0), (sr, c))
                out.append(((r, c), mid))
    return out


MOVES_8 = _STRAIGHT + _DIAGONAL
_LINK_CANDIDATES = 9
"""Grid nodes considered when joining a free position to the grid."""
_LINK_RADIUS = 1.5
"""Candidates lie within this many node spacings beyond the nearest one."""
_CACHE_ROWS = 4096
"""Dijkstra rows kept per direction."""
MOVES_16 = MOVES_8 + _knight_moves()


@dataclass(frozen=True)
class OracleConfig:
    """How finely the oracle discretises free space and how it charges time."""

    resolution: int = 9
    """Grid nodes per cell side; the error of C* shrinks with it. Odd, so cell centres
    (where tasks start and end before the env's noise) are nodes."""
    ball_radius: float = 0.1
    """Clearance kept from walls (gymnasium-robotics point.xml: sphere size 0.1)."""
    connectivity: int = 16
    """8 (king moves) or 16 (plus knight moves: at most 2.7% longer than straight lines
    instead of 8.2%)."""
    max_speed: float = 5.25
    """Per-axis speed bound: PointMaze clips qvel to 5 before each step and one step of full
    force adds about 0.24, so ``time_cost`` is charged at least once per
    ``max_speed * dt`` of Chebyshev length."""
    dt: float = 0.01
    """Seconds per env step (point.xml timestep 0.01, frame_skip 1)."""


class CostOracle:
    """``C*(start -> goal)`` under a cost model, by Dijkstra on a fine grid over free space.

    Positions are world (x, y). Start and goal are joined to their nearest grid node by a
    straight segment charged by the cost model.
    """

    def __init__(
        self,
        maze: MazeGeometry,
        cost_model: CostModel,
        config: OracleConfig | None = None,
        **overrides: float,
    ) -> None:
        cfg = config or OracleConfig()
        if overrides:
            cfg = OracleConfig(**{**cfg.__dict__, **overrides})
        if cfg.resolution < 1 or cfg.connectivity not in (8, 16):
            raise QPRLError(
                f"Oracle resolution must be >= 1 and connectivity 8 or 16; got "
                f"{cfg.resolution} and {cfg.connectivity}."
            )
        if not 0 <= cfg.ball_radius < 0.5 * maze.scaling:
            raise QPRLError(
                f"Oracle ball_radius {cfg.ball_radius} must lie in [0, half a cell "
                f"({0.5 * maze.scaling})) or nothing fits in a corridor."
            )
        self.maze = maze
        self.cost_model = cost_model
        self.config = cfg
        n = cfg.resolution
        self.step = maze.scaling / n
        self.shape = (maze.rows * n, maze.cols * n)
        a, b = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        xmin, _, _, ymax = maze.extent()
        self.grid_xy = np.stack(
            [xmin + (b + 0.5) * self.step, ymax - (a + 0.5) * self.step], axis=-1
        )
        """(H, W, 2) world position of every grid node, row 0 at the top like the maze."""
        self.free = self._clearance() >= cfg.ball_radius
        """(H, W) bool: nodes where the ball fits."""
        self.node_index = np.full(self.shape, -1, dtype=np.int64)
        self.node_index[self.free] = np.arange(int(self.free.sum()))
        self.node_xy = self.grid_xy[self.free]
        """(N, 2) positions of the free nodes, in node-index order."""
        self.graph = self._build_graph()
        self._reverse = self.graph.T.tocsr()
        self._from_cache: dict[int, np.ndarray] = {}
        self._to_cache: dict[int, np.ndarray] = {}

    # ----- construction --------------------------------------------------------------------

    def _clearance(self) -> np.ndarray:
        """Distance from each grid node to the nearest wall cell (inf without walls)."""
        maze = self.maze
        walls = np.argwhere(maze.maze_map == 1)
        xy = self.grid_xy.reshape(-1, 2)
        if len(walls) == 0:
            return np.full(self.shape, np.inf)
        centers = maze.cell_to_xy(walls)  # (K, 2)
        half = 0.5 * maze.scaling
        best = np.full(len(xy), np.inf)
        for chunk in np.array_split(np.arange(len(walls)), max(1, len(walls) // 64)):
            d = np.abs(xy[:, None, :] - centers[None, chunk, :]) - half
            outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
            inside = np.minimum(d.max(axis=-1), 0.0)
            best = np.minimum(best, (outside + inside).min(axis=1))
        return best.reshape(self.shape)

    def _build_graph(self) -> csr_matrix:
        moves = MOVES_16 if self.config.connectivity == 16 else MOVES_8
        H, W = self.shape
        src_all, dst_all = [], []
        rows, cols = np.nonzero(self.free)
        for (dr, dc), mids in moves:
            r2, c2 = rows + dr, cols + dc
            ok = (r2 >= 0) & (r2 < H) & (c2 >= 0) & (c2 < W)
            ok[ok] &= self.free[r2[ok], c2[ok]]
            for mr, mc in mids:
                r3, c3 = rows + mr, cols + mc
                inside = (r3 >= 0) & (r3 < H) & (c3 >= 0) & (c3 < W)
                ok &= inside
                ok[ok] &= self.free[r3[ok], c3[ok]]
            src_all.append(self.node_index[rows[ok], cols[ok]])
            dst_all.append(self.node_index[r2[ok], c2[ok]])
        src = np.concatenate(src_all)
        dst = np.concatenate(dst_all)
        # Strictly positive weights: a stored zero would read as "no edge".
        weights = np.maximum(self.edge_cost(self.node_xy[src], self.node_xy[dst]), 1e-12)
        n = len(self.node_xy)
        return csr_matrix((weights, (src, dst)), shape=(n, n))

    # ----- edge costs ----------------------------------------------------------------------

    def edge_cost(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Cost of moving p -> q along a straight segment: the model's segment cost (movement
        plus hazard-entry penalty) with its per-step time cost replaced by the fewest steps
        the segment can take (Chebyshev length / (max_speed * dt))."""
        p = np.asarray(p, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        time_cost = float(getattr(self.cost_model, "time_cost", 0.0))
        steps = np.abs(q - p).max(axis=-1) / (self.config.max_speed * self.config.dt)
        return self.cost_model.segment_cost(p, q) - time_cost + time_cost * steps

    # ----- queries -------------------------------------------------------------------------

    def nearest_node(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """Index of the nearest free node to each position (..., 2)."""
        xy = np.asarray(xy, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        d = ((flat[:, None, :] - self.node_xy[None, :, :]) ** 2).sum(-1)
        return d.argmin(axis=1).reshape(xy.shape[:-1])

    def _links(self, xy: np.ndarray, outgoing: bool) -> tuple[np.ndarray, np.ndarray]:
        """Candidate nodes (P, K) around each position and the segment costs (P, K) of
        joining them (position -> node if ``outgoing``, else node -> position); padding has
        cost inf. Several candidates, not only the nearest node, so that snapping never
        charges a hazard entry or a detour the ball itself would not pay."""
        flat = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        d2 = ((flat[:, None, :] - self.node_xy[None, :, :]) ** 2).sum(-1)  # (P, N)
        k = min(_LINK_CANDIDATES, len(self.node_xy))
        idx = np.argpartition(d2, k - 1, axis=1)[:, :k]
        dist = np.sqrt(np.take_along_axis(d2, idx, axis=1))
        near = dist <= dist.min(axis=1, keepdims=True) + _LINK_RADIUS * self.step
        pts = np.repeat(flat[:, None, :], k, axis=1)
        nodes = self.node_xy[idx]
        cost = self.edge_cost(pts, nodes) if outgoing else self.edge_cost(nodes, pts)
        return idx, np.where(near, cost, np.inf)

    def _rows(self, nodes: np.ndarray, reverse: bool = False) -> np.ndarray:
        """Dijkstra rows (len(nodes), N) from each node (to each node if ``reverse``), cached."""
        cache = self._to_cache if reverse else self._from_cache
        graph = self._reverse if reverse else self.graph
        missing = sorted({int(n) for n in np.ravel(nodes)} - set(cache))
        if missing:
            rows = dijkstra(graph, directed=True, indices=missing)
            for n, row in zip(missing, np.atleast_2d(rows), strict=True):
                cache[n] = row
        out = np.stack([cache[int(n)] for n in np.ravel(nodes)])
        for n in list(cache)[: max(0, len(cache) - _CACHE_ROWS)]:  # bounded memory
            del cache[n]
        return out

    def _cost_from(self, xy: np.ndarray) -> np.ndarray:
        """(P, N): C* from each position to every node."""
        idx, head = self._links(xy, outgoing=True)
        p, k = idx.shape
        rows = self._rows(idx.ravel()).reshape(p, k, -1)
        return (head[:, :, None] + rows).min(axis=1)

    def _cost_to(self, xy: np.ndarray) -> np.ndarray:
        """(P, N): C* from every node to each position."""
        idx, tail = self._links(xy, outgoing=False)
        p, k = idx.shape
        rows = self._rows(idx.ravel(), reverse=True).reshape(p, k, -1)
        return (tail[:, :, None] + rows).min(axis=1)

    def _check_xy(self, xy: np.ndarray, what: str) -> None:
        if not np.all(np.isfinite(xy)) or not np.all(self.maze.is_free_xy(xy)):
            raise QPRLError(
                f"Oracle {what} position(s) {np.round(xy, 3).tolist()} lie in a wall or off the "
                f"{self.maze.rows}x{self.maze.cols} maze; pass free-space (x, y) positions."
            )

    def goal_region(self, goal_xy: np.ndarray | Sequence[float], radius: float) -> np.ndarray:
        """Indices of free nodes within ``radius`` of the goal (at least the nearest node)."""
        g = np.asarray(goal_xy, dtype=np.float64)
        d = np.linalg.norm(self.node_xy - g, axis=-1)
        inside = np.flatnonzero(d <= radius)
        return inside if inside.size else np.array([int(d.argmin())])

    def optimal_cost(
        self,
        start_xy: np.ndarray | Sequence[float],
        goal_xy: np.ndarray | Sequence[float],
        *,
        radius: float = 0.0,
    ) -> float:
        """C*(start -> goal). With ``radius > 0``, the cost to reach any point within
        ``radius`` of the goal (what an episode needs to succeed)."""
        s = np.asarray(start_xy, dtype=np.float64).reshape(1, 2)
        g = np.asarray(goal_xy, dtype=np.float64).reshape(1, 2)
        self._check_xy(s, "start")
        self._check_xy(g, "goal")
        if radius > 0 and np.linalg.norm(s - g) <= radius:
            return 0.0
        reach = self._cost_from(s)[0]
        if radius > 0:
            return float(reach[self.goal_region(g[0], radius)].min())
        idx, tail = self._links(g, outgoing=False)
        return float((reach[idx[0]] + tail[0]).min())

    def optimal_path(
        self, start_xy: np.ndarray | Sequence[float], goal_xy: np.ndarray | Sequence[float]
    ) -> np.ndarray:
        """(K, 2) positions of a cheapest grid path start -> goal, both ends included."""
        s = np.asarray(start_xy, dtype=np.float64)
        g = np.asarray(goal_xy, dtype=np.float64)
        self._check_xy(s, "start")
        self._check_xy(g, "goal")
        s_idx, head = self._links(s, outgoing=True)
        g_idx, tail = self._links(g, outgoing=False)
        dist, pred = dijkstra(self.graph, directed=True, indices=s_idx[0],
                              return_predecessors=True)
        total = head[0][:, None] + dist[:, g_idx[0]] + tail[0][None, :]
        i, j = np.unravel_index(np.argmin(total), total.shape)
        src, node = int(s_idx[0, i]), int(g_idx[0, j])
        nodes = [node]
        while nodes[-1] != src and pred[i, nodes[-1]] >= 0:
            nodes.append(int(pred[i, nodes[-1]]))
        return np.vstack([s, self.node_xy[nodes[::-1]], g])

    def cost_to_goal_map(self, goal_xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """(H, W) grid of C*(node -> goal) over ``grid_xy``; NaN where the ball does not fit."""
        g = np.asarray(goal_xy, dtype=np.float64).reshape(1, 2)
        self._check_xy(g, "goal")
        out = np.full(self.shape, np.nan)
        out[self.free] = self._cost_to(g)[0]
        return out

    def cost_from_start_map(self, start_xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """(H, W) grid of C*(start -> node); NaN where the ball does not fit."""
        s = np.asarray(start_xy, dtype=np.float64).reshape(1, 2)
        self._check_xy(s, "start")
        out = np.full(self.shape, np.nan)
        out[self.free] = self._cost_from(s)[0]
        return out

    def pairwise(
        self,
        starts: np.ndarray | Sequence[Sequence[float]],
        goals: np.ndarray | Sequence[Sequence[float]],
    ) -> np.ndarray:
        """(len(starts), len(goals)) matrix of C*(start_i -> goal_j)."""
        s = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        g = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
        self._check_xy(s, "start")
        self._check_xy(g, "goal")
        reach = self._cost_from(s)  # (S, N)
        g_idx, tail = self._links(g, outgoing=False)  # (G, K)
        return (reach[:, g_idx] + tail[None, :, :]).min(axis=-1)

    def paired(
        self,
        starts: np.ndarray | Sequence[Sequence[float]],
        goals: np.ndarray | Sequence[Sequence[float]],
    ) -> np.ndarray:
        """C*(start_i -> goal_i) for matched rows (the diagonal of ``pairwise``, cheaper)."""
        s = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        g = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
        if len(s) != len(g):
            raise ValueError(f"paired needs as many starts as goals, got {len(s)} and {len(g)}")
        self._check_xy(s, "start")
        self._check_xy(g, "goal")
        out = np.empty(len(s))
        g_idx, tail = self._links(g, outgoing=False)
        for lo in range(0, len(s), 64):  # chunks bound the (chunk, N) reach matrix
            reach = self._cost_from(s[lo : lo + 64])
            rows = np.arange(len(reach))[:, None]
            out[lo : lo + 64] = (reach[rows, g_idx[lo : lo + 64]] + tail[lo : lo + 64]).min(axis=1)
        return out

    def sample_free(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` random free-space positions (grid nodes, jittered within half a node)."""
        idx = rng.integers(0, len(self.node_xy), size=n)
        jitter = rng.uniform(-0.5, 0.5, size=(n, 2)) * self.step
        xy = self.node_xy[idx] + jitter
        ok = self.maze.is_free_xy(xy)
        return np.where(ok[:, None], xy, self.node_xy[idx])
