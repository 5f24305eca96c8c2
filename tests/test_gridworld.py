"""The Asymmetric GridWorld family: the env against gymnasium's checker and its own map, the
cost model against hand-computed moves, the potential identity, Dijkstra against a grid
checked by hand, the expert's exact optimality, and a build + relabel through the CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from qprl_offline.cli import main as qprl
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import build_context
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.families.base import CollectionJob
from qprl_offline.families.envs import make_env
from qprl_offline.families.gridworld import FAMILY
from qprl_offline.families.gridworld.costs import (
    GridCostConfig,
    GridTerrainCostModel,
    build_grid_cost,
    unit_cost_model,
)
from qprl_offline.families.gridworld.env import ENV_ID
from qprl_offline.families.gridworld.expert import GridExpert, GridExpertConfig
from qprl_offline.families.gridworld.geometry import GridGeometry
from qprl_offline.families.gridworld.oracle import GridOracle
from qprl_offline.families.gridworld.terrain import CellTerrain
from qprl_offline.families.protocols import default_protocol, load_protocol, protocol_from_dict
from qprl_offline.families.registry import (
    family_for_cost_type,
    family_for_env,
    load_cost_model,
    register_envs,
)

REPO = Path(__file__).resolve().parents[1]
COSTS = REPO / "datasets" / "costs"
RECIPE = REPO / "datasets" / "gridworld.yaml"
PROTOCOL = REPO / "eval" / "gridworld.yaml"
ASYM = load_cost_model(COSTS / "gridworld-asym.yaml")
STEEP = load_cost_model(COSTS / "gridworld-asym-steep.yaml")
SYM = load_cost_model(COSTS / "gridworld-sym.yaml")
GRID = GridGeometry.from_map("asym20")
UP, DOWN, LEFT, RIGHT = range(4)


def _pos(*cells: tuple[int, int]) -> np.ndarray:
    return np.asarray(cells, dtype=np.float64)


# ---------------------------------------------------------------------- the env


@pytest.mark.integration
def test_the_env_passes_gymnasiums_checker_and_moves_as_its_map_says() -> None:
    register_envs()
    env = gym.make(ENV_ID, render_mode="ansi")
    check_env(env.unwrapped)
    assert family_for_env(ENV_ID) is FAMILY and family_for_cost_type("grid_terrain") is FAMILY
    assert env.action_space == gym.spaces.Discrete(4)
    for key in ("observation", "achieved_goal", "desired_goal"):
        space = env.observation_space[key]
        assert space.shape == (2,) and space.dtype == np.float32
    # Every action from every free cell lands where the map's successor table says.
    n = len(GRID.cells)
    for i, cell in enumerate(GRID.cells):
        for action in range(4):
            far = GRID.cells[(i + n // 2) % n]
            env.reset(options={"reset_cell": cell, "goal_cell": far})
            obs, _, _, _, _ = env.step(action)
            assert obs["observation"].tolist() == GRID.cells[GRID.successors[i, action]].tolist()
    # By hand: the start corner bumps into the edge below and to the left and climbs up.
    assert GRID.step((19, 0), DOWN) == (19, 0) and GRID.step((19, 0), LEFT) == (19, 0)
    assert GRID.step((19, 0), UP) == (18, 0) and GRID.step((1, 0), RIGHT) == (1, 0)  # a wall
    # Reaching the goal terminates with the env's reward 1, and the goal is the desired goal.
    obs, info = env.reset(options={"reset_cell": [19, 0], "goal_cell": [18, 0]})
    assert obs["desired_goal"].tolist() == [18.0, 0.0] and info == {"success": False}
    obs, reward, terminated, truncated, info = env.step(UP)
    assert (reward, terminated, truncated, info) == (1.0, True, False, {"success": True})
    assert obs["achieved_goal"].tolist() == obs["observation"].tolist() == [18.0, 0.0]
    assert "G" not in env.render() and "A" in env.render()
    # Under CostWrapper the live env charges the cost model's hand-computed costs (below).
    wrapped = make_env(ENV_ID, cost_model=ASYM)
    wrapped.reset(options={"reset_cell": [7, 3], "goal_cell": [0, 19]})
    charged = [wrapped.step(a)[4]["cost"] for a in (RIGHT, LEFT, UP, DOWN, LEFT)]
    assert charged == [6.0, 1.0, 2.0, 0.5, 0.125]  # into the hazard [7, 4], out, up, down, bump
    # Random resets: free, distinct cells, the same ones for the same seed.
    starts = [env.reset(seed=s)[0] for s in (3, 3, 4)]
    assert starts[0]["observation"].tolist() == starts[1]["observation"].tolist()
    for obs in starts:
        assert obs["observation"].tolist() != obs["desired_goal"].tolist()
        assert GRID.is_free(obs["observation"].astype(int)) and GRID.is_free(
            obs["desired_goal"].astype(int))


@pytest.mark.integration
def test_the_env_refuses_bad_cells_actions_and_options() -> None:
    register_envs()
    env = gym.make(ENV_ID)
    with pytest.raises(QPRLError, match=r"reset_cell \[1, 1\] is a wall"):
        env.reset(options={"reset_cell": [1, 1]})
    with pytest.raises(QPRLError, match=r"goal_cell \[20, 0\] is off the grid"):
        env.reset(options={"goal_cell": [20, 0]})
    with pytest.raises(QPRLError, match="the same cell"):
        env.reset(options={"reset_cell": [0, 0], "goal_cell": [0, 0]})
    with pytest.raises(QPRLError, match=r"\['goal'\] are unknown"):
        env.reset(options={"goal": [0, 0]})
    env.reset(seed=0)
    with pytest.raises(QPRLError, match="one action index in 0..3"):
        env.step(4)
    with pytest.raises(QPRLError, match="one action index in 0..3"):
        env.step(0.5)
    with pytest.raises(QPRLError, match="splits into 2 unconnected areas"):
        GridGeometry.from_map([".#.", "##.", "..."])
    with pytest.raises(QPRLError, match="only '.' .free. and '#'"):
        GridGeometry.from_map(["..S", "..."])


# ---------------------------------------------------------------------- the cost model


def test_costs_of_hand_computed_moves() -> None:
    # (16, 5) -> (16, 6) along a row; (9, 3) <-> (8, 3) up and down the left-hand climb;
    # (19, 0) bumps into the edge; (7, 3) -> (7, 4) steps sideways into the hazard [7, 4] and
    # back out; (6, 4) -> (7, 4) steps down into it.
    p = _pos((16, 5), (9, 3), (8, 3), (19, 0), (7, 3), (7, 4), (6, 4))
    q = _pos((16, 6), (8, 3), (9, 3), (19, 0), (7, 4), (7, 3), (7, 4))
    actions = np.array([RIGHT, UP, DOWN, LEFT, RIGHT, LEFT, DOWN])
    expected = {
        "gridworld-asym": [1.0, 2.0, 0.5, 0.125, 1.0 + 5.0, 1.0, 0.5 + 5.0],
        "gridworld-asym-steep": [1.0, 5.0, 1.0, 0.125, 1.0 + 5.0, 1.0, 1.0 + 5.0],
        "gridworld-sym": [1.0, 1.25, 1.25, 0.125, 1.0 + 2.5, 1.0 + 2.5, 1.25 + 2.5],
    }
    for model in (ASYM, STEEP, SYM):
        assert model.cost(p, actions, q).tolist() == expected[model.config.name]
    info = ASYM.step_info(p, actions, q)
    assert info["hazard_entry"].tolist() == [False] * 4 + [True, False, True]
    assert info["hazard"].tolist() == [False] * 4 + [True, False, True]
    assert info["elevation"].tolist() == [3.0, 11.0, 10.0, 0.0, 12.0, 12.0, 12.0]  # 19 - row
    assert ASYM.potential_at(_pos((7, 4), (7, 3))).tolist() == [0.75 * 12 + 2.5, 0.75 * 12]
    # Configs are checked: a hazard on a wall, a zero floor, a key of another family.
    base = {"type": "grid_terrain"}
    with pytest.raises(QPRLError, match=r"Hazard cell \[1, 1\] is not a free cell"):
        build_grid_cost({**base, "hazard_cells": [[1, 1]]})
    with pytest.raises(QPRLError, match="min_rate must be > 0"):
        build_grid_cost({**base, "min_rate": 0.0})
    with pytest.raises(QPRLError, match="Unknown key 'maze_map'"):
        build_grid_cost({**base, "maze_map": "umaze"})
    assert build_grid_cost(ASYM.describe()) == ASYM  # describe() rebuilds the model


def _closed_walks(rng: np.random.Generator, count: int, length: int) -> list[list[int]]:
    """Random walks over cell indices, each closed by the unit-cost route back to its start."""
    back = GridOracle(GRID, unit_cost_model(GRID))
    walks = []
    for _ in range(count):
        cells = [int(rng.integers(len(GRID.cells)))]
        for a in rng.integers(4, size=length):
            cells.append(int(GRID.successors[cells[-1], a]))
        home = back.route(tuple(GRID.cells[cells[-1]]), tuple(GRID.cells[cells[0]]))
        walks.append(cells + [int(GRID.index[c]) for c in home[1:]])
    return walks


def test_asymmetric_is_symmetric_plus_potential_on_every_move_and_every_closed_path() -> None:
    cells = GRID.cells.astype(np.float64)
    here = np.repeat(cells, 4, axis=0)
    there = cells[GRID.successors.reshape(-1)]
    gap = ASYM.cost(here, None, there) - SYM.cost(here, None, there)
    assert np.array_equal(gap, ASYM.potential_at(there) - ASYM.potential_at(here))
    assert not SYM.potential_at(cells).any()
    # So every closed path costs exactly the same under both (bumps and hazards included)...
    for walk in _closed_walks(np.random.default_rng(0), count=50, length=60):
        p, q = cells[walk[:-1]], cells[walk[1:]]
        assert walk[0] == walk[-1]
        assert ASYM.cost(p, None, q).sum() == SYM.cost(p, None, q).sum()
    # ... and the optimal costs differ by the potential alone, with the same optimal policy.
    asym, sym = GridOracle(GRID, ASYM), GridOracle(GRID, SYM)
    u = ASYM.potential_at(cells)
    assert np.allclose(asym.costs, sym.costs + u[None, :] - u[:, None], rtol=0, atol=1e-9)
    assert np.array_equal(asym.greedy_actions, sym.greedy_actions)
    assert (asym.costs != asym.costs.T).any()  # and yet C* itself is asymmetric


def test_the_clip_breaks_the_identity_on_a_descent_steeper_than_the_floor_allows() -> None:
    # Heights 0, 3, 3 along one row: the 3-unit drop (0, 1) -> (0, 0) would cost
    # 1 - 0.5 * 3 = -0.5, so the floor min_rate = 0.1 binds; the flat step does not.
    terrain = CellTerrain(((0.0, 3.0, 3.0),))
    asym = GridTerrainCostModel(GridCostConfig(grid_map=("...",), terrain=terrain))
    sym = GridTerrainCostModel(dataclasses.replace(asym.config, symmetric=True))
    top, bottom, flat = _pos((0, 1)), _pos((0, 0)), _pos((0, 2))
    assert asym.segment_cost(top, bottom).item() == 0.1  # the floor, not -0.5
    assert sym.segment_cost(top, bottom).item() == 1.75  # 1 + 0.25 * 3
    identity = (sym.segment_cost(top, bottom) + asym.potential_at(bottom)
                - asym.potential_at(top))
    assert identity.item() == -0.5  # what the identity says the asymmetric step costs
    assert asym.segment_cost(top, flat).item() == sym.segment_cost(top, flat).item() == 1.0
    # The round trip over the drop costs more under the asymmetric model: 4 + 0.1 vs 3.5.
    trip = asym.segment_cost(bottom, top) + asym.segment_cost(top, bottom)
    assert trip.item() == pytest.approx(4.1)
    assert (sym.segment_cost(bottom, top) + sym.segment_cost(top, bottom)).item() == 3.5


# ---------------------------------------------------------------------- the oracle


def test_dijkstra_matches_a_grid_checked_by_hand() -> None:
    # ...      h = 2    (0, 1) is a hazard (penalty 6)
    # .#.      h = 1
    # ...      h = 0    moves: 1 along a row, 2 up, 0.5 down
    model = build_grid_cost({"type": "grid_terrain", "grid_map": ["...", ".#.", "..."],
                             "hazard_cells": [[0, 1]], "hazard_penalty": 6.0})
    oracle = GridOracle(model.geometry, model)

    def c_star(start: tuple[int, int], goal: tuple[int, int], radius: float = 0.5) -> float:
        return oracle.optimal_cost(np.array(start), np.array(goal), radius=radius)

    assert c_star((2, 0), (0, 2)) == 6.0      # right 2 (1 + 1), up 2 (2 + 2)
    assert c_star((0, 2), (2, 0)) == 3.0      # down 2 (0.5 + 0.5), left 2
    assert c_star((0, 0), (0, 2)) == 7.0      # round the bottom (1 + 2 + 4), not 7 + 1 over
    assert c_star((1, 0), (1, 2)) == 4.5      # down 0.5, right 2, up 2 (over the top: 10.5)
    assert c_star((2, 0), (2, 2)) == c_star((2, 2), (2, 0)) == 2.0
    assert c_star((2, 0), (0, 2), radius=1.0) == 4.0  # [1, 2] is within one cell of the goal
    assert c_star((2, 0), (2, 0)) == 0.0
    assert oracle.route((2, 0), (0, 2)) == [(2, 0), (2, 1), (2, 2), (1, 2), (0, 2)]
    with pytest.raises(QPRLError, match=r"outside the free cells"):
        c_star((1, 1), (0, 0))


def test_the_shipped_protocol_states_the_oracles_numbers_and_avoids_the_hazards() -> None:
    protocol = load_protocol(PROTOCOL)
    assert protocol.success_threshold == 0.5 and protocol.options == {"grid_map": "asym20"}
    oracles = {m.config.name: GridOracle(GRID, m) for m in (ASYM, STEEP, SYM)}
    moves = GridOracle(GRID, unit_cost_model(GRID))
    stated = {  # name: (moves, C* asym, reverse, steep, symmetric), as eval/gridworld.yaml says
        "climb-corner": (68, 87.0, 58.5, 144.0, 72.75),
        "descend-corner": (68, 58.5, 87.0, 68.0, 72.75),
        "climb-other-corner": (66, 85.0, 56.5, 142.0, 70.75),
        "descend-other-corner": (66, 56.5, 85.0, 66.0, 70.75),
        "traverse-band": (23, 24.0, 24.0, 31.0, 24.0),
        "summit-climb": (23, 27.0, 21.0, 39.0, 24.0),
    }
    assert [t.name for t in protocol.tasks] == list(stated)
    hazards = set(ASYM.config.hazard_cells)
    for task in protocol.tasks:
        s, g = np.array([task.start]), np.array([task.goal])
        got = (moves.paired(s, g)[0], oracles["gridworld-asym"].paired(s, g)[0],
               oracles["gridworld-asym"].paired(g, s)[0],
               oracles["gridworld-asym-steep"].paired(s, g)[0],
               oracles["gridworld-sym"].paired(s, g)[0])
        assert got == stated[task.name], task.name
        for oracle in oracles.values():  # no cheapest route, either way, enters a hazard
            for a, b in ((task.start, task.goal), (task.goal, task.start)):
                assert not hazards & set(oracle.route(a, b)), (task.name, oracle.cost_model)
    tasks = FAMILY.random_tasks(protocol, 30)
    assert tasks == FAMILY.random_tasks(protocol, 30)  # reproducible
    assert all(GRID.is_free(t.start) and GRID.is_free(t.goal) and t.start != t.goal
               for t in tasks)
    assert default_protocol(ENV_ID, FAMILY.env_kwargs(FAMILY.recipe_type("qprl/x-v0"))) == (
        protocol)
    custom = default_protocol(ENV_ID, {"grid_map": ["....", ".##.", "...."]})
    assert custom.random_goals == 20 and not custom.tasks
    with pytest.raises(QPRLError, match=r"task 'bad' start cell \[1, 1\] is a wall"):
        protocol_from_dict({"name": "x", "family": "gridworld", "env_id": ENV_ID,
                            "tasks": [{"name": "bad", "start": [1, 1], "goal": [0, 0]}]})
    with pytest.raises(QPRLError, match="is not a GridWorld one"):
        FAMILY.scenario(protocol, load_cost_model(COSTS / "umaze-asym.yaml"), ENV_ID, None)


# ---------------------------------------------------------------------- the expert


@pytest.mark.parametrize("model", [ASYM, STEEP, SYM, unit_cost_model(GRID)],
                         ids=lambda m: m.config.name)
def test_the_noise_free_expert_reaches_every_goal_from_every_cell_at_exactly_c_star(
        model: GridTerrainCostModel) -> None:
    """Every (start, goal) pair of free cells at once, stepped through the map's moves."""
    oracle = GridOracle(GRID, model)
    expert = GridExpert(oracle, GridExpertConfig(epsilon=0.25)).noise_free()
    n = len(GRID.cells)
    start, goal = (a.reshape(-1) for a in np.meshgrid(np.arange(n), np.arange(n),
                                                      indexing="ij"))
    keep = start != goal
    start, goal = start[keep], goal[keep]
    here, cost = start.copy(), np.zeros(len(start))
    active = np.ones(len(start), dtype=bool)
    for _ in range(2 * n):
        if not active.any():
            break
        rows = np.flatnonzero(active)
        action = expert.act(GRID.cells[here[rows]].astype(np.float32),
                            GRID.cells[goal[rows]].astype(np.float32))
        there = GRID.successors[here[rows], action]
        cost[rows] += model.cost(GRID.cells[here[rows]], action, GRID.cells[there])
        here[rows] = there
        active[rows] = there != goal[rows]
    assert not active.any()  # 100% success
    assert np.array_equal(cost / oracle.costs[start, goal], np.ones(len(start)))  # exactly 1


