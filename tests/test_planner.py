"""The waypoint planner: on the oracle's own costs it routes along the shortest cell path,
it is seeded, it goes straight for a goal within reach, and it survives a cut graph."""

from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from qprl_offline.data.goal_sampler import FlatTransitions
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.planner import (
    DataSupport,
    PlannedPolicy,
    PlannerConfig,
    hazard_crossings,
    sample_landmarks,
)
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.families.pointmaze.oracle import CostOracle
from qprl_offline.families.registry import build_cost_model

GEOMETRY = MazeGeometry.from_map("umaze")
ONE_CELL = PlannerConfig(landmarks=50, reach=1.2, sampling="uniform", update_every=1)
"""Reach 1.2: only a neighbouring cell's centre (cost ~1) is within reach."""
FLAT = build_cost_model({"type": "terrain", "maze_map": "umaze"})
ORACLE = CostOracle(GEOMETRY, FLAT)


class OracleDistance:
    """A 'learned' distance that is the oracle's C*: the planner's best case."""

    spec = {"obs_dim": 4, "action_dim": 2}

    def __init__(self, cut: bool = False) -> None:
        self.cut = cut  # make the top row unreachable from the bottom row

    def goal_codes(self, states: np.ndarray) -> np.ndarray:
        return np.asarray(states)[:, :2]

    def distances_between_codes(self, sources: np.ndarray, codes: np.ndarray,
                                paired: bool = False) -> np.ndarray:
        if paired:
            return np.array([self.distances_between_codes(s[None], c[None])[0, 0]
                             for s, c in zip(sources, codes, strict=True)])
        d = ORACLE.pairwise(sources, codes)
        if self.cut:
            rows_s = GEOMETRY.xy_to_cell(sources)[:, 0]
            rows_g = GEOMETRY.xy_to_cell(codes)[:, 0]
            d = np.where((rows_s[:, None] == 3) & (rows_g[None, :] < 3), np.inf, d)
        return d

    def distance(self, observations: np.ndarray, goal_states: np.ndarray) -> np.ndarray:
        return np.diagonal(self.distances_between_codes(self.goal_codes(observations),
                                                        self.goal_codes(goal_states)))

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.zeros((len(observation), 2))


def cell_centres() -> SimpleNamespace:
    """A 'data module' whose states are the free cells' centres, each once."""
    cells = GEOMETRY.free_cells()
    xy = GEOMETRY.cell_to_xy(cells).astype(np.float32)
    states = np.hstack([xy, np.zeros_like(xy)])
    obs = [states[:2], *(states[i:i + 1] for i in range(2, len(states)))]  # one transition
    t = FlatTransitions.from_episodes(obs, [np.zeros((len(o) - 1, 2)) for o in obs],
                                      [np.ones(len(o) - 1) for o in obs],
                                      achieved_goals=[o[:, :2] for o in obs])
    return SimpleNamespace(train_transitions=t, goal_dims=np.array([0, 1]),
                           goal_template=np.zeros(4, dtype=np.float32))


def walk(policy: PlannedPolicy, start_cell: tuple[int, int], goal_cell: tuple[int, int],
         geometry: MazeGeometry = GEOMETRY) -> list[tuple[int, int]]:
    """Teleport to each waypoint the planner hands out; the cells visited, start to goal."""
    here = geometry.cell_to_xy(np.array(start_cell))
    goal = geometry.cell_to_xy(np.array(goal_cell))
    cells = [tuple(start_cell)]
    for _ in range(20):
        target = policy.waypoints(np.array([[*here, 0.0, 0.0]]), goal[None])[0]
        cells.append(tuple(int(v) for v in geometry.xy_to_cell(target)))
        if np.allclose(target, goal):
            return cells
        here = target
    raise AssertionError(f"no arrival: {cells}")


def test_route_on_the_oracles_costs_is_the_shortest_cell_path() -> None:
    policy = PlannedPolicy(OracleDistance(), cell_centres(),
                           ONE_CELL)
    assert len(policy.graph) == len(GEOMETRY.free_cells())
    route = walk(policy, (1, 1), (3, 1))
    expected = [tuple(int(v) for v in c) for c in GEOMETRY.shortest_cell_path((1, 1), (3, 1))]
    assert route == expected
    assert policy.stats["plans"] == 1  # one Dijkstra per goal, not one per step


