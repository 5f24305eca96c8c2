"""The grid: walls and free cells of a GridWorld map, and the four moves between cells.

A map is a list of equal-length strings, row 0 at the top: ``.`` a free cell, ``#`` a wall.
Cells are ``(row, col)`` integer pairs; an agent's position is its cell as two floats. The
four actions move one cell up (row - 1), down (row + 1), left (col - 1) or right (col + 1);
a move into a wall or off the grid leaves the agent where it is (a bump).

``ASYM20`` is the shipped 20x20 map (the paper's Asymmetric GridWorld, its Figure 4): the
headline task starts in the bottom-left corner [19, 0] and ends in the top-right one
[0, 19]. Three horizontal walls (rows 5, 10 and 15) cut the grid into four bands, with their
gaps at alternate ends (row 15 on the right, row 10 on the left, row 5 on the right), so the
two corners are joined by a switchback, never by a straight line; short walls and pillars
inside the bands give each band more than one way across. Every free cell reaches every
other one.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from qprl_offline.errors import QPRLError

FREE = "."
WALL = "#"
MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""(row, col) offset of each action: 0 up, 1 down, 2 left, 3 right."""
ACTION_NAMES = ("up", "down", "left", "right")

ASYM20: tuple[str, ...] = (
    "....................",  # 0   the top band (rows 0-4): the goal corner [0, 19]
    ".##.....#.....##....",  # 1
    ".#......#......#....",  # 2
    ".#..#...#...#..#....",  # 3
    "....#.......#.......",  # 4
    "#################...",  # 5   wall, gap on the right (cols 17-19)
    "....................",  # 6   band rows 6-9: pillars standing on the wall below
    "..#...##....##...#..",  # 7
    "..#....#....#....#..",  # 8
    "..#....#....#....#..",  # 9
    "....################",  # 10  wall, gap on the left (cols 0-3)
    "....................",  # 11  band rows 11-14: row 12 a wall with three doors (cols 7-8,
    ".######..#..######..",  # 12      10-11, 18-19) and the door at col 0 of a side room
    "......#..#..#.......",  # 13      (rows 13-14, cols 0-5)
    "......#.....#.......",  # 14
    "################....",  # 15  wall, gap on the right (cols 16-19)
    "....................",  # 16  the bottom band (rows 16-19): the start corner [19, 0]
    "..###.....###..##...",  # 17
    "....#.....#.........",  # 18
    "....#.....#.........",  # 19
)
STANDARD_MAPS: dict[str, tuple[str, ...]] = {"asym20": ASYM20}
"""Shipped maps by name (a recipe's, cost config's or protocol's ``grid_map: asym20``)."""


