"""Online evaluation in real MuJoCo: the metrics can pass and fail, checkpoints round-trip."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import lightning as L
import numpy as np
import pytest
import torch
from helpers_data import COSTS, build_tiny_pointmaze
from lightning.pytorch.loggers import CSVLogger

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.callback import PeriodicEvalCallback
from qprl_offline.evaluation.context import build_context, load_checkpoint
from qprl_offline.evaluation.evaluator import evaluate, reference_from_records
from qprl_offline.evaluation.policies import RandomPolicy
from qprl_offline.evaluation.results import summarize_episodes
from qprl_offline.evaluation.vector_envs import ASYNC_MIN_STEP_S, choose_mode, seconds_per_step
from qprl_offline.families.envs import make_env
from qprl_offline.families.pointmaze.diagnostics import model_diagnostics
from qprl_offline.families.pointmaze.expert import PointMazeExpert
from qprl_offline.families.pointmaze.scenario import maze_geometry
from qprl_offline.families.protocols import load_protocol, protocol_from_dict
from qprl_offline.families.registry import load_cost_model
from qprl_offline.learners.base import make_spec
from qprl_offline.learners.qprl import QPRL
from qprl_offline.metrics import aggregate, bootstrap_ci, mean_std, spearman

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

UMAZE_COST = load_cost_model(COSTS / "umaze-asym.yaml")
TINY_NET = {
    "latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
    "potential_hidden": [32], "head_hidden": [32], "actor_hidden": [32],
}


@pytest.fixture(scope="module")
def umaze():
    proto = load_protocol("pointmaze-umaze").with_overrides(episodes_per_task=2, random_goals=0)
    return build_context(proto, UMAZE_COST)


def test_expert_scores_high_random_scores_low_and_costs_match_offline(umaze) -> None:
    proto = umaze.protocol
    expert = PointMazeExpert(maze_geometry(proto)).noise_free()
    good = evaluate(expert, umaze, num_envs=4, diagnostics=False)
    bad = evaluate(RandomPolicy(2, seed=0), umaze, num_envs=4, diagnostics=False)
    assert len(good.episodes) == len(bad.episodes) == 10
    assert good.overall()["success_rate"] >= 0.8
    assert bad.overall()["success_rate"] <= 0.3
    # The expert follows cell centres, not the cheapest path: efficiency >= 1 (C* is a lower
    # bound up to the grid's discretisation), but not absurdly far from it.
    eff = good.overall()["cost_efficiency"]
    assert 0.97 <= eff < 2.0
    # Fixed seeds: each task's episodes start from different noisy positions, reproducibly.
    starts = [e.start_xy for e in good.episodes if e.task == "task1-down"]
    assert starts[0] != starts[1]
    assert starts == [e.start_xy for e in bad.episodes if e.task == "task1-down"]
    # Online costs (CostWrapper) equal the cost model applied offline to the trajectory.
    for e in good.episodes[:3]:
        tr = e.trajectory.astype(np.float64)
        offline = UMAZE_COST.segment_cost(tr[:-1], tr[1:]).sum()
        assert e.cost == pytest.approx(offline, rel=1e-4)
        assert len(tr) == e.length + 1
    # D4RL normalisation in the same protocol: expert 100, random 0.
    ref = reference_from_records(bad.episodes, good.episodes, proto)
    assert summarize_episodes(good.episodes, ref.pair("tasks"))["normalized_return"] == \
        pytest.approx(100.0)
    assert summarize_episodes(bad.episodes, ref.pair("tasks"))["normalized_return"] == \
        pytest.approx(0.0, abs=1e-9)


def test_results_do_not_depend_on_the_number_or_kind_of_envs(umaze) -> None:
    expert = PointMazeExpert(maze_geometry(umaze.protocol)).noise_free()
    runs = [
        evaluate(expert, umaze, episodes=1, num_envs=n, vector_mode=mode, diagnostics=False)
        for n, mode in ((1, "sync"), (3, "sync"), (2, "async"))  # 3 for 5 episodes: parking
    ]
    keys = [[(e.task, e.start_xy, e.goal_xy, e.length, round(e.cost, 9)) for e in r.episodes]
            for r in runs]
    assert keys[0] == keys[1] == keys[2]
    assert runs[2].timing["num_envs"] == 2 and runs[1].timing["num_envs"] == 3


class CountedSteps:
    """The expert, counting the rows it acted on in ``stats`` (as a planner or a shield
    counts its work), around an inner policy that counts its calls the same way."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.stats = {"rows": 0, "calls": 0.0}

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        self.stats["rows"] += len(observation)
        self.stats["calls"] += 1.0
        return self.inner.act(observation, desired_goal)