def test_a_goal_within_reach_gets_no_waypoint_and_sampling_is_seeded() -> None:
    policy = PlannedPolicy(OracleDistance(), cell_centres(),
                           ONE_CELL)
    obs = np.array([[*GEOMETRY.cell_to_xy(np.array([1, 1])), 0.0, 0.0]])
    near = GEOMETRY.cell_to_xy(np.array([1, 2]))[None]
    np.testing.assert_array_equal(policy.waypoints(obs, near), near)
    dm = cell_centres()
    values = dm.train_transitions.achieved_goals
    a = sample_landmarks(dm.train_transitions, values, 4, "farthest", seed=3)
    b = sample_landmarks(dm.train_transitions, values, 4, "farthest", seed=3)
    np.testing.assert_array_equal(a, b)
    one = PlannedPolicy(OracleDistance(), dm, PlannerConfig(landmarks=4, seed=3))
    two = PlannedPolicy(OracleDistance(), dm, PlannerConfig(landmarks=4, seed=3))
    np.testing.assert_array_equal(one.graph.weights, two.graph.weights)


def test_an_unreachable_goal_falls_back_to_the_goal_itself() -> None:
    policy = PlannedPolicy(OracleDistance(cut=True), cell_centres(),
                           ONE_CELL)
    obs = np.array([[*GEOMETRY.cell_to_xy(np.array([3, 3])), 0.0, 0.0]])
    goal = GEOMETRY.cell_to_xy(np.array([1, 1]))[None]
    np.testing.assert_array_equal(policy.waypoints(obs, goal), goal)
    assert policy.stats["unreachable"] == 1
    assert policy.act(obs, goal).shape == (1, 2)


def test_summary_splits_each_control_step_into_controller_and_planner_time() -> None:
    class SlowController:
        def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
            time.sleep(0.005)
            return np.zeros((len(observation), 2))

    policy = PlannedPolicy(OracleDistance(), cell_centres(), ONE_CELL,
                           controller=SlowController())
    obs = np.array([[*GEOMETRY.cell_to_xy(np.array([3, 3])), 0.0, 0.0]])
    for _ in range(3):
        policy.act(obs, GEOMETRY.cell_to_xy(np.array([1, 1]))[None])
    summary = policy.summary()
    assert summary["controller_ms"] >= 5.0
    assert summary["overhead_ms"] > 0.0
    assert summary["act_ms"] == pytest.approx(summary["controller_ms"] + summary["overhead_ms"])


def test_a_model_without_a_distance_is_refused_clearly() -> None:
    with pytest.raises(QPRLError, match="needs a learned distance.*goal_codes"):
        PlannedPolicy(object(), cell_centres())
    with pytest.raises(QPRLError, match="sampling 'grid'"):
        PlannerConfig(sampling="grid")


def test_the_oracle_route_hands_out_points_ahead_on_the_optimal_path() -> None:
    from qprl_offline.families.pointmaze.route import OracleRoutePolicy

    class Recorder:
        name = "recorder"

        def __init__(self) -> None:
            self.targets: list[np.ndarray] = []

        def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
            self.targets.append(np.asarray(desired_goal)[0].copy())
            return np.zeros((len(observation), 2))

    recorder = Recorder()
    policy = OracleRoutePolicy(recorder, ORACLE, spacing=1.0)
    start, goal = GEOMETRY.cell_to_xy(np.array([1, 1])), GEOMETRY.cell_to_xy(np.array([3, 1]))
    here = start
    for _ in range(12):  # teleport to each target: the walk follows the U to the goal
        policy.act(np.array([[*here, 0.0, 0.0]]), goal[None])
        here = recorder.targets[-1]
    np.testing.assert_allclose(recorder.targets[-1], goal, atol=1e-6)
    cells = [tuple(int(v) for v in GEOMETRY.xy_to_cell(t)) for t in recorder.targets]
    assert (2, 3) in cells  # through the U's bend, never through the wall at (2, 1)
    steps = np.linalg.norm(np.diff(np.array([start, *recorder.targets]), axis=0), axis=1)
    assert steps.max() <= 1.0 + 1e-6  # at most `spacing` ahead along the path


LOOP = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 0, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
"""A ring around one wall: from (1, 1) to (1, 3) the short way passes (1, 2), the long way
goes round the bottom."""


LOOP_GEOMETRY = MazeGeometry.from_map(LOOP)
LOOP_COST = build_cost_model({"type": "terrain", "maze_map": LOOP, "hazard_cells": [[1, 2]],
                              "hazard_penalty": 0.5})
"""A cheap hazard: the cost-optimal route still cuts through it."""
LOOP_ORACLE = CostOracle(LOOP_GEOMETRY, LOOP_COST)


