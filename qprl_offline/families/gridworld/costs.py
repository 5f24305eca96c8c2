"""The GridWorld terrain cost: what one move between cells costs (config ``type: grid_terrain``).

A step goes from cell p to cell p' (a neighbour, or p itself after a bump). With the move's
length L = |p' - p| (1 for a move, 0 for a bump) and dh = h(p') - h(p) on the terrain h:

    move (L > 0):  c = max(w_flat*L + k_up*relu(dh) - k_down*relu(-dh), min_rate*L)   asymmetric
                   c = max(w_flat*L + k_sym*|dh|,                        min_rate*L)   symmetric
    bump (L = 0):  c = time_cost

plus the hazard penalty (the shared ``DirectionalCost`` rule of qprl_offline/costs.py, with
k_up = (w_up - w_flat) / grade_ref, k_down = (w_flat - w_down) / grade_ref and
k_sym = (k_up - k_down) / 2): the asymmetric model adds P on a step into a hazard cell, the
symmetric one P/2 on a step into one and P/2 on a step out. On the shipped slope (one unit of
height per row, grade_ref 1) a move along a row costs w_flat = 1, a move up a row w_up = 2
and a move down a row w_down = 0.5 (the paper's Figure 4); ``gridworld-asym-steep.yaml`` has
the appendix's 5 and 1. Moves cost their rate alone, so these are the exact numbers; only a
step that does not move pays ``time_cost``, which keeps every cost strictly positive.

The identity the library relies on: wherever the ``min_rate`` clip does not bind,
c_asym(p -> p') = c_sym(p -> p') + U(p') - U(p) with U = k_pot*h + (P/2)*[hazard] and
k_pot = (k_up + k_down) / 2 (``potential_at``). So closed paths cost the same under both
models, both share their cheapest routes, and C*_asym(s, g) = C*_sym(s, g) + U(g) - U(s).
The clip binds only on a descent steeper than grade_ref*(w_flat - min_rate)/(w_flat - w_down)
per move: 1.8 units with the shipped numbers, never for the steep variant (w_down = w_flat),
and never on the shipped slope (1 unit per move); so only on custom terrains. There the
asymmetric step costs more than the identity says, and a round trip through it costs more
than under the symmetric twin.
"""

from __future__ import annotations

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
    check_rate_params,
    parse_shared_fields,
    strict_fields,
)
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import describe_cost_config
from qprl_offline.families.gridworld.geometry import GridGeometry
from qprl_offline.families.gridworld.terrain import (
    SlopeTerrain,
    Terrain,
    build_terrain,
    terrain_dict,
)
from qprl_offline.plain import to_plain


@dataclass(frozen=True)
class GridCostConfig:
    """Parameters of the GridWorld terrain cost (formulas in the module docstring)."""

    grid_map: str | tuple[str, ...] = "asym20"
    """Standard map name (asym20) or the map's rows ('.' free, '#' wall)."""
    terrain: Terrain = field(default_factory=SlopeTerrain)
    """Height per cell: a slope (default: +1 per row towards row 0) or explicit cells."""
    position_dims: tuple[int, ...] = (0, 1)
    """Observation indices holding (row, col)."""
    w_flat: float = 1.0
    """Cost of a move between cells of equal height."""
    w_up: float = 2.0
    """Cost of a move that climbs grade_ref."""
    w_down: float = 0.5
    """Cost of a move that descends grade_ref."""
    grade_ref: float = 1.0
    """Height change per move at which w_up / w_down apply (the slope's rise per row)."""
    min_rate: float = 0.1
    """Floor on a move's cost (> 0), for descents steeper than grade_ref."""
    time_cost: float = 0.125
    """Cost of a step that does not move (a bump into a wall or the edge), > 0. A power of
    two, like every other shipped rate, so that sums of step costs are exact in float32 and
    float64 alike (an optimal episode's cost / C* is exactly 1, closed paths cost exactly
    the same under the two twins)."""
    hazard_cells: tuple[tuple[int, int], ...] = ()
    """(row, col) of free cells that are hazards."""
    hazard_penalty: float = 5.0
    """Cost added on each step into a hazard cell (one violation each); the symmetric
    variant charges half on the way in and half on the way out."""
    symmetric: bool = False
    """Direction-independent variant with the same round-trip costs."""
    name: str = ""
    """Free-form label, e.g. 'gridworld-asym'."""