class FailsAfter:
    def __init__(self, inner: Any, calls: int) -> None:
        self.inner, self.calls = inner, calls

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        self.calls -= 1
        if self.calls < 0:
            raise RuntimeError("the policy broke")
        return self.inner.act(observation, desired_goal)


def test_episodes_split_over_worker_processes_give_the_same_records_and_counts(umaze) -> None:
    expert = PointMazeExpert(maze_geometry(umaze.protocol)).noise_free()

    def run(workers: int) -> tuple[Any, CountedSteps]:
        policy = CountedSteps(CountedSteps(expert))
        result = evaluate(policy, umaze, episodes=2, num_envs=2, diagnostics=False,
                          expert=expert, workers=workers)
        return result, policy

    (alone, counted_alone), (split, counted_split) = run(1), run(2)
    keys = [[(e.task, e.episode, e.start_xy, e.goal_xy, e.length, round(e.cost, 9),
              round(e.optimal_cost, 9), e.trajectory.tobytes()) for e in r.episodes]
            for r in (alone, split)]
    assert len(keys[0]) == 10 and keys[0] == keys[1]
    assert split.timing["workers"] == 2 and alone.timing["workers"] == 1
    # the parent's counters gained what the forked copies counted, inner ones too
    rows = sum(e.length for e in alone.episodes)
    assert counted_alone.stats["rows"] == counted_split.stats["rows"] == rows
    assert counted_split.inner.stats["rows"] == rows
    assert counted_split.stats["calls"] > counted_alone.stats["calls"]  # two half batches
    # the expert's reference ran in the workers too: the normalised return is the same
    assert split.reference.expert == alone.reference.expert
    # a worker's failure names the worker and the error, and stops the evaluation
    with pytest.raises(QPRLError, match="worker .* failed: RuntimeError: the policy broke"):
        evaluate(FailsAfter(expert, 5), umaze, episodes=2, diagnostics=False, workers=2)
    with pytest.raises(QPRLError, match="async envs"):
        evaluate(expert, umaze, episodes=1, diagnostics=False, workers=2, vector_mode="async")


def test_a_planner_in_worker_processes_plans_the_same_routes_and_counts_its_work(umaze
                                                                                  ) -> None:
    from test_planner import ONE_CELL, OracleDistance, cell_centres

    from qprl_offline.evaluation.planner import PlannedPolicy

    expert = PointMazeExpert(maze_geometry(umaze.protocol)).noise_free()
    runs = {}
    for workers in (1, 2):
        planned = PlannedPolicy(OracleDistance(), cell_centres(), ONE_CELL, controller=expert)
        result = evaluate(planned, umaze, episodes=2, num_envs=2, diagnostics=False,
                          workers=workers)
        runs[workers] = ([(e.task, e.length, round(e.cost, 9)) for e in result.episodes],
                         planned.summary())
    (alone, plans_alone), (split, plans_split) = runs[1], runs[2]
    assert alone == split and all(length > 0 for _, length, _ in alone)
    # the parent's planner acted on nothing: its counts are its copies'; they include the
    # rows of parked sub-envs, of which another split has a few others
    assert plans_alone["waypoint_switches"] > 0
    assert plans_split["waypoint_switches"] == pytest.approx(plans_alone["waypoint_switches"],
                                                             rel=0.1)
    # each worker plans the goals of its own episodes once
    assert plans_alone["plans"] <= plans_split["plans"] <= 2 * plans_alone["plans"]