class LoopDistance(OracleDistance):
    def distances_between_codes(self, sources: np.ndarray, codes: np.ndarray,
                                paired: bool = False) -> np.ndarray:
        d = LOOP_ORACLE.pairwise(sources, codes)
        return np.diagonal(d).copy() if paired else d


def loop_centres() -> SimpleNamespace:
    """The loop's free cells' centres, each once, as a data module."""
    xy = LOOP_GEOMETRY.cell_to_xy(LOOP_GEOMETRY.free_cells()).astype(np.float32)
    states = np.hstack([xy, np.zeros_like(xy)])
    obs = [states[:2], *(states[i:i + 1] for i in range(2, len(states)))]  # one transition
    return SimpleNamespace(
        train_transitions=FlatTransitions.from_episodes(
            obs, [np.zeros((len(o) - 1, 2)) for o in obs], [np.ones(len(o) - 1) for o in obs],
            achieved_goals=[o[:, :2] for o in obs]),
        goal_dims=np.array([0, 1]), goal_template=np.zeros(4, dtype=np.float32))


def loop_route(policy: PlannedPolicy, start: tuple[int, int] = (1, 1),
               goal_cell: tuple[int, int] = (1, 3)) -> list[tuple[int, int]]:
    """The loop's cells the planner hands out, up to the goal's (``walk`` without the start)."""
    return walk(policy, start, goal_cell, LOOP_GEOMETRY)[1:]


def crosses_the_hazard(start: tuple[int, int], legs: list[tuple[int, int]]) -> np.ndarray:
    """Per leg of a route from ``start``: does its straight segment cross the loop's hazard?"""
    points = LOOP_GEOMETRY.cell_to_xy(np.array([start, *legs])).astype(np.float32)
    crossed = hazard_crossings(np.hstack([points[:-1], np.zeros_like(points[:-1])]),
                               np.hstack([points[1:], np.zeros_like(points[1:])]),
                               LOOP_COST.hazard, 8, 64)
    return np.diag(crossed)


def test_hazard_aware_routes_go_round_the_hazard() -> None:
    from qprl_offline.families.pointmaze.route import HazardAverseCost

    dm = loop_centres()
    plain = PlannedPolicy(LoopDistance(), dm, ONE_CELL)
    assert (1, 2) in loop_route(plain)
    config = PlannerConfig(landmarks=50, reach=1.2, sampling="uniform", update_every=1,
                           avoid_hazards=True)
    safe = PlannedPolicy(LoopDistance(), dm, config, hazards=LOOP_COST)
    assert safe.graph.unsafe.sum() == 1
    assert loop_route(safe) == [(2, 1), (3, 1), (3, 2), (3, 3), (2, 3), (1, 3)]
    # A reach that spans the hazard: the plain planner heads straight for the goal across
    # it; the hazard-aware one neither goes straight nor takes a first or last edge across.
    far = dataclasses.replace(config, reach=5.0, avoid_hazards=False)
    assert loop_route(PlannedPolicy(LoopDistance(), dm, far)) == [(1, 3)]
    legs = loop_route(PlannedPolicy(LoopDistance(), dm, dataclasses.replace(
        far, avoid_hazards=True), hazards=LOOP_COST))
    assert len(legs) > 1 and not crosses_the_hazard((1, 1), legs).any(), legs
    with pytest.raises(QPRLError, match="hazard test"):
        PlannedPolicy(LoopDistance(), dm, config)
    # the oracle's hazard-free route goes the long way round as well
    start, goal = LOOP_GEOMETRY.cell_to_xy(np.array([[1, 1], [1, 3]]))
    assert LOOP_COST.hazard_at(LOOP_ORACLE.optimal_path(start, goal)).any()
    averse = CostOracle(LOOP_GEOMETRY, HazardAverseCost(LOOP_COST))
    assert not LOOP_COST.hazard_at(averse.optimal_path(start, goal)).any()


def test_straight_when_clear_plans_only_where_the_straight_way_is_blocked() -> None:
    safe = PlannerConfig(landmarks=50, reach=1.2, sampling="uniform", update_every=1,
                         avoid_hazards=True)
    straight = dataclasses.replace(safe, straight_when_clear=True)
    # Two cells down the clear left column: beyond reach, so the plain planner stops on the
    # way; going straight when clear heads for the goal at once.
    assert loop_route(PlannedPolicy(LoopDistance(), loop_centres(), safe,
                                    hazards=LOOP_COST), goal_cell=(3, 1)) == [(2, 1), (3, 1)]
    assert loop_route(PlannedPolicy(LoopDistance(), loop_centres(), straight,
                                    hazards=LOOP_COST), goal_cell=(3, 1)) == [(3, 1)]
    # Across the hazard the straight way is blocked: waypoints until it is clear.
    legs = loop_route(PlannedPolicy(LoopDistance(), loop_centres(), straight,
                                    hazards=LOOP_COST))
    assert len(legs) > 1 and not crosses_the_hazard((1, 1), legs).any(), legs
    with pytest.raises(QPRLError, match="straight_when_clear"):
        dataclasses.replace(straight, avoid_hazards=False)


