"""The D4RL Maze2D scripted expert, rebuilt on gymnasium-robotics PointMaze.

D4RL collected Maze2D by steering a point mass with a PD controller towards
waypoints from a cell-level planner, with Gaussian noise on the actions. This
module does the same over :class:`.geometry.MazeGeometry`: a BFS next-hop
table over free cells (computed once per maze) gives the next cell on a shortest
path to the goal cell, its centre is the waypoint (the goal itself once the ball is
in the goal cell), and ``kp * (waypoint - pos) - kd * vel`` is the action.

The expert is stateless and vectorised, so it implements the goal policy protocol
(``act(observation (N, obs_dim), desired_goal (N, 2)) -> (N, 2)``) that the
evaluator also uses for learned policies.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.geometry import MazeGeometry

MIN_WAYPOINT_TOLERANCE = 0.1
"""Smallest lateral tolerance (world units) with which the expert still moves on."""
REST_SPEED = 0.1
"""Speed (world units per second) under which a settling ball counts as at rest."""


@dataclass(frozen=True)
class ExpertConfig:
    """Controller settings of the scripted expert (the recipe's ``controller`` block)."""

    kp: float = 10.0
    """Proportional gain on (waypoint - position); D4RL's p_gain."""
    kd: float = 1.0
    """Damping gain on velocity (action -= kd * vel); D4RL wrote it as d_gain = -1."""
    action_noise_std: float = 0.5
    """Std of the Gaussian noise added to the clipped PD action (D4RL's noisy datasets: 0.5)."""
    waypoint_tolerance: float = 0.5
    """Lateral distance (world units) from a cell's centre line within which the expert
    already aims at the next cell; further off it first recentres, so it turns corners
    near the cell centre. Half a cell or more always aims ahead (measured fastest: UMaze
    57, Medium 109, Large 175 mean steps to goal noise-free, all goals reached)."""
    settle_steps: int = 0
    """Collection only: after reaching a goal, brake onto it without noise (``settle``) for
    up to this many steps, until the ball's speed is under ``REST_SPEED``, so that the next
    goal segment starts from rest, as every evaluation episode does. 0 (D4RL): head for
    the next goal at once, so the data passes each cell at top speed and holds no state at
    rest beyond the first (``scripts/start_from_rest.py`` shows what that does to an
    actor)."""

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "action_noise_std", "waypoint_tolerance"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                raise QPRLError(
                    f"Expert setting {name} must be a finite number >= 0, got {value!r}."
                )
        if isinstance(self.settle_steps, bool) or not isinstance(self.settle_steps, int) \
                or self.settle_steps < 0:
            raise QPRLError(f"Expert setting settle_steps must be a whole number >= 0 (0: no "
                            f"settling), got {self.settle_steps!r}.")
        if self.waypoint_tolerance < MIN_WAYPOINT_TOLERANCE:
            raise QPRLError(
                f"Expert setting waypoint_tolerance is {self.waypoint_tolerance}, below "
                f"{MIN_WAYPOINT_TOLERANCE}: the noisy ball is never that close to a cell's "
                "centre line, so the expert would keep recentring and never reach a goal. Use "
                "0.5 (the default) or any value from 0.1 up."
            )


class PointMazeExpert:
    """Waypoint PD controller over a BFS cell planner; a goal policy for PointMaze.

    ``observation`` rows are PointMaze's ``[x, y, vx, vy]``; ``desired_goal`` rows are goal
    ``[x, y]``. Actions lie in ``[-1, 1]`` (PointMaze's action box).
    """

    def __init__(
        self,
        geometry: MazeGeometry,
        config: ExpertConfig | None = None,
        rng: np.random.Generator | None = None,
        action_low: float = -1.0,
        action_high: float = 1.0,
    ) -> None:
        self.geometry = geometry
        self.config = config or ExpertConfig()
        self.rng = rng if rng is not None else np.random.default_rng()
        self.action_low = float(action_low)
        self.action_high = float(action_high)
        self._cells = geometry.free_cells()
        self._centers = geometry.cell_to_xy(self._cells)
        self._cell_index, self._next_hop = _next_hop_table(geometry, self._cells, self._centers)

    def noise_free(self) -> PointMazeExpert:
        """The same controller without action noise (for evaluation and tests)."""
        return PointMazeExpert(
            self.geometry,
            replace(self.config, action_noise_std=0.0),
            rng=self.rng,
            action_low=self.action_low,
            action_high=self.action_high,
        )

    def cell_ids(self, xy: np.ndarray) -> np.ndarray:
        """Index into ``free_cells()`` of the (nearest free) cell holding each position.

        Same cells as MazeGeometry.xy_to_cell, written with bare ufuncs: the collector calls
        this every step, where np.clip's Python overhead dominated.
        """
        g = self.geometry
        r = np.floor((g.y_center - xy[..., 1]) / g.scaling).astype(np.int64)
        c = np.floor((xy[..., 0] + g.x_center) / g.scaling).astype(np.int64)
        r = np.minimum(np.maximum(r, 0), g.rows - 1)
        c = np.minimum(np.maximum(c, 0), g.cols - 1)
        return self._cell_index[r, c]

    def waypoints(self, pos: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """(N, 2) points the controller steers to: next cell centre, or the goal in its cell."""
        cur = self.cell_ids(pos)
        tgt = self.cell_ids(goal)
        nxt = self._next_hop[tgt, cur]
        here = self._centers[cur]
        ahead = self._centers[nxt]
        direction = (ahead - here) / self.geometry.scaling
        offset = pos - here
        lateral = np.abs(offset[:, 0] * direction[:, 1] - offset[:, 1] * direction[:, 0])
        on_line = lateral <= self.config.waypoint_tolerance
        wp = np.where(on_line[:, None], ahead, here)
        return np.where((cur == tgt)[:, None], goal, wp)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """PD action towards the waypoint, clipped, plus clipped Gaussian noise. Vectorised."""
        obs = np.asarray(observation, dtype=np.float64)
        goal = np.asarray(desired_goal, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] < 4 or goal.shape != (obs.shape[0], 2):
            raise QPRLError(
                "PointMazeExpert.act expects observation (N, 4) [x, y, vx, vy] and desired_goal "
                f"(N, 2); got {obs.shape} and {goal.shape}."
            )
        pos, vel = obs[:, :2], obs[:, 2:4]
        wp = self.waypoints(pos, goal)
        cfg = self.config
        action = self._clip(cfg.kp * (wp - pos) - cfg.kd * vel)
        if cfg.action_noise_std > 0:
            action = self._clip(action + self.rng.normal(0.0, cfg.action_noise_std, action.shape))
        return action

    def settle(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Noise-free PD action onto the goal point itself, critically damped (``kd = 2
        sqrt(kp)``), so the ball comes to rest there instead of circling it."""
        obs = np.asarray(observation, dtype=np.float64)
        goal = np.asarray(desired_goal, dtype=np.float64)
        kp = self.config.kp
        return self._clip(kp * (goal - obs[:, :2]) - 2.0 * np.sqrt(kp) * obs[:, 2:4])

    def _clip(self, action: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(action, self.action_low), self.action_high)


def _next_hop_table(
    geometry: MazeGeometry, cells: np.ndarray, centers: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Grid -> free-cell index (walls map to the nearest free cell) and next_hop[goal, cell].

    ``next_hop[g, c]`` is the neighbour of cell ``c`` on a shortest path to ``g`` (``c`` itself
    when ``c == g``); ties follow MazeGeometry.shortest_cell_path's rule.
    """
    n = len(cells)
    index = np.full((geometry.rows, geometry.cols), -1, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(n)
    grid_rc = np.argwhere(np.ones((geometry.rows, geometry.cols), dtype=bool))
    grid_xy = geometry.cell_to_xy(grid_rc)
    nearest = np.argmin(((grid_xy[:, None, :] - centers[None, :, :]) ** 2).sum(-1), axis=1)
    lookup = nearest.reshape(geometry.rows, geometry.cols)
    lookup = np.where(index >= 0, index, lookup)
    next_hop = np.tile(np.arange(n), (n, 1))
    for g in range(n):
        dist = geometry.bfs_distances(tuple(cells[g]))
        for c in range(n):
            if c == g:
                continue
            best = min(geometry.neighbors(tuple(cells[c])), key=lambda rc: dist[rc])
            next_hop[g, c] = index[best]
    return lookup, next_hop