def test_the_planners_routes_are_priced_by_the_oracle_against_c_star() -> None:
    import dataclasses

    from test_planner import FLAT, ONE_CELL, OracleDistance, cell_centres

    from qprl_offline.evaluation.planner import PlannedPolicy

    protocol = load_protocol("pointmaze-umaze").with_overrides(diagnostic_pairs=0)
    flat = build_context(protocol, FLAT)  # the planner's own costs: only the spacing costs
    ratios = {}
    for reach in (1.2, 2.5):
        planned = PlannedPolicy(OracleDistance(), cell_centres(),
                                dataclasses.replace(ONE_CELL, reach=reach))
        diag = flat.scenario.diagnostics(planned, 4)
        assert diag["route_arrivals"] == 1.0  # every task's route hands out its goal
        assert 1.0 - 1e-9 <= diag["route_cost_ratio"] <= diag["route_cost_ratio_max"]
        ratios[reach] = diag["route_cost_ratio"]
    # waypoints far apart leave the straight legs to the optimum; one per cell centre turns
    # every corner through the centre of the corner cell
    assert ratios[2.5] <= 1.05 < 1.1 < ratios[1.2]
    assert "route_arrivals" not in flat.scenario.diagnostics(planned.controller, 4)
    flat.close()


class RememberedGoals:
    """The expert, steering each row to the goal its episode began with: state kept per row
    of the batch, as a planner keeps its routes, so a row that stood for another sub-env
    would steer it elsewhere."""

    def __init__(self, expert: PointMazeExpert) -> None:
        self.expert = expert
        self.goals: dict[int, np.ndarray] = {}
        self.batch_sizes: set[int] = set()

    def begin_episodes(self, desired_goals: np.ndarray, rows: np.ndarray) -> None:
        self.goals.update({int(r): g.copy() for r, g in zip(rows, desired_goals, strict=True)})

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        self.batch_sizes.add(len(observation))
        return self.expert.act(observation, np.stack([self.goals[i]
                                                      for i in range(len(observation))]))


def test_a_policy_with_state_per_row_sees_each_sub_env_as_the_same_row(umaze) -> None:
    expert = PointMazeExpert(maze_geometry(umaze.protocol)).noise_free()

    def episodes(policy, n: int) -> list[tuple]:
        run = evaluate(policy, umaze, episodes=1, num_envs=n, diagnostics=False)
        return [(e.task, e.goal_xy, e.success, e.length, round(e.cost, 9)) for e in run.episodes]

    alone = episodes(expert, 1)
    # 5 episodes on 3 sub-envs: the last ones run beside parked sub-envs, where handing the
    # policy the active rows alone would renumber them.
    stateful = RememberedGoals(expert)
    assert episodes(stateful, 3) == alone
    assert stateful.batch_sizes == {3}
    assert episodes(RememberedGoals(expert), 1) == alone


class SlowSteps(gym.Wrapper):
    """An env whose steps take 2 ms longer, like a heavier simulation."""

    def step(self, action):
        time.sleep(0.002)
        return self.env.step(action)


def test_auto_vector_mode_takes_processes_only_for_slow_steps(umaze) -> None:
    fast = make_env(umaze.env_id, umaze.eval_env_kwargs())
    slow = SlowSteps(make_env(umaze.env_id, umaze.eval_env_kwargs()))
    assert seconds_per_step(slow) > ASYNC_MIN_STEP_S > seconds_per_step(fast)
    assert choose_mode("auto", fast, 8) == "sync"
    assert choose_mode("auto", slow, 8) == "async"
    assert choose_mode("auto", slow, 1) == "sync"  # one env: nothing to overlap
    assert choose_mode("sync", slow, 8) == "sync" and choose_mode("async", fast, 8) == "async"
    fast.close()
    slow.close()
    expert = PointMazeExpert(maze_geometry(umaze.protocol)).noise_free()
    run = evaluate(expert, umaze, episodes=1, num_envs=2, vector_mode="auto", diagnostics=False)
    assert run.timing["processes"] == 1  # a PointMaze step is far too cheap for processes