def test_plans_are_exact_shortest_paths_even_over_zero_cost_edges() -> None:
    from scipy.sparse.csgraph import bellman_ford

    dm = cell_centres()
    policy = PlannedPolicy(OracleDistance(), dm, ONE_CELL)
    g = policy.graph
    n = len(g)
    # two landmarks at one place: a zero-cost edge between them (a dense scipy graph would
    # read it as no edge; the stored weight is clamped to 1e-9)
    g.weights[0, 1] = g.weights[1, 0] = 0.0
    from qprl_offline.evaluation.planner import _sparse_reversed

    g.reversed, g.witnesses = _sparse_reversed(g.weights, policy.config)
    goal = GEOMETRY.cell_to_xy(np.array([3, 1]))
    route = policy.plan(goal)
    dense = np.full((n + 1, n + 1), np.inf)
    dense[:n, :n] = np.maximum(g.weights, 1e-9).T
    np.fill_diagonal(dense, 0.0)
    from qprl_offline.evaluation.planner import penalised

    last = penalised(np.maximum(OracleDistance().distances_between_codes(
        g.states[:, :2], goal[None])[:, 0], 0.0), ONE_CELL.reach, ONE_CELL.edge_penalty)
    dense[n, :n] = np.maximum(last, 1e-9)
    from scipy.sparse import csr_matrix

    finite = np.isfinite(dense) & ~np.eye(n + 1, dtype=bool)
    rows, cols = np.nonzero(finite)
    exact = bellman_ford(csr_matrix((dense[rows, cols], (rows, cols)), shape=dense.shape),
                         directed=True, indices=n)[:n]
    np.testing.assert_allclose(route.cost_to_goal, exact, rtol=1e-12, atol=1e-12)


def test_reach_from_the_data_is_the_median_distance_k_steps_apart() -> None:
    from qprl_offline.evaluation.planner import reach_from_data

    # one straight trajectory along UMaze's top corridor, 0.1 apart: on the oracle's own
    # costs (flat terrain, unit cost per unit length) 5 steps are about 0.5
    xs = np.linspace(-1.2, 1.2, 25, dtype=np.float32)
    states = np.stack([xs, np.ones_like(xs), 0 * xs, 0 * xs], 1)
    t = FlatTransitions.from_episodes([states], [np.zeros((24, 2))], [np.ones(24)],
                                      achieved_goals=[states[:, :2]])
    reach = reach_from_data(OracleDistance(), t, np.array([0, 1]), np.zeros(4), 5, seed=0)
    expected = float(np.median(ORACLE.pairwise(states[:5, :2], states[5:10, :2]).diagonal()))
    assert reach == pytest.approx(expected, rel=0.2)
    assert 0.3 < reach < 0.8
    with pytest.raises(QPRLError, match="longer than every logged trajectory"):
        reach_from_data(OracleDistance(), t, np.array([0, 1]), np.zeros(4), 100, seed=0)
    dm = SimpleNamespace(train_transitions=t, goal_dims=np.array([0, 1]),
                         goal_template=np.zeros(4, dtype=np.float32))
    policy = PlannedPolicy(OracleDistance(), dm, PlannerConfig(landmarks=10, reach_steps=5))
    assert policy.config.reach == pytest.approx(reach)


def test_each_sub_env_keeps_its_own_progress_towards_a_shared_goal() -> None:
    policy = PlannedPolicy(OracleDistance(), cell_centres(), ONE_CELL)
    starts = GEOMETRY.cell_to_xy(np.array([[1, 1], [2, 3]]))
    obs = np.hstack([starts, np.zeros_like(starts)])
    goal = np.repeat(GEOMETRY.cell_to_xy(np.array([3, 1]))[None], 2, axis=0)
    targets = policy.waypoints(obs, goal)
    cells = [tuple(int(v) for v in GEOMETRY.xy_to_cell(t)) for t in targets]
    assert cells == [(1, 2), (3, 3)]  # one plan, two episodes at two places along it
    assert policy.stats["plans"] == 1
    assert policy.routes[0].waypoint != policy.routes[1].waypoint
    policy.begin_episodes(goal[1:], rows=np.array([1]))  # sub-env 1 starts a new episode
    assert set(policy.routes) == {0}
    policy.begin_episodes(goal[:1])  # without rows: every row heading for that goal
    assert policy.routes == {}


