"""Maze geometry: one place that knows how maze cells map to MuJoCo coordinates.

The scripted expert, the cost model, the optimal-cost oracle and the evaluator all
reason about the same maze. They share this module so that a cell, a wall and a
coordinate mean the same thing everywhere, and the same as in gymnasium-robotics'
``Maze.cell_rowcol_to_xy`` / ``Maze.cell_xy_to_rowcol`` (checked in the tests).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from qprl_offline.errors import QPRLError

# The maps of gymnasium-robotics 1.4.2 (gymnasium_robotics/envs/maze/maps.py), 1 = wall, 0 = free.
U_MAZE: list[list[int]] = [
    [1, 1, 1, 1, 1],
    [1, 0, 0, 0, 1],
    [1, 1, 1, 0, 1],
    [1, 0, 0, 0, 1],
    [1, 1, 1, 1, 1],
]

MEDIUM_MAZE: list[list[int]] = [
    [1, 1, 1, 1, 1, 1, 1, 1],
    [1, 0, 0, 1, 1, 0, 0, 1],
    [1, 0, 0, 1, 0, 0, 0, 1],
    [1, 1, 0, 0, 0, 1, 1, 1],
    [1, 0, 0, 1, 0, 0, 0, 1],
    [1, 0, 1, 0, 0, 1, 0, 1],
    [1, 0, 0, 0, 1, 0, 0, 1],
    [1, 1, 1, 1, 1, 1, 1, 1],
]

LARGE_MAZE: list[list[int]] = [
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1],
    [1, 0, 1, 1, 0, 1, 0, 1, 0, 1, 0, 1],
    [1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1],
    [1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 0, 1],
    [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 1],
    [1, 1, 0, 1, 0, 1, 0, 1, 0, 1, 1, 1],
    [1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
]

# OGBench's giant maze (ogbench/locomaze/maze.py, maze_type 'giant'), for long-horizon tasks:
# 12 x 16 cells, 86 of them free. gymnasium-robotics has no env of this map.
GIANT_MAZE: list[list[int]] = [
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [1, 0, 1, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1],
    [1, 0, 1, 0, 1, 1, 0, 1, 0, 1, 0, 0, 1, 1, 0, 1],
    [1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
    [1, 0, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1, 0, 1],
    [1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1],
    [1, 1, 1, 0, 1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 1, 1],
    [1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
    [1, 0, 1, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1, 0, 1],
    [1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1],
    [1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1],
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
]

STANDARD_MAPS: dict[str, list[list[int]]] = {
    "umaze": U_MAZE,
    "medium": MEDIUM_MAZE,
    "large": LARGE_MAZE,
    "giant": GIANT_MAZE,
}
"""Standard maps by short name: gymnasium-robotics' U_MAZE, MEDIUM_MAZE and LARGE_MAZE, and
OGBench's giant maze."""

STANDARD_ENV_IDS: dict[str, str] = {
    "umaze": "PointMaze_UMaze-v3",
    "medium": "PointMaze_Medium-v3",
    "large": "PointMaze_Large-v3",
    "giant": "PointMaze_Large-v3",
}
"""The gymnasium-robotics PointMaze env id of each standard map: the one whose default map it
is, and for giant the Large env, whose map the dataset's ``maze_map`` kwarg replaces."""

# gymnasium-robotics marks reset/goal/combined cells with letters; for geometry they are free.
_FREE_LABELS = ("g", "r", "c")
_MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


def _parse_cell(value: object, row: int, col: int) -> int:
    if isinstance(value, str) and value.lower() in _FREE_LABELS:
        return 0
    if isinstance(value, (bool, np.bool_)):
        raise QPRLError(
            f"Maze map entry at row {row}, column {col} is {value!r}; entries must be 1 (wall), "
            f"0 (free) or one of {list(_FREE_LABELS)} (free). Fix the maze_map."
        )
    if isinstance(value, (int, np.integer)) and int(value) in (0, 1):
        return int(value)
    if isinstance(value, (float, np.floating)) and float(value) in (0.0, 1.0):
        return int(value)
    raise QPRLError(
        f"Maze map entry at row {row}, column {col} is {value!r}; entries must be 1 (wall), "
        f"0 (free) or one of {list(_FREE_LABELS)} (free). Fix the maze_map."
    )