class Probe:
    """The expert, plus a potential and a distance: the true ones, or their negation."""

    def __init__(self, proto, oracle, sign: float = 1.0) -> None:
        self.expert = PointMazeExpert(maze_geometry(proto)).noise_free()
        self.oracle, self.sign = oracle, sign

    def act(self, observation, desired_goal):
        return self.expert.act(observation, desired_goal)

    def potential(self, observation):
        return self.sign * UMAZE_COST.elevation_at(observation[:, :2])

    def distance(self, observation, desired_goal):
        return self.sign * self.oracle.paired(observation[:, :2], desired_goal)


def test_diagnostics_rank_correlations_pass_and_fail(umaze) -> None:
    proto, oracle = umaze.protocol, umaze.scenario.oracle
    good = model_diagnostics(Probe(proto, oracle), oracle, UMAZE_COST, obs_dim=4, pairs=64)
    bad = model_diagnostics(Probe(proto, oracle, -1.0), oracle, UMAZE_COST, obs_dim=4, pairs=64)
    assert good["distance_spearman"] > 0.99 and good["elevation_spearman"] > 0.99
    assert bad["distance_spearman"] < -0.99 and bad["elevation_spearman"] < -0.99
    assert good["potential_spearman"] > 0.8  # the potential also carries the hazard term


def test_lyapunov_breaks_follow_the_terrain(umaze) -> None:
    proto, oracle = umaze.protocol, umaze.scenario.oracle
    res = evaluate(Probe(proto, oracle), umaze, episodes=1, num_envs=1, diagnostics=False)
    rates = {k: v["lyapunov_break_rate"] for k, v in res.by_task().items()}
    # Phi = elevation: climbing breaks Phi(s') <= Phi(s) on most steps, descending rarely.
    assert rates["task3-climb"] > 0.5 > rates["task4-descend"]
    assert all(e.lyapunov_checks == e.length for e in res.episodes)


def test_checkpoint_roundtrip_callback_and_dimension_mismatch(tmp_path: Path) -> None:
    torch.manual_seed(0)
    _, asym_id = build_tiny_pointmaze(steps=2000)
    dm = GoalDataModule(asym_id, batch_size=32)
    model = QPRL.from_datamodule(dm, network=TINY_NET)
    short = load_protocol("pointmaze-umaze").with_overrides(
        episodes_per_task=1, random_goals=0, max_episode_steps=20
    )
    cb = PeriodicEvalCallback(every_n_steps=2, protocol=short, episodes=1, num_envs=1)
    trainer = L.Trainer(
        max_steps=4, logger=CSVLogger(tmp_path / "logs"), callbacks=[cb],
        enable_progress_bar=False, enable_checkpointing=False, enable_model_summary=False,
        limit_val_batches=0,
    )
    trainer.fit(model, dm)
    assert [s for s, _ in cb.history] == [2, 4]
    assert set(cb.history[-1][1]) >= {"eval/success", "eval/hazard_entries", "eval/cost"}
    rows = list(csv.DictReader(open(next((tmp_path / "logs").rglob("metrics.csv")))))
    assert any(r.get("eval/success") not in (None, "") for r in rows)
    ckpt = tmp_path / "model.ckpt"
    trainer.save_checkpoint(ckpt)

    loaded = load_checkpoint(ckpt)
    assert loaded.dataset_id == asym_id and loaded.env_id == "PointMaze_UMaze-v3"
    assert loaded.cost_model == UMAZE_COST  # carried by the checkpoint's data spec
    # A checkpoint written before specs carried the cost model takes it from its dataset.
    payload = torch.load(ckpt, map_location="cpu", weights_only=True)
    del payload["hyper_parameters"]["spec"]["cost_model"]
    torch.save(payload, tmp_path / "old.ckpt")
    assert load_checkpoint(tmp_path / "old.ckpt").cost_model == UMAZE_COST
    res = evaluate(loaded.model, short, loaded.cost_model, env_id=loaded.env_id,
                   env_kwargs=loaded.env_kwargs, num_envs=1, checkpoint=str(ckpt))
    assert len(res.episodes) == 5 and all(e.length <= 20 for e in res.episodes)
    assert math.isfinite(res.diagnostics["distance_spearman"])
    assert math.isfinite(res.diagnostics["potential_spearman"])
    obs = np.zeros((3, 4))
    np.testing.assert_allclose(loaded.model.act(obs, obs[:, :2]), model.act(obs, obs[:, :2]),
                               atol=1e-6)

    wrong = QPRL(spec=make_spec(6, 2, [0, 1]), network=TINY_NET)
    with pytest.raises(QPRLError, match=r"observation dim 6.*observation dim 4"):
        evaluate(wrong, short, UMAZE_COST, num_envs=1, checkpoint="wrong.ckpt")


