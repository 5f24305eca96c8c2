"""The maze terrain cost: PointMaze's cost model (formulas in qprl_offline/costs.py).

A ``TerrainCostModel`` charges a move over a height field h(x, y) with the shared
``DirectionalCost`` rule; h comes from a terrain (flat, ramp, hills or per-cell grid) and
the hazards from maze cells and boxes. Config ``type: terrain``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import (
    RATE_KEYS,
    CostModel,
    DirectionalCost,
    as_tuple,
    check_dims,
    check_hazard_boxes,
    check_rate_params,
    floats,
    in_boxes,
    parse_number,
    parse_shared_fields,
    strict_fields,
)
from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.plain import to_plain
from qprl_offline.version import __version__

# --------------------------------------------------------------------------------------------
# Terrains: h(x, y)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlatTerrain:
    """h = 0 everywhere: costs reduce to distance (plus time and hazards)."""

    kind: ClassVar[str] = "flat"

    def elevation(self, xy: np.ndarray, geometry: MazeGeometry) -> np.ndarray:
        return np.zeros(xy.shape[:-1])


@dataclass(frozen=True)
class RampTerrain:
    """A linear ramp: h = height * clip(t, 0, 1), t the projection of (x, y) onto start->end."""

    kind: ClassVar[str] = "ramp"
    start: tuple[float, float]
    """(x, y) where the ramp begins (h = 0 at and behind it)."""
    end: tuple[float, float]
    """(x, y) where the ramp reaches ``height`` (and stays there beyond)."""
    height: float
    """Height gained from start to end (negative for a ramp going down)."""

    def __post_init__(self) -> None:
        if math.dist(self.start, self.end) == 0:
            raise QPRLError(f"Ramp start and end are the same point {list(self.start)}; "
                            "give two different (x, y) points.")

    def elevation(self, xy: np.ndarray, geometry: MazeGeometry) -> np.ndarray:
        s, e = np.asarray(self.start), np.asarray(self.end)
        d = e - s
        t = ((xy - s) @ d) / float(d @ d)
        return self.height * np.clip(t, 0.0, 1.0)


@dataclass(frozen=True)
class HillsTerrain:
    """A sum of Gaussian bumps: h = sum_i heights_i * exp(-|p - centers_i|^2 / (2 widths_i^2))."""

    kind: ClassVar[str] = "hills"
    centers: tuple[tuple[float, float], ...]
    """(x, y) of each bump."""
    heights: tuple[float, ...]
    """Peak height of each bump (negative for a hollow)."""
    widths: tuple[float, ...]
    """Standard deviation of each bump, in world units (> 0)."""

    def __post_init__(self) -> None:
        n = len(self.centers)
        if n == 0 or len(self.heights) != n or len(self.widths) != n:
            raise QPRLError(
                f"Hills terrain needs equally long, non-empty centers, heights and widths; got "
                f"{n} centers, {len(self.heights)} heights, {len(self.widths)} widths."
            )
        if any(w <= 0 for w in self.widths):
            raise QPRLError(f"Hills widths must be > 0, got {list(self.widths)}.")

    def elevation(self, xy: np.ndarray, geometry: MazeGeometry) -> np.ndarray:
        c = np.asarray(self.centers)  # (K, 2)
        sq = ((xy[..., None, :] - c) ** 2).sum(-1)  # (..., K)
        w = np.asarray(self.widths)
        return (np.asarray(self.heights) * np.exp(-sq / (2 * w**2))).sum(-1)


@dataclass(frozen=True)
class GridTerrain:
    """Per-cell heights over the maze map, bilinear between cell centres (flat past the edge)."""

    kind: ClassVar[str] = "grid"
    heights: tuple[tuple[float, ...], ...]
    """One height per maze cell, rows x cols like the maze_map (wall cells too)."""

    def elevation(self, xy: np.ndarray, geometry: MazeGeometry) -> np.ndarray:
        grid = np.asarray(self.heights, dtype=np.float64)
        rows, cols = grid.shape
        # Continuous (row, col) coordinates with integers at cell centres.
        v = np.clip((geometry.y_center - xy[..., 1]) / geometry.scaling - 0.5, 0, rows - 1)
        u = np.clip((xy[..., 0] + geometry.x_center) / geometry.scaling - 0.5, 0, cols - 1)
        i0 = np.minimum(np.floor(v).astype(np.int64), rows - 2)
        j0 = np.minimum(np.floor(u).astype(np.int64), cols - 2)
        fv, fu = v - i0, u - j0
        top = grid[i0, j0] * (1 - fu) + grid[i0, j0 + 1] * fu
        bottom = grid[i0 + 1, j0] * (1 - fu) + grid[i0 + 1, j0 + 1] * fu
        return top * (1 - fv) + bottom * fv


Terrain = FlatTerrain | RampTerrain | HillsTerrain | GridTerrain
TERRAINS: dict[str, type] = {
    t.kind: t for t in (FlatTerrain, RampTerrain, HillsTerrain, GridTerrain)
}


# --------------------------------------------------------------------------------------------
# Terrain cost model
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TerrainCostConfig:
    """Parameters of the maze terrain cost (see the module docstring for the formula)."""

    maze_map: str | tuple[tuple[int, ...], ...]
    """Standard map name (umaze, medium, large) or the map rows (1 wall, 0 free)."""
    terrain: Terrain = field(default_factory=FlatTerrain)
    """Elevation h(x, y): flat, ramp, hills or grid."""
    scaling: float = 1.0
    """Maze cell size in world units (1 for PointMaze)."""
    position_dims: tuple[int, ...] = (0, 1)
    """Observation indices holding (x, y)."""
    w_flat: float = 1.0
    """Cost per unit moved on flat ground."""
    w_up: float = 2.0
    """Cost per unit moved uphill on a slope of grade ``grade_ref``."""
    w_down: float = 0.5
    """Cost per unit moved downhill on a slope of grade ``grade_ref``."""
    grade_ref: float = 0.5
    """Slope (height per unit) at which w_up / w_down apply; match the terrain's typical slope."""
    min_rate: float = 0.1
    """Floor on the movement cost per unit moved, for slopes steeper than grade_ref."""
    time_cost: float = 0.001
    """Cost of every step (> 0). A step moves at most max_speed*dt, so this is at least
    time_cost / (max_speed*dt) per unit length: the oracle adds it per length."""
    hazard_cells: tuple[tuple[int, int], ...] = ()
    """(row, col) of free cells that are hazards."""
    hazard_boxes: tuple[tuple[float, float, float, float], ...] = ()
    """(xmin, xmax, ymin, ymax) hazard patches smaller than a cell, e.g. a corridor's edge."""
    hazard_penalty: float = 5.0
    """Cost added on each step that enters a hazard (each entry is one violation); the
    symmetric variant charges half of it on entry and half on exit."""
    symmetric: bool = False
    """Direction-independent variant with the same round-trip costs."""
    name: str = ""
    """Free-form label, e.g. 'umaze-asym'."""