def test_a_waypoint_never_reached_is_dropped_and_planned_round() -> None:
    geometry = MazeGeometry.from_map(LOOP)
    oracle = CostOracle(geometry, build_cost_model({"type": "terrain", "maze_map": LOOP}))

    class LoopDistance(OracleDistance):
        def distances_between_codes(self, sources: np.ndarray, codes: np.ndarray,
                                    paired: bool = False) -> np.ndarray:
            d = oracle.pairwise(sources, codes)
            return np.diagonal(d).copy() if paired else d

    xy = geometry.cell_to_xy(geometry.free_cells()).astype(np.float32)
    states = np.hstack([xy, np.zeros_like(xy)])
    dm = SimpleNamespace(
        train_transitions=FlatTransitions.from_episodes(
            [states], [np.zeros((len(states) - 1, 2))], [np.ones(len(states) - 1)],
            achieved_goals=[xy]),
        goal_dims=np.array([0, 1]), goal_template=np.zeros(4, dtype=np.float32))
    config = PlannerConfig(landmarks=50, reach=1.2, sampling="uniform", give_up_after=3)
    policy = PlannedPolicy(LoopDistance(), dm, config)
    here, goal = geometry.cell_to_xy(np.array([1, 1])), geometry.cell_to_xy(np.array([1, 3]))
    blocked = (1, 2)  # the controller cannot enter this cell: it stays where it is
    handed_out = []
    for _ in range(30):
        target = policy.waypoints(np.array([[*here, 0.0, 0.0]]), goal[None])[0]
        if np.allclose(target, goal):
            break
        cell = tuple(int(v) for v in geometry.xy_to_cell(target))
        handed_out.append(cell)
        if cell != blocked:
            here = target
    else:
        raise AssertionError(f"no arrival: {handed_out}")
    # asked for 4 steps (give_up_after 3 + the step that gives up), then never again
    assert handed_out[:4] == [blocked] * 4 and blocked not in handed_out[4:]
    assert policy.stats["waypoints_dropped"] == 1 and policy.stats["plans"] == 2
    assert np.isinf(policy.routes[0].cost_to_goal[policy.routes[0].dropped.pop()])


def test_landmarks_are_distinct_goal_values() -> None:
    dm = cell_centres()
    t = dm.train_transitions
    twice = FlatTransitions(np.vstack([t.observations] * 2), np.vstack([t.actions] * 2),
                            np.concatenate([t.costs] * 2),
                            np.concatenate([t.episode_lengths] * 2),
                            achieved_goals=np.vstack([t.achieved_goals] * 2))
    for sampling in ("farthest", "uniform"):
        picked = sample_landmarks(twice, twice.achieved_goals, 40, sampling, seed=0)
        assert len(picked) == len(GEOMETRY.free_cells())  # 7 cells, each once
        assert len(np.unique(twice.achieved_goals[picked], axis=0)) == len(picked)


def test_farthest_point_landmarks_are_the_greedy_sequence_over_the_seeded_pool() -> None:
    # The reference: the pool the sampler draws (ten times the count, seeded), then the plain
    # greedy rule, each next landmark the pool value farthest from those chosen so far.
    rng = np.random.default_rng(0)
    goals = rng.uniform(-3.0, 3.0, size=(601, 3)).astype(np.float32)  # one 600-step walk
    walks = FlatTransitions(goals, np.zeros((601, 2), np.float32), np.ones(601, np.float32),
                            np.array([600]), achieved_goals=goals)
    count, seed = 25, 7
    draw = np.random.default_rng(seed)
    pool = draw.choice(walks.num_states, size=10 * count, replace=False)
    values = goals[pool].astype(np.float64)
    chosen = [int(draw.integers(pool.size))]
    for _ in range(count - 1):
        gaps = np.linalg.norm(values[:, None] - values[chosen][None], axis=-1).min(axis=1)
        chosen.append(int(gaps.argmax()))
    expected = np.sort(pool[chosen])
    np.testing.assert_array_equal(
        sample_landmarks(walks, goals, count, "farthest", seed=seed), expected)


