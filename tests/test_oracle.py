"""The optimal-cost oracle against mazes solvable by hand."""

from __future__ import annotations

import numpy as np
import pytest

from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.families.pointmaze.oracle import CostOracle, OracleConfig
from qprl_offline.families.registry import build_cost_model

CORRIDOR = [
    [1, 1, 1, 1, 1, 1, 1],
    [1, 0, 0, 0, 0, 0, 1],
    [1, 1, 1, 1, 1, 1, 1],
]
ROOM = [
    [1, 1, 1, 1, 1, 1, 1],
    [1, 0, 0, 0, 0, 0, 1],
    [1, 0, 0, 0, 0, 0, 1],
    [1, 0, 0, 0, 0, 0, 1],
    [1, 1, 1, 1, 1, 1, 1],
]
TIME_COST = 1e-3
CFG = OracleConfig()
STEPS_PER_UNIT = 1.0 / (CFG.max_speed * CFG.dt)  # fewest env steps per unit of Chebyshev length


def ramp_model(symmetric: bool = False, **extra: object):
    # Ramp from x=-2 to x=2 rising by 2: grade 0.5 = grade_ref, so uphill costs w_up per unit.
    return build_cost_model({
        "type": "terrain",
        "maze_map": CORRIDOR,
        "terrain": {"kind": "ramp", "start": [-2.0, 0.0], "end": [2.0, 0.0], "height": 2.0},
        "w_flat": 1.0, "w_up": 2.0, "w_down": 0.5, "grade_ref": 0.5,
        "time_cost": TIME_COST, "symmetric": symmetric, **extra,
    })


def test_corridor_ramp_matches_closed_form_both_directions() -> None:
    geom = MazeGeometry.from_map(CORRIDOR)
    oracle = CostOracle(geom, ramp_model())
    a, b = np.array([-2.0, 0.0]), np.array([2.0, 0.0])  # cell centres: grid nodes (odd res.)
    time = TIME_COST * 4.0 * STEPS_PER_UNIT
    up, down = oracle.optimal_cost(a, b), oracle.optimal_cost(b, a)
    assert up == pytest.approx(2.0 * 4.0 + time, rel=1e-9)  # w_up per unit over 4 units
    assert down == pytest.approx(0.5 * 4.0 + time, rel=1e-9)  # w_down per unit
    assert up > 3 * down
    # Off-node positions: within the grid's discretisation (the link segments to the nodes).
    a2, b2 = np.array([-2.03, 0.05]), np.array([1.96, -0.04])
    up2 = oracle.optimal_cost(a2, b2)
    assert up2 == pytest.approx(2.0 * 3.99 + TIME_COST * 3.99 * STEPS_PER_UNIT, rel=0.02)
    # Flat stretch beyond the ramp's top costs w_flat per unit.
    c = np.array([2.4, 0.0])
    assert oracle.optimal_cost(b, c) == pytest.approx(
        1.0 * 0.4 + TIME_COST * 0.4 * STEPS_PER_UNIT, abs=0.02
    )


def test_symmetric_model_gives_equal_costs_both_ways() -> None:
    geom = MazeGeometry.from_map(ROOM)
    model = build_cost_model({
        "type": "terrain", "maze_map": ROOM, "symmetric": True,
        "terrain": {"kind": "hills", "centers": [[0.0, 0.0]], "heights": [1.0], "widths": [0.7]},
    })
    oracle = CostOracle(geom, model)
    rng = np.random.default_rng(0)
    pts = oracle.sample_free(12, rng)
    forward = oracle.pairwise(pts, pts)
    np.testing.assert_allclose(forward, forward.T, rtol=1e-9, atol=1e-9)
    # ... while the asymmetric twin is not symmetric on the same pairs.
    asym = CostOracle(geom, build_cost_model({**model.describe(), "symmetric": False}))
    m = asym.pairwise(pts, pts)
    assert np.abs(m - m.T).max() > 0.1


