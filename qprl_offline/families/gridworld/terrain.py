"""Terrain heights over a GridWorld map: the h(row, col) the cost model charges climbs on.

Two kinds (a cost config's ``terrain: {kind: ...}``):

- ``slope`` (the default): a plane, h = rise_per_row * (rows - 1 - row) + rise_per_col * col.
  The shipped configs use rise_per_row 1, rise_per_col 0: the grid rises by one unit per row
  from the bottom edge (h = 0) to the top edge (h = 19 on the 20x20 map), so the top-right
  goal corner lies 19 units above the bottom-left start corner, every move up a row climbs
  one unit, every move down descends one, and moves along a row are flat, as in the paper's
  Figure 4 (horizontal 1, up 2, down 0.5).
- ``cells``: one height per cell, rows x cols like the map (wall cells too), for custom
  terrains (a ridge, a pit).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import as_tuple, floats, parse_number, strict_fields
from qprl_offline.errors import QPRLError
from qprl_offline.families.gridworld.geometry import GridGeometry


@dataclass(frozen=True)
class SlopeTerrain:
    """A plane rising towards row 0 (and towards the last column, if rise_per_col > 0)."""

    kind: ClassVar[str] = "slope"
    rise_per_row: float = 1.0
    """Height gained per row moved up (towards row 0); 0 on the bottom row."""
    rise_per_col: float = 0.0
    """Height gained per column moved right; 0 in column 0."""

    def elevation(self, positions: np.ndarray, geometry: GridGeometry) -> np.ndarray:
        rc = np.asarray(positions, dtype=np.float64)
        return self.rise_per_row * (geometry.rows - 1 - rc[..., 0]) + self.rise_per_col * rc[..., 1]

    def check(self, geometry: GridGeometry) -> None:
        """A plane fits any map; its rises must be finite."""
        for name in ("rise_per_row", "rise_per_col"):
            if not np.isfinite(getattr(self, name)):
                raise QPRLError(f"Slope terrain {name} must be a finite number, got "
                                f"{getattr(self, name)!r}.")


@dataclass(frozen=True)
class CellTerrain:
    """One height per cell; positions take the height of their (nearest) cell."""

    kind: ClassVar[str] = "cells"
    heights: tuple[tuple[float, ...], ...]
    """rows x cols heights, row 0 at the top like the map."""

    def elevation(self, positions: np.ndarray, geometry: GridGeometry) -> np.ndarray:
        grid = np.asarray(self.heights, dtype=np.float64)
        rc = geometry.cell_of(positions)
        return grid[np.clip(rc[..., 0], 0, geometry.rows - 1),
                    np.clip(rc[..., 1], 0, geometry.cols - 1)]

    def check(self, geometry: GridGeometry) -> None:
        try:
            grid = np.asarray(self.heights, dtype=np.float64)
        except ValueError:
            grid = np.zeros(0)
        if grid.shape != (geometry.rows, geometry.cols):
            raise QPRLError(f"Cell terrain heights must be {geometry.rows} rows of "
                            f"{geometry.cols} numbers (one per cell of the map), got rows of "
                            f"lengths {[len(r) for r in self.heights]}.")
        if not np.isfinite(grid).all():
            raise QPRLError("Cell terrain heights must all be finite numbers.")


Terrain = SlopeTerrain | CellTerrain
TERRAINS: dict[str, type] = {t.kind: t for t in (SlopeTerrain, CellTerrain)}


def terrain_dict(terrain: Terrain) -> dict[str, Any]:
    """The terrain as its config mapping (``kind`` plus its fields)."""
    return {"kind": terrain.kind, **dataclasses.asdict(terrain)}


def build_terrain(data: Any) -> Terrain:
    """A terrain from its config mapping (unknown keys are errors naming the allowed ones)."""
    if not isinstance(data, Mapping):
        raise QPRLError(f"Cost config terrain must be a mapping with a 'kind' key "
                        f"({', '.join(TERRAINS)}), got {data!r}.")
    kind = data.get("kind", SlopeTerrain.kind)
    if not isinstance(kind, str) or kind not in TERRAINS:
        raise QPRLError(f"Unknown GridWorld terrain kind {kind!r}; use one of "
                        f"{sorted(TERRAINS)}.")
    cls = TERRAINS[kind]
    kwargs = strict_fields(cls, data, f"terrain (kind {kind})", extra=("kind",))
    if cls is CellTerrain:
        if "heights" not in kwargs:
            raise QPRLError("Terrain kind 'cells' needs 'heights': one list of numbers per "
                            "map row.")
        return CellTerrain(floats(as_tuple(kwargs["heights"], 2, "terrain.heights")))
    return SlopeTerrain(**{k: parse_number(v, f"terrain.{k}") for k, v in kwargs.items()})
