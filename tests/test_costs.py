"""Cost models: the formula on hand-made transitions, symmetry, positivity, hazards, configs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from qprl_offline.costs import load_cost_config
from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.costs import TerrainCostModel
from qprl_offline.families.registry import build_cost_model, load_cost_model
from qprl_offline.version import __version__

COSTS_DIR = Path(__file__).resolve().parent.parent / "datasets" / "costs"
# The maze terrain configs; the FetchPush incline ones are tested in test_incline_costs.py.
SHIPPED = sorted(p for p in COSTS_DIR.glob("*.yaml") if load_cost_config(p)["type"] == "terrain")

# UMaze with a ramp of grade 0.25 along x and y: h(-1, 1) = 0.75, h(0, 1) = 1.0.
RAMP: dict[str, Any] = {
    "type": "terrain",
    "maze_map": "umaze",
    "terrain": {"kind": "ramp", "start": [-1.5, -1.5], "end": [1.5, 1.5], "height": 1.5},
    "w_flat": 1.0,
    "w_up": 2.0,
    "w_down": 0.5,
    "grade_ref": 0.25,
    "min_rate": 0.1,
    "time_cost": 0.001,
    "hazard_cells": [[3, 1]],
    "hazard_penalty": 5.0,
}


def model(**overrides: Any) -> TerrainCostModel:
    m = build_cost_model({**RAMP, **overrides})
    assert isinstance(m, TerrainCostModel)
    return m


def obs_at(*xy: tuple[float, float]) -> np.ndarray:
    """Flat PointMaze observations [x, y, vx, vy] at the given positions (velocities junk)."""
    out = np.zeros((len(xy), 4))
    out[:, :2] = xy
    out[:, 2:] = [3.0, -2.0]
    return out


def random_free_positions(m: TerrainCostModel, n: int, rng: np.random.Generator) -> np.ndarray:
    xmin, xmax, ymin, ymax = m.geometry.extent()
    pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(20 * n, 2))
    return pts[m.geometry.is_free_xy(pts)][:n]


def test_uphill_costs_more_than_the_reverse_move_exactly() -> None:
    m = model()
    a, b = obs_at((-1.0, 1.0)), obs_at((0.0, 1.0))
    np.testing.assert_allclose(m.elevation_at(a[:, :2]), [0.75])
    np.testing.assert_allclose(m.elevation_at(b[:, :2]), [1.0])
    up = m.cost(a, None, b)  # L = 1, dh = +0.25 at grade_ref: rate w_up = 2
    down = m.cost(b, None, a)  # dh = -0.25: rate w_down = 0.5
    np.testing.assert_allclose(up, [0.001 + 2.0])
    np.testing.assert_allclose(down, [0.001 + 0.5])
    # Half the grade: k_up = 4, k_down = 2 per unit height.
    flatter = model(terrain={**RAMP["terrain"], "height": 0.75})
    np.testing.assert_allclose(flatter.cost(a, None, b), [0.001 + 1.0 + 4 * 0.125])
    np.testing.assert_allclose(flatter.cost(b, None, a), [0.001 + 1.0 - 2 * 0.125])


def test_flat_move_costs_distance_plus_time() -> None:
    m = model()
    # Along the ramp's contour (direction (1, -1)) the height does not change.
    a, b = obs_at((0.0, 1.0)), obs_at((0.3, 0.7))
    np.testing.assert_allclose(m.cost(a, None, b), [0.001 + np.hypot(0.3, 0.3)])
    np.testing.assert_allclose(m.cost(a, None, a), [0.001])


def test_steep_descent_is_floored_at_min_rate() -> None:
    m = model(terrain={**RAMP["terrain"], "height": 6.0})  # grade 1.0 > grade_ref
    a, b = obs_at((-1.0, 1.0)), obs_at((-0.9, 1.0))
    # Raw descent: 0.1 * 1 - 2 * 0.1 = -0.1 < 0, so the floor 0.1 * L applies.
    np.testing.assert_allclose(m.cost(b, None, a), [0.001 + 0.1 * 0.1])
    np.testing.assert_allclose(m.cost(a, None, b), [0.001 + 0.1 + 4 * 0.1])


def test_symmetric_variant_is_direction_independent_with_equal_round_trips() -> None:
    asym, sym = model(), model(symmetric=True)
    rng = np.random.default_rng(1)
    p = random_free_positions(asym, 400, rng)
    q = p + rng.normal(scale=0.05, size=p.shape)
    np.testing.assert_allclose(sym.segment_cost(p, q), sym.segment_cost(q, p))
    assert not np.allclose(asym.segment_cost(p, q), asym.segment_cost(q, p))
    # Exact hand value: k_sym = (4 - 2) / 2 = 1 per unit height.
    a, b = obs_at((-1.0, 1.0)), obs_at((0.0, 1.0))
    np.testing.assert_allclose(sym.cost(a, None, b), [0.001 + 1.0 + 0.25])
    # Round trips a -> b -> a, and closed random polygons, cost the same under both models.
    np.testing.assert_allclose(
        asym.cost(a, None, b) + asym.cost(b, None, a), sym.cost(a, None, b) + sym.cost(b, None, a)
    )
    loop = np.concatenate([p[:50], p[:1]])
    np.testing.assert_allclose(
        asym.segment_cost(loop[:-1], loop[1:]).sum(), sym.segment_cost(loop[:-1], loop[1:]).sum()
    )


def test_asymmetric_minus_symmetric_is_the_potential_difference() -> None:
    asym, sym = model(), model(symmetric=True)
    rng = np.random.default_rng(2)
    p = random_free_positions(asym, 300, rng)
    q = p + rng.normal(scale=0.1, size=p.shape)
    assert (asym.hazard_at(p) != asym.hazard_at(q)).any()  # some steps cross the hazard edge
    diff = asym.segment_cost(p, q) - sym.segment_cost(p, q)
    np.testing.assert_allclose(diff, asym.potential_at(q) - asym.potential_at(p), atol=1e-12)
    # U = (4 + 2) / 2 * h + 5 / 2 * [in hazard]
    np.testing.assert_allclose(
        asym.potential_at(p), 3.0 * asym.elevation_at(p) + 2.5 * asym.hazard_at(p)
    )
    assert np.all(sym.potential_at(p) == 0)


def test_symmetric_hazard_penalty_is_split_between_entry_and_exit() -> None:
    sym = model(symmetric=True)
    outside, inside = obs_at((-0.4, -1.0)), obs_at((-0.6, -1.0))  # hazard cell (3, 1)
    flat = model(symmetric=True, hazard_cells=[])
    into = sym.cost(outside, None, inside) - flat.cost(outside, None, inside)
    out = sym.cost(inside, None, outside) - flat.cost(inside, None, outside)
    np.testing.assert_allclose([into[0], out[0]], [2.5, 2.5])
    assert sym.step_info(outside, None, inside)["hazard_entry"].all()
    assert not sym.step_info(inside, None, outside)["hazard_entry"].any()


@pytest.mark.parametrize("maze", ["umaze", "medium", "large", "giant"])
def test_shipped_terrain_never_hits_the_floor(maze: str) -> None:
    """grade_ref is chosen so the clip never binds: the potential identity holds exactly."""
    asym = load_cost_model(COSTS_DIR / f"{maze}-asym.yaml")
    sym = load_cost_model(COSTS_DIR / f"{maze}-sym.yaml")
    rng = np.random.default_rng(5)
    p = random_free_positions(asym, 5000, rng)
    step = rng.normal(size=p.shape)
    q = p + 0.07 * step / np.linalg.norm(step, axis=-1, keepdims=True)  # PointMaze's top speed
    diff = asym.segment_cost(p, q) - sym.segment_cost(p, q)
    np.testing.assert_allclose(diff, asym.potential_at(q) - asym.potential_at(p), atol=1e-12)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_costs_are_strictly_positive_on_random_transitions(path: Path) -> None:
    m = load_cost_model(path)
    rng = np.random.default_rng(3)
    p = random_free_positions(m, 2000, rng)
    q = np.concatenate([p[:500], p[500:] + rng.normal(scale=0.3, size=p[500:].shape)])
    obs = np.concatenate([p, rng.normal(size=p.shape)], axis=-1)
    nxt = np.concatenate([q, rng.normal(size=q.shape)], axis=-1)
    c = m.cost(obs, rng.uniform(-1, 1, size=(len(p), 2)), nxt)
    assert c.shape == (len(p),)
    assert np.all(c >= m.time_cost) and m.time_cost > 0
    np.testing.assert_allclose(c[:500], m.time_cost)  # staying put costs exactly time_cost


def test_vectorised_cost_matches_a_plain_loop() -> None:
    m = model()
    rng = np.random.default_rng(4)
    p = random_free_positions(m, 64, rng).reshape(8, 8, 2)
    q = p + rng.normal(scale=0.2, size=p.shape)
    batch = m.segment_cost(p, q)
    assert batch.shape == (8, 8)
    loop = np.array([[m.segment_cost(p[i, j], q[i, j]) for j in range(8)] for i in range(8)])
    np.testing.assert_allclose(batch, loop)


def test_hazard_entry_is_counted_once_per_entry() -> None:
    m = model()  # hazard cell (3, 1): x in [-1.5, -0.5), y in (-1.5, -0.5]
    xs = np.concatenate([np.linspace(0.2, -1.2, 15), np.linspace(-1.2, 0.2, 15)])
    traj = obs_at(*[(x, -1.0) for x in xs])
    info = m.step_info(traj[:-1], None, traj[1:])
    assert info["hazard_entry"].sum() == 1
    assert info["hazard"].sum() == m.hazard(traj[1:]).sum() > 1
    assert info["cost"].dtype == np.float32 and info["elevation"].dtype == np.float32
    assert info["hazard"].dtype == bool and info["hazard_entry"].dtype == bool
    no_hazard = model(hazard_cells=[])
    extra = m.cost(traj[:-1], None, traj[1:]) - no_hazard.cost(traj[:-1], None, traj[1:])
    np.testing.assert_allclose(extra.sum(), 5.0)
    np.testing.assert_allclose(extra[info["hazard_entry"]], [5.0])


def test_hazard_boxes_cover_only_their_patch() -> None:
    m = model(hazard_cells=[], hazard_boxes=[[1.05, 1.5, 1.05, 1.5]])
    inside, centre = np.array([1.2, 1.2]), np.array([1.0, 1.0])
    assert m.hazard_at(inside) and not m.hazard_at(centre)


def test_grid_and_hills_terrain_values() -> None:
    heights = [[float(10 * i + j) for j in range(5)] for i in range(5)]
    grid = model(terrain={"kind": "grid", "heights": heights})
    geom = grid.geometry
    np.testing.assert_allclose(grid.elevation_at(geom.cell_to_xy([1, 2])), 12.0)
    midpoint = (geom.cell_to_xy([1, 2]) + geom.cell_to_xy([2, 3])) / 2
    np.testing.assert_allclose(grid.elevation_at(midpoint), (12 + 13 + 22 + 23) / 4)
    hills = model(terrain={"kind": "hills", "centers": [[0, 1]], "heights": [1.5], "widths": [0.5]})
    np.testing.assert_allclose(hills.elevation_at([0.0, 1.0]), 1.5)
    np.testing.assert_allclose(hills.elevation_at([0.5, 1.0]), 1.5 * np.exp(-0.5))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_describe_round_trips_through_json(path: Path) -> None:
    m = load_cost_model(path)
    d = m.describe()
    assert d["type"] == "terrain" and d["library_version"] == __version__
    rebuilt = build_cost_model(json.loads(json.dumps(d)))
    assert rebuilt == m and rebuilt.describe() == d
    assert model() != model(w_up=3.0)


def test_shipped_configs_come_in_asym_sym_pairs_on_free_hazards() -> None:
    names = {p.stem for p in SHIPPED}
    mazes = ("umaze", "medium", "large", "giant")
    assert {f"{m}-{v}" for m in mazes for v in ("asym", "sym")} <= names
    for maze in mazes:
        asym = load_cost_config(COSTS_DIR / f"{maze}-asym.yaml")
        sym = load_cost_config(COSTS_DIR / f"{maze}-sym.yaml")
        assert asym.pop("symmetric") is False and sym.pop("symmetric") is True
        asym.pop("name"), sym.pop("name")
        assert asym == sym
        m = load_cost_model(COSTS_DIR / f"{maze}-asym.yaml")
        # a few hazard cells (giant, with 86 free cells: 3)
        assert m.hazard_at(m.geometry.cell_to_xy(m.geometry.free_cells())).sum() <= 3
        # Every hazard is avoidable: free cells stay connected without the hazard cells.
        free = m.geometry.maze_map.copy()
        for r, c in m.config.hazard_cells:
            free[r, c] = 1
        from qprl_offline.families.pointmaze.geometry import MazeGeometry

        MazeGeometry.from_map(free.tolist())


def test_hazard_on_a_wall_names_the_cell() -> None:
    with pytest.raises(QPRLError, match=r"Hazard cell \[2, 1\] is not a free cell"):
        model(hazard_cells=[[2, 1]])
    with pytest.raises(QPRLError, match=r"Hazard box .* centred at \[0.0, 0.0\]"):
        model(hazard_boxes=[[-0.5, 0.5, -0.5, 0.5]])


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"w_upp": 2.0}, r"Unknown key 'w_upp' in the terrain cost config\. Allowed keys: .*w_up"),
        (
            {"terrain": {"kind": "ramp", "start": [0, 0], "end": [1, 1], "hight": 1}},
            r"Unknown key 'hight' in terrain \(kind ramp\)\. Allowed keys: end, height",
        ),
        ({"terrain": {"kind": "volcano"}}, "Unknown terrain kind 'volcano'"),
        ({"terrain": {"kind": "ramp", "start": [0, 0]}}, "needs key 'end'"),
        ({"type": "fetch"}, "'type' is 'fetch'; it must be one of"),
        ({"time_cost": 0.0}, "time_cost must be > 0"),
        ({"w_up": 0.7}, "0 < w_down <= w_flat <= w_up"),
        ({"w_flat": "one"}, "w_flat must be a number"),
        ({"maze_map": [[1, 1, 1], [1, 0, 1], [1, 1, 1]]}, "has 1 free cell"),
        ({"maze_map": "tiny"}, "Unknown maze map name 'tiny'"),
        ({"terrain": {"kind": "grid", "heights": [[0.0, 1.0]]}}, r"shape \(1, 2\)"),
    ],
)
def test_bad_configs_raise_clear_errors(overrides: dict[str, Any], message: str) -> None:
    with pytest.raises(QPRLError, match=message):
        model(**overrides)


def test_custom_map_config_and_missing_maze_map() -> None:
    custom = [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    m = model(maze_map=custom, hazard_cells=[[1, 2]], terrain={"kind": "flat"})
    assert m.describe()["maze_map"] == custom
    assert build_cost_model(m.describe()) == m
    config = {k: v for k, v in RAMP.items() if k != "maze_map"}
    with pytest.raises(QPRLError, match="needs a 'maze_map'"):
        build_cost_model(config)


def test_load_cost_config_errors(tmp_path: Path) -> None:
    with pytest.raises(QPRLError, match="does not exist"):
        load_cost_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("type: terrain\nmaze_map: [1, 2\n")
    with pytest.raises(QPRLError, match="is not valid YAML"):
        load_cost_config(bad)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("type: terrain\nmaze_map: umaze\nhazard_penalt: 1\n")
    with pytest.raises(QPRLError, match=r"wrong\.yaml.*Unknown key 'hazard_penalt'"):
        load_cost_model(wrong)


def test_observation_too_short_is_a_clear_error() -> None:
    with pytest.raises(QPRLError, match=r"reads observation dims \[0, 1\]"):
        model().cost(np.zeros((3, 1)), None, np.zeros((3, 1)))