def test_reverse_map_and_pairwise_agree_with_single_queries() -> None:
    geom = MazeGeometry.from_map("umaze")
    model = build_cost_model({
        "type": "terrain", "maze_map": "umaze",
        "terrain": {"kind": "ramp", "start": [-1.0, 1.0], "end": [-1.0, -1.0], "height": 1.0},
    })
    oracle = CostOracle(geom, model)
    goal = geom.cell_to_xy([3, 1])
    starts = geom.cell_to_xy(geom.free_cells())
    grid = oracle.cost_to_goal_map(goal)
    ids = oracle.nearest_node(starts)
    singles = np.array([oracle.optimal_cost(s, goal) for s in starts])
    # Cell centres are nodes, so the map at those nodes equals the single queries.
    np.testing.assert_allclose(grid[oracle.free][ids], singles, rtol=1e-9)
    np.testing.assert_allclose(oracle.pairwise(starts, [goal])[:, 0], singles, rtol=1e-9)
    assert np.isnan(grid[~oracle.free]).all()
    # UMaze: the far end of the U must go around the wall: longer than the straight line.
    assert oracle.optimal_cost(geom.cell_to_xy([1, 1]), goal) > 3.0


def test_hazard_detour_versus_penalty() -> None:
    geom = MazeGeometry.from_map(ROOM)
    base = {"type": "terrain", "maze_map": ROOM, "time_cost": TIME_COST, "hazard_cells": [[2, 3]]}
    a, b = np.array([-2.0, 0.0]), np.array([2.0, 0.0])
    time_straight = TIME_COST * 4.0 * STEPS_PER_UNIT
    # Cheap hazard: straight through the hazard cell (0, 0), paying the penalty once.
    cheap = CostOracle(geom, build_cost_model({**base, "hazard_penalty": 0.05}))
    assert cheap.optimal_cost(a, b) == pytest.approx(4.0 + 0.05 + time_straight, rel=1e-9)
    # Costly hazard: around the cell's corner (+-0.5, 0.5): 2*sqrt(1.5^2 + 0.5^2) + 1.
    costly = CostOracle(geom, build_cost_model({**base, "hazard_penalty": 5.0}))
    detour = 2 * np.hypot(1.5, 0.5) + 1.0
    c = costly.optimal_cost(a, b)
    assert detour < c < detour * 1.03 + 0.1  # 16-connected grid: within 2.7% + time cost
    path = costly.optimal_path(a, b)
    assert not costly.cost_model.hazard_at(path).any()
    assert cheap.cost_model.hazard_at(cheap.optimal_path(a, b)).any()


def test_joining_the_grid_charges_no_hazard_the_ball_would_not_enter() -> None:
    # The start sits just below a hazard patch whose nearest grid node lies inside it.
    geom = MazeGeometry.from_map(ROOM)
    model = build_cost_model({
        "type": "terrain", "maze_map": ROOM, "time_cost": TIME_COST, "hazard_penalty": 5.0,
        "hazard_boxes": [[-2.5, -1.5, 0.058, 0.5]],
    })
    oracle = CostOracle(geom, model)
    start, goal = np.array([-2.0, 0.057]), np.array([2.0, 0.0])
    assert model.hazard_at(oracle.node_xy[oracle.nearest_node(start)])
    assert not model.hazard_at(start)
    assert oracle.optimal_cost(start, goal) == pytest.approx(
        4.0 + TIME_COST * 4.0 * STEPS_PER_UNIT, abs=0.03  # grid snapping; +5 if it entered
    )


def test_goal_radius_and_clearance() -> None:
    geom = MazeGeometry.from_map(CORRIDOR)
    oracle = CostOracle(geom, ramp_model())
    a, b = np.array([-2.0, 0.0]), np.array([2.0, 0.0])
    full = oracle.optimal_cost(b, a)
    near = oracle.optimal_cost(b, a, radius=0.45)
    assert near == pytest.approx(full * (4.0 - 0.45) / 4.0, rel=0.03)
    assert oracle.optimal_cost(a, a + [0.1, 0.0], radius=0.45) == 0.0
    # No node lies within the ball's radius of a wall.
    ys = oracle.node_xy[:, 1]
    assert ys.max() <= 0.5 - CFG.ball_radius and ys.min() >= -0.5 + CFG.ball_radius


def test_bad_positions_are_named() -> None:
    geom = MazeGeometry.from_map(CORRIDOR)
    oracle = CostOracle(geom, ramp_model())
    with pytest.raises(QPRLError, match="wall"):
        oracle.optimal_cost([0.0, 1.0], [1.0, 0.0])
    with pytest.raises(QPRLError, match="connectivity"):
        CostOracle(geom, ramp_model(), connectivity=4)
