"""Maze geometry agrees with gymnasium-robotics and rejects malformed maps clearly."""

from __future__ import annotations

import gymnasium as gym
import gymnasium_robotics
import numpy as np
import pytest
from gymnasium_robotics.envs.maze import maps

from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.geometry import STANDARD_ENV_IDS, STANDARD_MAPS, MazeGeometry

gym.register_envs(gymnasium_robotics)


def test_standard_maps_match_gymnasium_robotics() -> None:
    assert STANDARD_MAPS["umaze"] == maps.U_MAZE
    assert STANDARD_MAPS["medium"] == maps.MEDIUM_MAZE
    assert STANDARD_MAPS["large"] == maps.LARGE_MAZE


@pytest.mark.parametrize("name", sorted(STANDARD_MAPS))
@pytest.mark.integration
def test_coordinates_match_gymnasium_robotics(name: str) -> None:
    geom = MazeGeometry.from_map(name)
    env = gym.make(STANDARD_ENV_IDS[name], maze_map=STANDARD_MAPS[name])
    maze = env.unwrapped.maze
    try:
        assert (geom.rows, geom.cols) == (maze.map_length, maze.map_width)
        cells = np.array([(i, j) for i in range(geom.rows) for j in range(geom.cols)])
        ours = geom.cell_to_xy(cells)
        theirs = np.array([maze.cell_rowcol_to_xy(c) for c in cells])
        np.testing.assert_allclose(ours, theirs)
        rng = np.random.default_rng(0)
        xmin, xmax, ymin, ymax = geom.extent()
        pts = rng.uniform([xmin, ymin], [xmax, ymax], size=(500, 2))
        theirs_rc = np.array([maze.cell_xy_to_rowcol(p) for p in pts])
        np.testing.assert_array_equal(geom.xy_to_cell(pts), theirs_rc)
        # The env's own free cells are ours.
        free_env = {tuple(c) for c in cells if maze.maze_map[c[0]][c[1]] != 1}
        assert free_env == {tuple(c) for c in geom.free_cells()}
    finally:
        env.close()


@pytest.mark.integration
def test_the_giant_maze_protocol_is_solved_by_the_expert_within_its_horizon() -> None:
    """OGBench's giant layout on gymnasium-robotics' Large env: the shipped protocol's tasks
    are free cells of it, and the noise-free expert reaches each within the horizon."""
    from qprl_offline.evaluation.context import build_context
    from qprl_offline.evaluation.evaluator import evaluate
    from qprl_offline.families.protocols import load_protocol
    from qprl_offline.families.registry import load_cost_model

    protocol = load_protocol("pointmaze-giant").with_overrides(episodes_per_task=1,
                                                               random_goals=0)
    context = build_context(protocol, load_cost_model("datasets/costs/giant-asym.yaml"))
    try:
        assert context.eval_env_kwargs()["maze_map"] == STANDARD_MAPS["giant"]
        result = evaluate(context.scenario.expert(), context, diagnostics=False)
    finally:
        context.close()
    assert [e.success for e in result.episodes] == [True] * 5
    assert max(e.length for e in result.episodes) < protocol.max_episode_steps
    assert all(e.optimal_cost >= 15.0 for e in result.episodes)  # long routes


def test_vectorised_shapes_and_round_trip() -> None:
    geom = MazeGeometry.from_map("large")
    cells = geom.free_cells()
    assert cells.shape == (len(cells), 2)
    batch = cells.reshape(1, -1, 2).repeat(3, axis=0)
    assert geom.cell_to_xy(batch).shape == batch.shape
    np.testing.assert_array_equal(geom.xy_to_cell(geom.cell_to_xy(batch)), batch)
    assert geom.is_free(cells).all()
    assert not geom.is_free([[0, 0], [-1, 3], [100, 2]]).any()
    assert geom.cell_to_xy([1, 1]).shape == (2,)


def test_scaling_matches_gymnasium_robotics_formula() -> None:
    geom = MazeGeometry.from_map("umaze", scaling=4.0)
    # AntMaze uses maze_size_scaling=4: cell (1, 1) of the 5x5 map sits at (-4, 4).
    np.testing.assert_allclose(geom.cell_to_xy([1, 1]), [-4.0, 4.0])
    assert geom.extent() == (-10.0, 10.0, -10.0, 10.0)


@pytest.mark.integration
def test_letter_cells_are_free_and_env_kwargs_build_an_env() -> None:
    geom = MazeGeometry.from_map(maps.MEDIUM_MAZE_DIVERSE_GR)
    assert geom == MazeGeometry.from_map("medium")
    custom = [[1, 1, 1, 1], [1, "r", 0, 1], [1, 1, "g", 1], [1, 1, 1, 1]]
    geom = MazeGeometry.from_map(custom)
    assert geom.to_list() == [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 0, 1], [1, 1, 1, 1]]
    env = gym.make("PointMaze_UMaze-v3", **geom.env_kwargs())
    try:
        obs, _ = env.reset(seed=0)
        assert geom.is_free_xy(obs["achieved_goal"])
        assert env.unwrapped.maze.map_length == 4
    finally:
        env.close()


def test_shortest_cell_path_is_a_shortest_4_connected_path() -> None:
    geom = MazeGeometry.from_map("medium")
    path = geom.shortest_cell_path((1, 1), (6, 6))
    assert path[0] == (1, 1) and path[-1] == (6, 6)
    assert len(path) - 1 == geom.bfs_distances((1, 1))[6, 6] == 10
    for a, b in zip(path[:-1], path[1:], strict=True):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
        assert geom.is_free(b)
    assert geom.shortest_cell_path((2, 2), (2, 2)) == [(2, 2)]
    with pytest.raises(QPRLError, match=r"start cell \(0, 0\) is a wall"):
        geom.shortest_cell_path((0, 0), (6, 6))


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ("mazy", "Unknown maze map name 'mazy'"),
        ([[1, 1, 1], [1, 0, 1, 1], [1, 1, 1]], "row 0 has 3 cells but row 1 has 4"),
        ([[1, 1, 1, 1], [1, 0, 2, 1], [1, 1, 1, 1]], "row 1, column 2 is 2"),
        ([[1, 1, 1, 1], [1, 0, "x", 1], [1, 1, 1, 1]], "row 1, column 2 is 'x'"),
        ([[1, 1, 1], [1, 0, 1], [1, 1, 1]], "has 1 free cell"),
        ([[1, 1, 1, 1], [0, 0, 0, 1], [1, 1, 1, 1]], r"cell \(row 1, col 0\) on the border"),
        (
            [[1, 1, 1, 1, 1], [1, 0, 1, 0, 1], [1, 1, 1, 1, 1]],
            r"not all connected: cell \(row 1, col 3\) cannot be reached",
        ),
        ([], "non-empty list of rows"),
        ([1, 0, 1], "row 0 is 1, not a list"),
    ],
)
def test_bad_maps_are_rejected_with_the_problem_named(bad: object, message: str) -> None:
    with pytest.raises(QPRLError, match=message):
        MazeGeometry.from_map(bad)  # type: ignore[arg-type]


def test_bad_scaling_is_rejected() -> None:
    with pytest.raises(QPRLError, match="scaling must be a positive number"):
        MazeGeometry.from_map("umaze", scaling=0.0)