@dataclass(frozen=True, eq=False)
class MazeGeometry:
    """A validated maze: a 0/1 grid (1 = wall) and the size of one cell in world units.

    Build it with :meth:`from_map`, which checks the map; the constructor trusts its input.
    Row 0 is the top of the maze (largest y), column 0 the left (smallest x), as in
    gymnasium-robotics, and the maze is centred on the origin.
    """

    maze_map: np.ndarray
    """(rows, cols) int array, 1 = wall, 0 = free."""
    scaling: float = 1.0
    """Side length of one cell (gymnasium-robotics' maze_size_scaling; 1 for PointMaze)."""
    name: str | None = field(default=None)
    """The standard map name this came from, if any (kept so descriptions stay short)."""

    # ----- construction -------------------------------------------------------------------

    @classmethod
    def from_map(
        cls, map_or_name: str | Sequence[Sequence[object]] | np.ndarray, scaling: float = 1.0
    ) -> MazeGeometry:
        """Validate a standard map name or a nested list and build the geometry.

        Rejects, with a message naming the problem: unknown names, ragged rows, entries other
        than 0/1/"g"/"r"/"c", fewer than two free cells, a border that is not all walls (the
        ball would leave the maze), and free cells that cannot reach each other.
        """
        name: str | None = None
        if isinstance(map_or_name, str):
            key = map_or_name.lower()
            if key not in STANDARD_MAPS:
                raise QPRLError(
                    f"Unknown maze map name {map_or_name!r}. Use one of {sorted(STANDARD_MAPS)} "
                    "or give the maze_map as a list of rows of 0 (free) and 1 (wall)."
                )
            name = key
            rows_in: Sequence[Sequence[object]] | np.ndarray = STANDARD_MAPS[key]
        else:
            rows_in = map_or_name
        if not isinstance(scaling, (int, float)) or not np.isfinite(scaling) or scaling <= 0:
            raise QPRLError(f"Maze scaling must be a positive number, got {scaling!r}.")
        grid = _parse_grid(rows_in)
        _check_grid(grid)
        grid.setflags(write=False)
        return cls(maze_map=grid, scaling=float(scaling), name=name)

    # ----- basic shape ----------------------------------------------------------------------

    @property
    def rows(self) -> int:
        """Number of rows (gymnasium-robotics' map_length)."""
        return int(self.maze_map.shape[0])

    @property
    def cols(self) -> int:
        """Number of columns (gymnasium-robotics' map_width)."""
        return int(self.maze_map.shape[1])

    @property
    def x_center(self) -> float:
        return self.cols / 2 * self.scaling

    @property
    def y_center(self) -> float:
        return self.rows / 2 * self.scaling

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the whole map, walls included, e.g. for imshow."""
        return (-self.x_center, self.x_center, -self.y_center, self.y_center)

    # ----- coordinates ----------------------------------------------------------------------

    def cell_to_xy(self, rc: np.ndarray | Sequence[int]) -> np.ndarray:
        """Centre (x, y) of cells (..., 2) given as (row, col), like Maze.cell_rowcol_to_xy."""
        rc = np.asarray(rc, dtype=np.float64)
        x = (rc[..., 1] + 0.5) * self.scaling - self.x_center
        y = self.y_center - (rc[..., 0] + 0.5) * self.scaling
        return np.stack([x, y], axis=-1)

    def xy_to_cell(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """(row, col) int cells of positions (..., 2), as Maze.cell_xy_to_rowcol (maybe off-map)."""
        xy = np.asarray(xy, dtype=np.float64)
        i = np.floor((self.y_center - xy[..., 1]) / self.scaling)
        j = np.floor((xy[..., 0] + self.x_center) / self.scaling)
        return np.stack([i, j], axis=-1).astype(np.int64)

    def in_bounds(self, rc: np.ndarray | Sequence[int]) -> np.ndarray:
        """Whether cells (..., 2) lie on the map."""
        rc = np.asarray(rc, dtype=np.int64)
        r, c = rc[..., 0], rc[..., 1]
        return (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols)

    def is_free(self, rc: np.ndarray | Sequence[int]) -> np.ndarray:
        """Whether cells (..., 2) are free; off-map cells count as walls. Vectorised."""
        rc = np.asarray(rc, dtype=np.int64)
        inside = self.in_bounds(rc)
        r = np.clip(rc[..., 0], 0, self.rows - 1)
        c = np.clip(rc[..., 1], 0, self.cols - 1)
        return inside & (self.maze_map[r, c] == 0)

    def is_free_xy(self, xy: np.ndarray | Sequence[float]) -> np.ndarray:
        """Whether positions (..., 2) lie in a free cell."""
        return self.is_free(self.xy_to_cell(xy))

    def free_cells(self) -> np.ndarray:
        """(N, 2) int array of free (row, col) cells in row-major order."""
        return np.argwhere(self.maze_map == 0).astype(np.int64)

    # ----- graph over cells ----------------------------------------------------------------

    def neighbors(self, rc: Sequence[int]) -> list[tuple[int, int]]:
        """Free 4-connected neighbours of one cell."""
        r, c = int(rc[0]), int(rc[1])
        out = []
        for dr, dc in _MOVES:
            n = (r + dr, c + dc)
            if bool(self.is_free(n)):
                out.append(n)
        return out

    def bfs_distances(self, start_rc: Sequence[int]) -> np.ndarray:
        """(rows, cols) array of 4-connected step counts from a free cell; -1 where unreachable."""
        start = self._require_free(start_rc, "start")
        dist = np.full(self.maze_map.shape, -1, dtype=np.int64)
        dist[start] = 0
        queue: deque[tuple[int, int]] = deque([start])
        while queue:
            cell = queue.popleft()
            for n in self.neighbors(cell):
                if dist[n] < 0:
                    dist[n] = dist[cell] + 1
                    queue.append(n)
        return dist

    def shortest_cell_path(
        self, start_rc: Sequence[int], goal_rc: Sequence[int]
    ) -> list[tuple[int, int]]:
        """A shortest 4-connected cell path from start to goal, both ends included (BFS).

        Ties are broken deterministically (fixed move order), so the expert is reproducible.
        """
        start = self._require_free(start_rc, "start")
        goal = self._require_free(goal_rc, "goal")
        dist = self.bfs_distances(goal)
        if dist[start] < 0:  # cannot happen for validated maps, kept for direct construction
            raise QPRLError(f"Cell {goal} cannot be reached from cell {start} in this maze.")
        path = [start]
        cell = start
        while cell != goal:
            cell = min(self.neighbors(cell), key=lambda n: (dist[n] if dist[n] >= 0 else 1 << 60))
            path.append(cell)
        return path

    def _require_free(self, rc: Sequence[int], what: str) -> tuple[int, int]:
        cell = (int(rc[0]), int(rc[1]))
        if not bool(self.is_free(cell)):
            raise QPRLError(
                f"The {what} cell {cell} is a wall or off the {self.rows}x{self.cols} map; "
                "pick a free cell (see MazeGeometry.free_cells())."
            )
        return cell

    # ----- serialisation -------------------------------------------------------------------

    def to_list(self) -> list[list[int]]:
        """The map as a plain nested list of ints (JSON and gym.make friendly)."""
        return [[int(v) for v in row] for row in self.maze_map]

    def env_kwargs(self) -> dict[str, list[list[int]]]:
        """Keyword arguments that make a gymnasium-robotics PointMaze env with this map."""
        return {"maze_map": self.to_list()}

    def describe_map(self) -> str | list[list[int]]:
        """The standard name when there is one, else the list: what configs should store."""
        return self.name if self.name is not None else self.to_list()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MazeGeometry):
            return NotImplemented
        return self.scaling == other.scaling and np.array_equal(self.maze_map, other.maze_map)

    def __hash__(self) -> int:
        return hash((self.scaling, self.maze_map.tobytes(), self.maze_map.shape))

    def __repr__(self) -> str:
        label = self.name if self.name is not None else "custom"
        return f"MazeGeometry({label}, {self.rows}x{self.cols}, scaling={self.scaling})"


def _parse_grid(rows_in: Sequence[Sequence[object]] | np.ndarray) -> np.ndarray:
    if isinstance(rows_in, np.ndarray):
        if rows_in.ndim != 2:
            raise QPRLError(
                f"Maze map must be 2-D (rows of cells), got an array of shape {rows_in.shape}."
            )
        rows_in = rows_in.tolist()
    if isinstance(rows_in, (str, bytes)) or not isinstance(rows_in, Sequence) or not rows_in:
        raise QPRLError(
            "Maze map must be a non-empty list of rows, each a list of 0 (free) and 1 (wall); "
            f"got {type(rows_in).__name__}."
        )
    width = None
    grid: list[list[int]] = []
    for i, row in enumerate(rows_in):
        if isinstance(row, (str, bytes)) or not isinstance(row, Sequence):
            raise QPRLError(
                f"Maze map row {i} is {row!r}, not a list of cells. Give the maze_map as a "
                "list of rows."
            )
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise QPRLError(
                f"Maze map is not rectangular: row 0 has {width} cells but row {i} has "
                f"{len(row)}. Make every row the same length."
            )
        grid.append([_parse_cell(v, i, j) for j, v in enumerate(row)])
    return np.asarray(grid, dtype=np.int64)


def _check_grid(grid: np.ndarray) -> None:
    rows, cols = grid.shape
    free = np.argwhere(grid == 0)
    if len(free) < 2:
        raise QPRLError(
            f"Maze map has {len(free)} free cell(s); it needs at least 2 so that a start and a "
            "goal can differ. Mark free cells with 0."
        )
    border = np.ones_like(grid, dtype=bool)
    border[1:-1, 1:-1] = False
    open_border = np.argwhere(border & (grid == 0))
    if len(open_border):
        r, c = (int(v) for v in open_border[0])
        raise QPRLError(
            f"Maze map border must be all walls (1), but cell (row {r}, col {c}) on the border "
            "is free; the ball could leave the maze there. Surround the maze with 1s."
        )
    geom = MazeGeometry(maze_map=grid)
    dist = geom.bfs_distances(tuple(free[0]))
    unreachable = np.argwhere((grid == 0) & (dist < 0))
    if len(unreachable):
        r, c = (int(v) for v in unreachable[0])
        r0, c0 = (int(v) for v in free[0])
        raise QPRLError(
            f"Maze map free cells are not all connected: cell (row {r}, col {c}) cannot be "
            f"reached from cell (row {r0}, col {c0}) by 4-connected moves. Open a passage or "
            "wall the cell off."
        )