class TerrainCostModel(CostModel):
    """Asymmetric (or symmetric) traversal cost over a maze with terrain and hazards."""

    type_name: ClassVar[str] = "terrain"

    def __init__(self, config: TerrainCostConfig) -> None:
        self.config = config
        self.geometry = MazeGeometry.from_map(
            config.maze_map if isinstance(config.maze_map, str) else [list(r) for r in
                                                                     config.maze_map],
            scaling=config.scaling,
        )
        _check_params(config, self.geometry)
        self.position_dims = tuple(config.position_dims)
        self.time_cost = float(config.time_cost)
        self.rates = DirectionalCost.of(config)
        self.k_up, self.k_down = self.rates.k_up, self.rates.k_down
        self.k_sym, self.k_potential = self.rates.k_sym, self.rates.k_potential
        self._hazard_grid = np.zeros(self.geometry.maze_map.shape, dtype=bool)
        for r, c in config.hazard_cells:
            self._hazard_grid[r, c] = True
        self._hazard_boxes = np.asarray(config.hazard_boxes, dtype=np.float64).reshape(-1, 4)

    # ----- geometry of the cost ------------------------------------------------------------

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        xy = np.asarray(positions, dtype=np.float64)
        return self.config.terrain.elevation(xy, self.geometry)

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """U = k_pot * h + (P/2) * [in hazard], so c_asym - c_sym = U(p') - U(p) where the
        clip does not bind; identically 0 for the symmetric model."""
        return self.rates.potential(self.elevation_at(positions), self.hazard_at(positions))

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        xy = np.asarray(positions, dtype=np.float64)
        rc = self.geometry.xy_to_cell(xy)
        inside = self.geometry.in_bounds(rc)
        r = np.clip(rc[..., 0], 0, self.geometry.rows - 1)
        c = np.clip(rc[..., 1], 0, self.geometry.cols - 1)
        return (inside & self._hazard_grid[r, c]) | in_boxes(xy, self._hazard_boxes)

    # ----- the cost ------------------------------------------------------------------------

    def movement_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """The terrain part of the cost (no time cost, no hazard penalty)."""
        p = np.asarray(p, dtype=np.float64)
        p_next = np.asarray(p_next, dtype=np.float64)
        length = np.linalg.norm(p_next - p, axis=-1)
        dh = self.elevation_at(p_next) - self.elevation_at(p)
        return self.rates.movement(length, dh)

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        p_next = np.asarray(p_next, dtype=np.float64)
        hazard = self.rates.hazard_cost(self.hazard_at(p), self.hazard_at(p_next))
        return self.time_cost + self.movement_cost(p, p_next) + hazard

    def minimum_cost_per_unit(self) -> float:
        """A lower bound on the movement cost per unit length (the oracle's A* heuristic)."""
        return float(self.config.min_rate)

    # ----- description ---------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        cfg = self.config
        terrain = {"kind": cfg.terrain.kind, **to_plain(dataclasses.asdict(cfg.terrain))}
        out: dict[str, Any] = {"type": self.type_name, "library_version": __version__}
        for f in dataclasses.fields(cfg):
            out[f.name] = to_plain(getattr(cfg, f.name))
        out["terrain"] = terrain
        return out

    def __repr__(self) -> str:
        kind = "symmetric" if self.config.symmetric else "asymmetric"
        label = f" {self.config.name!r}" if self.config.name else ""
        return f"TerrainCostModel({kind}{label}, {self.geometry!r}, {self.config.terrain.kind})"