@pytest.mark.integration
def test_the_scenarios_expert_in_the_evaluator_scores_cost_over_c_star_of_exactly_one() -> None:
    """The shared evaluator's episodes (vector envs, the scenario's reset options and C*,
    index actions) for the fixed tasks and 20 random ones, under two cost models."""
    protocol = load_protocol(PROTOCOL).with_overrides(episodes_per_task=2, random_goals=20)
    for model in (ASYM, STEEP):
        context = build_context(protocol, model)
        expert = context.scenario.expert()
        result = evaluate(expert, context, expert=expert, diagnostics=False, num_envs=4)
        assert len(result.episodes) == 2 * len(protocol.tasks) + 20
        for e in result.episodes:
            assert e.success and e.cost / e.optimal_cost == 1.0, (model, e.task)
            assert e.hazard_entries == 0 or e.mode == "random"  # task routes avoid hazards
        reference = result.reference
        assert reference.expert_success["tasks"] == 1.0 > reference.random_success["tasks"]


# ---------------------------------------------------------------------- datasets


@pytest.mark.integration
def test_collection_depends_on_the_seed_alone() -> None:
    register_envs()
    recipe = FAMILY.recipe_type("qprl/x-v0")

    def collect(seed: int) -> list:
        job = CollectionJob(ENV_ID, FAMILY.env_kwargs(recipe), GridExpertConfig(), 600, 300,
                            np.random.SeedSequence(seed), 0)
        return FAMILY.worker()(job, lambda n: None)

    first, again, other = collect(0), collect(0), collect(1)
    assert sum(len(ep) for ep in first) == 600
    assert [ep.actions.tolist() for ep in first] == [ep.actions.tolist() for ep in again]
    assert [ep.actions.tolist() for ep in first] != [ep.actions.tolist() for ep in other]
    assert first[0].seed is not None and all(ep.seed is None for ep in first[1:])
    env = gym.make(ENV_ID)  # the first segment replays from its stored reset seed
    obs, _ = env.reset(seed=first[0].seed)
    assert obs["observation"].tolist() == first[0].observations["observation"][0].tolist()
    assert obs["desired_goal"].tolist() == first[0].observations["desired_goal"][0].tolist()