def test_periodic_evaluations_in_worker_processes_log_what_one_process_logs() -> None:
    _, asym_id = build_tiny_pointmaze(steps=2000)
    short = load_protocol("pointmaze-umaze").with_overrides(
        episodes_per_task=1, random_goals=0, max_episode_steps=20
    )
    histories = []
    for workers in (1, 2):
        torch.manual_seed(0)
        dm = GoalDataModule(asym_id, batch_size=32)
        model = QPRL.from_datamodule(dm, network=TINY_NET)
        cb = PeriodicEvalCallback(every_n_steps=2, protocol=short, episodes=1, num_envs=2,
                                  workers=workers)
        trainer = L.Trainer(
            max_steps=4, logger=False, callbacks=[cb], enable_progress_bar=False,
            enable_checkpointing=False, enable_model_summary=False, limit_val_batches=0,
        )
        trainer.fit(model, dm)  # forks inside the fit, from the callback
        assert cb.last_result is not None and cb.last_result.timing["workers"] == workers
        histories.append(cb.history)
    assert [s for s, _ in histories[0]] == [2, 4]
    # the same episodes; a row's actions may differ in the last bits with its batch-mates
    for (step, alone), (step_split, split) in zip(*histories, strict=True):
        assert step == step_split and alone == pytest.approx(split, rel=1e-6)


def test_bad_inputs_are_named() -> None:
    base = {"name": "t", "env_id": "PointMaze_UMaze-v3", "maze": "umaze"}
    with pytest.raises(QPRLError, match=r"'t2'.*\[2, 1\] is a wall"):
        protocol_from_dict({**base, "tasks": [
            {"name": "t1", "start": [1, 1], "goal": [3, 1]},
            {"name": "t2", "start": [2, 1], "goal": [3, 1]},
        ]})
    with pytest.raises(QPRLError, match=r"\[9, 1\] lies outside the 5x5 maze"):
        protocol_from_dict({**base, "tasks": [{"name": "far", "start": [1, 1], "goal": [9, 1]}]})
    with pytest.raises(QPRLError, match="Unknown protocol key"):
        protocol_from_dict({**base, "random_goals": 3, "episodes": 4})
    proto = protocol_from_dict({**base, "random_goals": 1, "max_episode_steps": 5})
    with pytest.raises(QPRLError, match="PointMaze_Nope-v3"):
        evaluate(RandomPolicy(), proto, UMAZE_COST, env_id="PointMaze_Nope-v3", num_envs=1)
    with pytest.raises(QPRLError, match="shield"):
        evaluate(RandomPolicy(), proto, UMAZE_COST, shield=True, num_envs=1)
    medium = load_cost_model(COSTS / "medium-asym.yaml")
    with pytest.raises(QPRLError, match="maze"):
        evaluate(RandomPolicy(), proto, medium, num_envs=1)


def test_aggregation_statistics() -> None:
    mean, std = mean_std([1.0, 2.0, 3.0, float("nan")])
    assert (mean, std) == (2.0, 1.0)
    lo, hi = bootstrap_ci([0.7, 0.8, 0.9, 0.85, 0.75], seed=0)
    assert lo < 0.8 < hi and hi - lo < 0.2
    assert bootstrap_ci([0.7, 0.8, 0.9], seed=1) == bootstrap_ci([0.7, 0.8, 0.9], seed=1)
    assert bootstrap_ci([0.5]) == (0.5, 0.5)
    agg = aggregate([{"success_rate": 1.0, "cost": 2.0}, {"success_rate": 0.5, "cost": None}])
    assert agg["success_rate"].mean == 0.75 and agg["cost"].n == 1
    assert spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert math.isnan(spearman([1, 1, 1], [1, 2, 3]))