def random_walks(episodes: int = 3, steps: int = 120, seed: int = 0) -> SimpleNamespace:
    """A 'data module' of random walks in a 4-d state (position, velocity)."""
    rng = np.random.default_rng(seed)
    obs = [np.cumsum(rng.normal(0, 0.1, (steps + 1, 4)), 0).astype(np.float32)
           for _ in range(episodes)]
    t = FlatTransitions.from_episodes(obs, [np.zeros((steps, 2))] * episodes,
                                      [np.full(steps, 0.1)] * episodes,
                                      achieved_goals=[o[:, :2] for o in obs])
    return SimpleNamespace(train_transitions=t, goal_dims=np.array([0, 1]),
                           goal_template=np.zeros(4, dtype=np.float32))


def untrained_qprl() -> Any:
    """A randomly initialised QPRL: its d is a quasimetric plus a potential by construction."""
    import torch

    from qprl_offline.learners.base import make_spec
    from qprl_offline.learners.qprl import QPRL

    torch.manual_seed(0)
    return QPRL(spec=make_spec(4, 2, [0, 1]), network={
        "latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
        "potential_hidden": [32], "head_dim": 16, "head_components": 4, "head_hidden": [32],
        "actor_hidden": [32]}).eval()


def short_reach(model: Any, dm: SimpleNamespace) -> PlannerConfig:
    """200 landmarks and a reach that spans a few of them, so routes have several hops."""
    config = PlannerConfig(landmarks=200, sampling="uniform", update_every=1)
    probe = PlannedPolicy(model, dm, config)
    return dataclasses.replace(config, reach=float(np.quantile(probe.graph.distance, 0.05)))


def test_the_bounded_waypoint_choice_is_the_exhaustive_one_on_a_quasimetric() -> None:
    model, dm = untrained_qprl(), random_walks()
    config = short_reach(model, dm)
    bounded = PlannedPolicy(model, dm, config)
    exhaustive = PlannedPolicy(model, dm, dataclasses.replace(config, bound=False))
    rng = np.random.default_rng(1)
    g = bounded.graph
    obs = g.states[rng.choice(len(g), 6)] + rng.normal(0, 0.05, (6, 4)).astype(np.float32)
    goals = g.goal_values[rng.choice(len(g), 6)]
    for step in range(12):  # walk towards each waypoint handed out, with some slip
        if step == 3:  # sub-env 2 starts afresh beside rows already on their way
            for policy in (bounded, exhaustive):
                policy.begin_episodes(goals[2:3], rows=np.array([2]))
        targets = bounded.waypoints(obs, goals)
        np.testing.assert_array_equal(targets, exhaustive.waypoints(obs, goals))
        obs = obs.copy()
        obs[:, :2] += 0.5 * (targets - obs[:, :2]) + rng.normal(0, 0.02, (6, 2))
    assert bounded.stats["choices"] == exhaustive.stats["choices"] > 0
    # (the rows' asks are computed together, so each row gets the union: 6 rows, 200 landmarks)
    assert (bounded.summary()["distances_per_choice"]
            < 0.75 * exhaustive.summary()["distances_per_choice"] == 0.75 * len(g))


def test_dominated_edges_leave_every_plans_costs_unchanged() -> None:
    from qprl_offline.evaluation.planner import dominated_edges

    # 0 -> 2 directly costs 3, through 1 costs 2: dominated; at exactly 2 it is kept (a tie)
    w = np.array([[0.0, 1.0, 3.0], [np.inf, 0.0, 1.0], [1.0, np.inf, 0.0]])
    assert dominated_edges(w, 2)[0, 2] and not dominated_edges(w, 2)[[0, 1, 2], [1, 2, 0]].any()
    w[0, 2] = 2.0
    assert not dominated_edges(w, 2)[0, 2]
    assert not dominated_edges(w, 0).any()
    model, dm = untrained_qprl(), random_walks()
    config = short_reach(model, dm)
    pruned = PlannedPolicy(model, dm, config)
    full = PlannedPolicy(model, dm, dataclasses.replace(config, prune_through=0))
    assert pruned.graph.reversed.nnz < 0.95 * full.graph.reversed.nnz  # 9% here, 85% on Large
    for goal in pruned.graph.goal_values[::40]:
        np.testing.assert_allclose(pruned.plan(goal).cost_to_goal, full.plan(goal).cost_to_goal,
                                   rtol=1e-12, atol=0)
    # a plan round dropped landmarks restores the edges pruned through them: the same costs
    # as the unpruned graph, for dropped witnesses above all
    rng = np.random.default_rng(0)
    witnesses = pruned.graph.witnesses
    busiest = np.bincount(witnesses.ravel(), minlength=len(pruned.graph)).argsort()[::-1]
    for without in [{3, 4}, set(busiest[:1].tolist()), set(busiest[:6].tolist()),
                    set(rng.choice(len(pruned.graph), 20, replace=False).tolist())]:
        assert pruned.graph.reversed_without(without).nnz < full.graph.reversed.nnz
        for goal in pruned.graph.goal_values[::80]:
            np.testing.assert_allclose(pruned.plan(goal, without).cost_to_goal,
                                       full.plan(goal, without).cost_to_goal, rtol=1e-12,
                                       atol=0)