class GridTerrainCostModel(CostModel):
    """Asymmetric (or symmetric) per-move cost over a GridWorld map with terrain and hazards.

    Positions are observation dims ``position_dims``: [row, col] as floats."""

    type_name: ClassVar[str] = "grid_terrain"

    def __init__(self, config: GridCostConfig) -> None:
        self.config = config
        grid_map = config.grid_map
        self.geometry = GridGeometry.from_map(
            grid_map if isinstance(grid_map, str) else list(grid_map))
        _check_params(config, self.geometry)
        self.position_dims = tuple(config.position_dims)
        self.time_cost = float(config.time_cost)
        self.rates = DirectionalCost.of(config)
        self._hazard_grid = np.zeros((self.geometry.rows, self.geometry.cols), dtype=bool)
        for r, c in config.hazard_cells:
            self._hazard_grid[r, c] = True

    # ----- where the cost comes from ---------------------------------------------------------

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        return self.config.terrain.elevation(np.asarray(positions, dtype=np.float64),
                                             self.geometry)

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        g = self.geometry
        rc = g.cell_of(positions)
        r = np.clip(rc[..., 0], 0, g.rows - 1)
        c = np.clip(rc[..., 1], 0, g.cols - 1)
        return g.in_bounds(rc) & self._hazard_grid[r, c]

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """U = k_pot * h + (P/2) * [in hazard]: c_asym - c_sym = U(p') - U(p) where the clip
        does not bind; identically 0 for the symmetric model."""
        return self.rates.potential(self.elevation_at(positions), self.hazard_at(positions))

    # ----- the cost --------------------------------------------------------------------------

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        p_next = np.asarray(p_next, dtype=np.float64)
        length = np.linalg.norm(p_next - p, axis=-1)
        dh = self.elevation_at(p_next) - self.elevation_at(p)
        step = np.where(length > 0, self.rates.movement(length, dh), self.time_cost)
        return step + self.rates.hazard_cost(self.hazard_at(p), self.hazard_at(p_next))

    # ----- description -----------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        out = describe_cost_config(self.type_name, self.config)
        out["terrain"] = to_plain(terrain_dict(self.config.terrain))
        return out

    def __repr__(self) -> str:
        kind = "symmetric" if self.config.symmetric else "asymmetric"
        label = f" {self.config.name!r}" if self.config.name else ""
        return f"GridTerrainCostModel({kind}{label}, {self.geometry!r})"


def unit_cost_model(geometry: GridGeometry) -> GridTerrainCostModel:
    """Every move costs 1 (flat terrain, no hazards): C* is the number of moves, so Dijkstra
    under it is breadth-first search (the collection expert's planner)."""
    return GridTerrainCostModel(GridCostConfig(
        grid_map=tuple(geometry.to_list()), terrain=SlopeTerrain(0.0, 0.0), w_flat=1.0,
        w_up=1.0, w_down=1.0, time_cost=1.0, hazard_penalty=0.0, symmetric=True, name="unit"))


def _check_params(cfg: GridCostConfig, geometry: GridGeometry) -> None:
    check_rate_params(cfg)
    if cfg.min_rate <= 0:
        raise QPRLError(f"GridWorld cost config min_rate must be > 0 (a move pays no time "
                        f"cost, so the floor is what keeps it positive); got {cfg.min_rate}.")
    check_dims(cfg.position_dims, "position_dims")
    if len(cfg.position_dims) != 2:
        raise QPRLError(f"The GridWorld cost needs two position_dims (row, col), got "
                        f"{list(cfg.position_dims)}.")
    for cell in cfg.hazard_cells:
        if len(cell) != 2 or not bool(geometry.is_free(cell)):
            raise QPRLError(
                f"Hazard cell {list(cell)} is not a free cell of the {geometry.rows}x"
                f"{geometry.cols} map (walls and off-map cells cannot be hazards). Use "
                "[row, col] of a '.' cell."
            )
    cfg.terrain.check(geometry)


def build_grid_cost(config: Mapping[str, Any]) -> GridTerrainCostModel:
    """A GridTerrainCostModel from a config dict (``type: grid_terrain``; unknown keys are
    errors)."""
    kwargs = strict_fields(GridCostConfig, config, "the grid_terrain cost config",
                           extra=("type", "library_version"))
    if "grid_map" in kwargs:
        raw = kwargs["grid_map"]
        geometry = GridGeometry.from_map(raw)  # clear messages for bad names and rows
        kwargs["grid_map"] = raw if isinstance(raw, str) else tuple(geometry.to_list())
    if "terrain" in kwargs:
        kwargs["terrain"] = build_terrain(kwargs["terrain"])
    parse_shared_fields(kwargs, numbers=RATE_KEYS, dims=("position_dims",))
    if "hazard_cells" in kwargs:
        cells = as_tuple(kwargs["hazard_cells"] or [], 2, "hazard_cells")
        if any(len(c) != 2 or any(int(v) != v for v in c) for c in cells):
            raise QPRLError(f"hazard_cells must be [row, col] integer pairs, got "
                            f"{[list(c) for c in cells]}.")
        kwargs["hazard_cells"] = tuple((int(r), int(c)) for r, c in cells)
    return GridTerrainCostModel(GridCostConfig(**kwargs))