def _check_params(cfg: TerrainCostConfig, geometry: MazeGeometry) -> None:
    check_rate_params(cfg, extra_finite=("scaling",))
    check_dims(cfg.position_dims, "position_dims")
    if len(cfg.position_dims) != 2:
        raise QPRLError(f"The maze terrain cost needs two position_dims (x, y), got "
                        f"{list(cfg.position_dims)}.")
    for cell in cfg.hazard_cells:
        if len(cell) != 2 or not bool(geometry.is_free(cell)):
            raise QPRLError(
                f"Hazard cell {list(cell)} is not a free cell of the {geometry.rows}x"
                f"{geometry.cols} maze (walls and off-map cells cannot be hazards). Use "
                "[row, col] of a cell whose maze_map entry is 0."
            )
    check_hazard_boxes(cfg.hazard_boxes)
    for box in cfg.hazard_boxes:
        center = ((box[0] + box[1]) / 2, (box[2] + box[3]) / 2)
        if not bool(geometry.is_free_xy(center)):
            raise QPRLError(f"Hazard box {list(box)} is centred at {list(center)}, which is in "
                            "a wall or off the maze; centre it in a free cell.")
    if isinstance(cfg.terrain, GridTerrain):
        shape = np.asarray(cfg.terrain.heights, dtype=np.float64).shape
        if shape != geometry.maze_map.shape:
            raise QPRLError(f"Grid terrain heights have shape {shape} but the maze is "
                            f"{geometry.maze_map.shape}; give one height per maze cell.")


def _build_terrain(data: Any) -> Terrain:
    if not isinstance(data, Mapping):
        raise QPRLError(f"Cost config terrain must be a mapping with a 'kind' key, got {data!r}.")
    kind = data.get("kind", "flat")
    if not isinstance(kind, str) or kind not in TERRAINS:
        raise QPRLError(f"Unknown terrain kind {kind!r}; use one of {sorted(TERRAINS)}.")
    cls = TERRAINS[kind]
    kwargs = strict_fields(cls, data, f"terrain (kind {kind})", extra=("kind",))
    depths = {"start": 1, "end": 1, "height": 0, "centers": 2, "heights": 1 if kind == "hills"
              else 2, "widths": 1}
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in kwargs]
    if missing:
        raise QPRLError(f"Terrain kind {kind!r} needs key {missing[0]!r} "
                        f"(all of: {[f.name for f in dataclasses.fields(cls)]}).")
    parsed = {}
    for k, v in kwargs.items():
        key = f"terrain.{k}"
        parsed[k] = float(parse_number(v, key)) if depths[k] == 0 else as_tuple(v, depths[k], key)
        if depths[k] > 0:
            parsed[k] = floats(parsed[k])
    for k in ("start", "end"):
        if k in parsed and len(parsed[k]) != 2:
            raise QPRLError(f"Ramp {k} must be an (x, y) pair, got {list(parsed[k])}.")
    if "centers" in parsed and any(len(c) != 2 for c in parsed["centers"]):
        raise QPRLError("Hills centers must be (x, y) pairs.")
    return cls(**parsed)


def build_terrain_model(config: Mapping[str, Any]) -> TerrainCostModel:
    """A TerrainCostModel from a config dict (``type: terrain``; unknown keys are errors)."""
    kwargs = strict_fields(TerrainCostConfig, config, "the terrain cost config",
                            extra=("type", "library_version"))
    if "maze_map" not in kwargs:
        raise QPRLError("The terrain cost config needs a 'maze_map': a standard name "
                        "(umaze, medium, large) or a list of rows of 0 (free) and 1 (wall).")
    maze_map = kwargs["maze_map"]
    if not isinstance(maze_map, str):
        # Validate through MazeGeometry (clear messages), then keep plain ints.
        kwargs["maze_map"] = tuple(tuple(r) for r in MazeGeometry.from_map(maze_map).to_list())
    if "terrain" in kwargs:
        kwargs["terrain"] = _build_terrain(kwargs["terrain"])
    parse_shared_fields(kwargs, numbers=(*RATE_KEYS, "scaling"), dims=("position_dims",))
    if "hazard_cells" in kwargs:
        cells = as_tuple(kwargs["hazard_cells"] or [], 2, "hazard_cells")
        if any(len(c) != 2 or any(int(v) != v for v in c) for c in cells):
            raise QPRLError(f"hazard_cells must be [row, col] integer pairs, got {cells}.")
        kwargs["hazard_cells"] = tuple((int(r), int(c)) for r, c in cells)
    return TerrainCostModel(TerrainCostConfig(**kwargs))