class PrefersFirstMove:
    """A greedy discrete controller over four moves that ranks them 0 > 1 > 2 > 3 whatever
    the state or waypoint: it points into the same wall every time."""

    def __init__(self) -> None:
        from qprl_offline.models.actions import ActionSpace

        self.action_space = ActionSpace("discrete", 4)

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        return np.tile([0.4, 0.3, 0.2, 0.1], (len(observation), 1))

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return self.action_preferences(observation, desired_goal).argmax(1)


def test_break_loops_takes_the_best_move_not_yet_tried_from_here() -> None:
    config = dataclasses.replace(ONE_CELL, break_loops=True)
    policy = PlannedPolicy(OracleDistance(), cell_centres(), config,
                           controller=PrefersFirstMove())
    here = np.hstack([GEOMETRY.cell_to_xy(np.array([[1, 1], [1, 2]])), np.zeros((2, 2))])
    goal = np.repeat(GEOMETRY.cell_to_xy(np.array([3, 1]))[None], 2, axis=0)
    moved = here.copy()
    np.testing.assert_array_equal(policy.act(here, goal), [0, 0])
    # row 0 stays put (its move bumped); row 1 moves on to a new state
    moved[1, :2] += 0.25
    np.testing.assert_array_equal(policy.act(np.vstack([here[0], moved[1]]), goal), [1, 0])
    assert policy.stats["bumps"] == 1
    # row 1 comes back where it was, heading the same way: the move it took then led here
    # again, so it gets the next one; row 0 still stands still, two bumps now
    ranked = policy.action_preferences(np.vstack([here[0], here[1]]), goal)
    np.testing.assert_array_equal(ranked, [[-1.0, -1.0, 0.2, 0.1], [-1.0, 0.3, 0.2, 0.1]])
    assert policy.stats["bumps"] == 2 and policy.stats["loops_broken"] >= 1
    # a new episode forgets all of it; without break_loops the controller repeats its move
    policy.begin_episodes(goal[:1], rows=np.array([0]))
    np.testing.assert_array_equal(policy.act(here, goal)[0], 0)
    plain = PlannedPolicy(OracleDistance(), cell_centres(), ONE_CELL,
                          controller=PrefersFirstMove())
    assert [int(plain.act(here, goal)[0]) for _ in range(3)] == [0, 0, 0]


def test_break_loops_starts_a_state_afresh_once_every_move_was_tried() -> None:
    policy = PlannedPolicy(OracleDistance(), cell_centres(),
                           dataclasses.replace(ONE_CELL, break_loops=True),
                           controller=PrefersFirstMove())
    cell = np.hstack([GEOMETRY.cell_to_xy(np.array([[1, 1]])), np.zeros((1, 2))])
    away = cell + np.array([[0.25, 0.0, 0.0, 0.0]])
    goal = GEOMETRY.cell_to_xy(np.array([[3, 1]]))
    moves = []
    for _ in range(5):  # leave and come back each time: no bump, only loops
        moves.append(int(policy.act(cell, goal)[0]))
        policy.act(away, goal)
    assert moves == [0, 1, 2, 3, 0]


class EuclideanDistance(OracleDistance):
    """A 'learned' distance that cuts through walls: the straight line between two points."""

    def distances_between_codes(self, sources: np.ndarray, codes: np.ndarray,
                                paired: bool = False) -> np.ndarray:
        diff = np.asarray(sources)[:, None] - np.asarray(codes)[None]
        d = np.linalg.norm(diff, axis=-1)
        return np.diagonal(d).copy() if paired else d