@pytest.mark.integration
def test_build_and_relabel_through_the_cli_make_minari_datasets_with_discrete_actions(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code = qprl(["dataset", "build", str(RECIPE), "--steps", "2000", "--workers", "1",
                 "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 0, err
    for name in ("qprl/gridworld-asym-v0", "qprl/gridworld-asym-steep-v0",
                 "qprl/gridworld-sym-v0"):
        assert f"relabelled -> {name}" in out
    raw = minari.load_dataset("qprl/gridworld-v0")
    assert raw.total_steps == 2000 and raw.action_space == gym.spaces.Discrete(4)
    episodes = list(raw.iterate_episodes())
    for ep, following in zip(episodes, [*episodes[1:], None], strict=True):
        obs, actions = ep.observations, np.asarray(ep.actions)
        assert actions.dtype.kind == "i" and set(actions.tolist()) <= {0, 1, 2, 3}
        assert obs["observation"].dtype == np.float32
        # The data moves as the map does, one goal per episode, ending at it when terminated.
        ids = GRID.cell_ids(obs["observation"])
        assert np.array_equal(GRID.successors[ids[:-1], actions], ids[1:])
        assert (obs["desired_goal"] == obs["desired_goal"][0]).all()
        assert np.array_equal(obs["achieved_goal"], obs["observation"])
        if ep.terminations[-1]:
            assert obs["observation"][-1].tolist() == obs["desired_goal"][-1].tolist()
        if following is not None:  # the next goal segment starts where this one stopped
            nxt = following.observations["observation"][0]
            assert nxt.tolist() == obs["observation"][-1].tolist()
    assert sum(bool(ep.terminations[-1]) for ep in episodes) >= len(episodes) - 1
    # The relabelled rewards are -cost under each model, and the asymmetric and symmetric
    # labels of one episode differ by the potential of its two ends alone.
    asym = list(minari.load_dataset("qprl/gridworld-asym-v0").iterate_episodes())
    sym = list(minari.load_dataset("qprl/gridworld-sym-v0").iterate_episodes())
    for ep, a, s in zip(episodes, asym, sym, strict=True):
        o = ep.observations["observation"]
        assert np.array_equal(a.rewards, -ASYM.cost(o[:-1], ep.actions, o[1:]).astype(np.float32))
        assert np.array_equal(a.infos["cost"][1:], -a.rewards)
        ends = ASYM.potential_at(o[[0, -1]])
        assert a.infos["cost"].sum() - s.infos["cost"].sum() == pytest.approx(
            ends[1] - ends[0], abs=1e-4)
    assert sum(int(a.infos["hazard_entry"].sum()) for a in asym) > 0  # noise finds hazards
    # relabel through the CLI, and the refusal of a cost model for another map.
    assert qprl(["dataset", "relabel", "qprl/gridworld-v0", "--cost",
                 str(COSTS / "gridworld-asym-steep.yaml"), "--out", "qprl/gw-steep-v0"]) == 0
    steep = minari.load_dataset("qprl/gw-steep-v0")
    assert steep.action_space == gym.spaces.Discrete(4)
    first = next(steep.iterate_episodes())
    o = first.observations["observation"]
    assert np.array_equal(first.rewards, -STEEP.cost(o[:-1], first.actions, o[1:]))
    other = tmp_path / "other.yaml"
    other.write_text("type: grid_terrain\ngrid_map: ['...', '.#.', '...']\n")
    capsys.readouterr()
    assert qprl(["dataset", "relabel", "qprl/gridworld-v0", "--cost", str(other),
                 "--out", "qprl/gw-other-v0"]) == 2
    assert "differs from the map" in capsys.readouterr().err
    assert qprl(["dataset", "relabel", "qprl/gridworld-v0", "--cost",
                 str(COSTS / "umaze-asym.yaml"), "--out", "qprl/gw-maze-v0"]) == 2
    said = " ".join(capsys.readouterr().err.split())
    assert "pointmaze cost model (type 'terrain'), but 'qprl/gridworld-v0' holds gridworld" in said