class GridGeometry:
    """One map: its free cells, their indices, and where each action leads from each cell.

    Free cells are numbered in row-major order (``cells[i]`` is cell ``i``); the oracle, the
    expert and the cost tables all index cells this way.
    """

    def __init__(self, rows: Sequence[str], name: str | None = None) -> None:
        self.rows_text = tuple(rows)
        self.name = name
        self.free = np.array([[ch == FREE for ch in row] for row in self.rows_text], dtype=bool)
        self.rows, self.cols = self.free.shape
        self.cells = np.argwhere(self.free)
        """(N, 2) int: the free cells, row-major."""
        self.index = np.full(self.free.shape, -1, dtype=np.int64)
        """(rows, cols) int: cell -> index into ``cells`` (-1 for walls)."""
        self.index[self.free] = np.arange(len(self.cells))

    @classmethod
    def from_map(cls, value: str | Sequence[str]) -> GridGeometry:
        """A standard map name or the map's rows, checked: equal-length rows of ``.`` and
        ``#``, at least two free cells, and every free cell reachable from every other."""
        if isinstance(value, str):
            if value not in STANDARD_MAPS:
                raise QPRLError(
                    f"Unknown GridWorld map {value!r}; use a standard name "
                    f"({', '.join(STANDARD_MAPS)}) or a list of row strings of '{FREE}' (free) "
                    f"and '{WALL}' (wall)."
                )
            return cls(STANDARD_MAPS[value], name=value)
        if not isinstance(value, Sequence) or not value or not all(
                isinstance(r, str) for r in value):
            raise QPRLError(
                f"A GridWorld grid_map must be a standard name ({', '.join(STANDARD_MAPS)}) or "
                f"a non-empty list of row strings, got {value!r}."
            )
        widths = {len(r) for r in value}
        if len(widths) != 1 or 0 in widths:
            raise QPRLError(f"GridWorld map rows must all have the same, non-zero length; got "
                            f"lengths {[len(r) for r in value]}.")
        bad = sorted({ch for r in value for ch in r} - {FREE, WALL})
        if bad:
            raise QPRLError(f"GridWorld map rows may hold only '{FREE}' (free) and '{WALL}' "
                            f"(wall); found {bad}.")
        geometry = cls(value)
        geometry._check_connected()
        name = next((k for k, rows in STANDARD_MAPS.items() if tuple(value) == rows), None)
        geometry.name = name
        return geometry

    def _check_connected(self) -> None:
        n = len(self.cells)
        if n < 2:
            raise QPRLError(f"A GridWorld map needs at least two free cells ('{FREE}'), got "
                            f"{n}.")
        moved = self.successors
        src = np.repeat(np.arange(n), len(MOVES))
        graph = csr_matrix((np.ones(src.size), (src, moved.reshape(-1))), shape=(n, n))
        count, labels = connected_components(graph, directed=False)
        if count > 1:
            cut = [list(map(int, c)) for c in self.cells[labels != labels[0]][:4]]
            raise QPRLError(
                f"The GridWorld map splits into {count} unconnected areas (e.g. cells {cut} "
                f"cannot be reached from {list(map(int, self.cells[0]))}); open a passage or "
                "wall the cut-off cells, so that every start reaches every goal."
            )

    # ----- cells and moves ------------------------------------------------------------------

    def in_bounds(self, cell: Any) -> np.ndarray:
        """Bool (...): whether integer cells (..., 2) lie on the grid."""
        rc = np.asarray(cell)
        return ((rc[..., 0] >= 0) & (rc[..., 0] < self.rows)
                & (rc[..., 1] >= 0) & (rc[..., 1] < self.cols))

    def is_free(self, cell: Any) -> np.ndarray:
        """Bool (...): whether integer cells (..., 2) are free (off-grid cells are not)."""
        rc = np.asarray(cell, dtype=np.int64)
        inside = self.in_bounds(rc)
        r = np.clip(rc[..., 0], 0, self.rows - 1)
        c = np.clip(rc[..., 1], 0, self.cols - 1)
        return inside & self.free[r, c]

    def cell_of(self, positions: np.ndarray) -> np.ndarray:
        """Integer cells (..., 2) of float positions [row, col] (rounded to the nearest)."""
        return np.rint(np.asarray(positions, dtype=np.float64)).astype(np.int64)

    def cell_ids(self, positions: np.ndarray) -> np.ndarray:
        """Index into ``cells`` of positions (..., 2); -1 for walls and off-grid positions."""
        rc = self.cell_of(positions)
        ok = self.in_bounds(rc)
        r = np.clip(rc[..., 0], 0, self.rows - 1)
        c = np.clip(rc[..., 1], 0, self.cols - 1)
        return np.where(ok, self.index[r, c], -1)

    @cached_property
    def successors(self) -> np.ndarray:
        """(N, 4) int: the cell index each action leads to from each cell (itself on a bump)."""
        target = self.cells[:, None, :] + np.asarray(MOVES)[None, :, :]
        ok = self.is_free(target)
        r = np.clip(target[..., 0], 0, self.rows - 1)
        c = np.clip(target[..., 1], 0, self.cols - 1)
        return np.where(ok, self.index[r, c], np.arange(len(self.cells))[:, None])

    def step(self, cell: tuple[int, int], action: int) -> tuple[int, int]:
        """The cell ``action`` leads to from free ``cell`` (the same cell on a bump)."""
        dr, dc = MOVES[action]
        target = (cell[0] + dr, cell[1] + dc)
        return target if bool(self.is_free(target)) else cell

    # ----- description ----------------------------------------------------------------------

    def to_list(self) -> list[str]:
        """The map's rows (JSON form, as env kwargs and cost configs store it)."""
        return list(self.rows_text)

    def describe_map(self) -> str | list[str]:
        """The standard name if it has one, else the rows."""
        return self.name or self.to_list()

    def render(self, marks: dict[tuple[int, int], str] | None = None) -> str:
        """The map as text, with ``marks`` (cell -> character) drawn over it."""
        grid = [list(r) for r in self.rows_text]
        for (r, c), ch in (marks or {}).items():
            grid[r][c] = ch
        return "\n".join("".join(r) for r in grid)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, GridGeometry) and self.rows_text == other.rows_text

    def __hash__(self) -> int:
        return hash(self.rows_text)

    def __repr__(self) -> str:
        label = self.name or "custom"
        return f"GridGeometry({label}, {self.rows}x{self.cols}, {len(self.cells)} free cells)"