def spread_over_free_cells(count: int, seed: int = 0) -> SimpleNamespace:
    """A 'data module' of states spread uniformly over UMaze's free cells, 0.1 off the walls."""
    rng = np.random.default_rng(seed)
    cells = GEOMETRY.free_cells()[rng.integers(0, len(GEOMETRY.free_cells()), count)]
    xy = (GEOMETRY.cell_to_xy(cells) + rng.uniform(-0.4, 0.4, (count, 2))).astype(np.float32)
    states = np.hstack([xy, np.zeros_like(xy)])
    t = FlatTransitions.from_episodes([states], [np.zeros((count - 1, 2))],
                                      [np.ones(count - 1)], achieved_goals=[xy])
    return SimpleNamespace(train_transitions=t, goal_dims=np.array([0, 1]),
                           goal_template=np.zeros(4, dtype=np.float32))


def wall_crossings(points: list[np.ndarray]) -> int:
    """How many legs between consecutive points pass more than 0.2 deep into a wall (a leg
    that clips a corner, as the ball does rounding it, is no crossing)."""
    offsets = np.array([[dx, dy] for dx in (-0.2, 0.2) for dy in (-0.2, 0.2)])
    legs = 0
    for a, b in zip(points, points[1:], strict=False):
        along = a + np.linspace(0.0, 1.0, 50)[:, None] * (b - a)
        around = (along[:, None] + offsets[None]).reshape(-1, 2)
        deep = ~GEOMETRY.is_free(GEOMETRY.xy_to_cell(around)).reshape(len(along), -1).any(1)
        legs += int(deep.any())
    return legs


def test_data_support_marks_where_the_data_was() -> None:
    values = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0]])
    support = DataSupport(values, cell=0.1)
    # a cell with data, the next one (the widening), two cells off, and outside the grid
    assert support(np.array([[0.02, 0.01], [0.15, 0.0], [0.35, 0.0], [0.5, 0.5],
                             [5.0, 5.0], [-3.0, 0.0]])).tolist() == [
        True, True, False, False, False, False]
    assert support(np.zeros((2, 3, 2))).shape == (2, 3)
    with pytest.raises(QPRLError, match="1 to 3 dimensions"):
        DataSupport(np.zeros((4, 5)), cell=0.1)
    with pytest.raises(QPRLError, match="data_support"):
        PlannerConfig(data_support=0.0)


def test_data_support_keeps_routes_off_a_distance_that_cuts_through_walls() -> None:
    # UMaze's middle wall is 1 m thick: points 0.1 off it on either side lie 1.2 apart, within
    # reach, so a straight-line distance offers a waypoint across it; the data never was there
    dm = spread_over_free_cells(3000)
    start, goal = GEOMETRY.cell_to_xy(np.array([1, 1])), GEOMETRY.cell_to_xy(np.array([3, 1]))

    def legs(config: PlannerConfig) -> list[np.ndarray]:
        policy = PlannedPolicy(EuclideanDistance(), dm, config)
        here, points = start, [start]
        for _ in range(40):
            target = policy.waypoints(np.array([[*here, 0.0, 0.0]]), goal[None])[0]
            points.append(target.astype(np.float64))
            if np.allclose(target, goal):
                return points
            here = target
        raise AssertionError(f"no arrival: {points}")

    config = PlannerConfig(landmarks=300, reach=1.3, sampling="uniform", update_every=1)
    assert wall_crossings(legs(config)) > 0  # the test can fail: without, it cuts through
    assert wall_crossings(legs(dataclasses.replace(config, data_support=0.1))) == 0


def test_segment_tests_in_the_read_dims_match_the_whole_state() -> None:
    # The graph interpolates segments only in the dims its hazard test and data support read;
    # the reference interpolates whole states (position and velocity) and asks the cost
    # model's own hazard(obs). Velocities differ between the states, so a dim taken from the
    # wrong column would show.
    dm = loop_centres()
    rng = np.random.default_rng(0)
    states = dm.train_transitions.observations.copy()
    states[:, 2:] = rng.normal(0.0, 1.0, size=(len(states), 2)).astype(np.float32)
    dm.train_transitions.observations[:] = states
    config = PlannerConfig(landmarks=len(states), avoid_hazards=True, data_support=0.5)
    graph = PlannedPolicy(LoopDistance(), dm, config, hazards=LOOP_COST).graph

    def whole_state_blocked(points: np.ndarray) -> np.ndarray:
        return LOOP_COST.hazard(points) | ~graph.support(points[..., :2])

    s = graph.states
    expected = hazard_crossings(s, s, whole_state_blocked, config.hazard_checks, config.block)
    assert expected.any() and not expected.all()
    np.testing.assert_array_equal(graph.crossings(s, s), expected)
    rows = rng.integers(len(s), size=20)
    cols = rng.integers(len(s), size=20)
    np.testing.assert_array_equal(graph.crossings(s[rows], s[cols], paired=True),
                                  expected[rows, cols])
