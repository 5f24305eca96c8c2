"""`qprl eval` end to end: files, a stable JSON schema, aggregation, and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from helpers_data import COSTS

from qprl_offline.cli import main as qprl
from qprl_offline.evaluation.report import (
    AGGREGATE_KEYS,
    EPISODE_KEYS,
    RESULT_KEYS,
    SCHEMA_VERSION,
    load_results,
)
from qprl_offline.evaluation.results import METRIC_KEYS
from qprl_offline.evaluation.workers import choose_workers
from qprl_offline.families.protocols import PROTOCOL_DIR

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

UMAZE_COST = str(COSTS / "umaze-asym.yaml")

# Written out by hand: renaming a key must fail here until SCHEMA_VERSION is bumped.
FROZEN_RESULT_KEYS = [
    "schema_version", "kind", "library_version", "created", "checkpoint", "dataset_id",
    "policy", "shield", "env_id", "protocol", "cost_model", "overall", "tasks", "random_goals",
    "reference", "diagnostics", "timing", "episodes",
]
FROZEN_METRIC_KEYS = [
    "episodes", "success_rate", "cost", "cost_success", "optimal_cost", "cost_efficiency",
    "hazard_entries", "hazard_episode_share", "lyapunov_break_rate", "shield_intervention_rate",
    "episode_length", "return", "normalized_return",
]
FROZEN_EPISODE_KEYS = [
    "task", "mode", "episode", "seed", "start_cell", "goal_cell", "start_xy", "goal_xy",
    "success", "length", "cost", "optimal_cost", "cost_efficiency", "return", "hazard_entries",
    "lyapunov_breaks", "lyapunov_checks", "shield_interventions", "shield_checks",
]


def test_expert_eval_writes_report_with_stable_schema(tmp_path: Path, capsys) -> None:
    out = tmp_path / "expert"
    rc = qprl(["eval", "expert", "--cost", UMAZE_COST, "--episodes", "1", "--random-goals", "2",
               "--num-envs", "2", "--quiet", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "| task1-down | 1 |" in printed and "**all tasks**" in printed
    data = json.loads((out / "results.json").read_text())
    assert SCHEMA_VERSION == 2
    assert list(data) == FROZEN_RESULT_KEYS == list(RESULT_KEYS)
    assert list(data["overall"]) == FROZEN_METRIC_KEYS == list(METRIC_KEYS)
    assert list(data["episodes"][0]) == FROZEN_EPISODE_KEYS == list(EPISODE_KEYS)
    assert set(data["tasks"]) == {f"task{i}-{n}" for i, n in
                                  enumerate(["down", "up", "climb", "descend", "ridge"], 1)}
    assert len(data["episodes"]) == 7 and data["random_goals"]["episodes"] == 2
    assert data["protocol"]["episodes_per_task"] == 1  # the protocol that actually ran
    assert data["overall"]["success_rate"] >= 0.8
    assert data["overall"]["normalized_return"] == pytest.approx(100.0)  # expert vs itself
    assert data["reference"]["random_success"]["tasks"] <= 0.4
    assert data["cost_model"]["name"] == "umaze-asym"
    assert data["timing"]["episodes_per_s"] > 0
    assert data["timing"]["workers"] == choose_workers("auto", 7)  # the default: per core
    assert "Cost / C*" in (out / "summary.md").read_text()
    for name in ("trajectories", "optimal_cost"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 5_000
    assert load_results(out)["kind"] == "evaluation"


def test_aggregate_over_runs(tmp_path: Path, capsys) -> None:
    runs = []
    for seed in (1, 2):
        run = tmp_path / f"run{seed}"
        proto = yaml.safe_load((PROTOCOL_DIR / "pointmaze-umaze.yaml").read_text())
        proto.update(seed=50_000 + seed, episodes_per_task=1, random_goals=0,
                     max_episode_steps=60, tasks=proto["tasks"][:2])
        (tmp_path / f"p{seed}.yaml").write_text(yaml.safe_dump({**proto, "name": "short"}))
        assert qprl(["eval", "random", "--cost", UMAZE_COST, "--protocol",
                     str(tmp_path / f"p{seed}.yaml"), "--no-reference", "--no-figures",
                     "--num-envs", "1", "--quiet", "--out", str(run)]) == 0
        runs.append(str(run))
    capsys.readouterr()
    assert qprl(["eval", "aggregate", *runs, "--out", str(tmp_path / "agg")]) == 0
    assert "Aggregate over 2 runs" in capsys.readouterr().out
    agg = json.loads((tmp_path / "agg" / "aggregate.json").read_text())
    assert list(agg) == list(AGGREGATE_KEYS)
    cost = agg["overall"]["cost"]
    assert cost["n"] == 2 and cost["ci_low"] <= cost["mean"] <= cost["ci_high"]
    assert set(cost) == {"mean", "std", "ci_low", "ci_high", "n"}
    assert set(agg["tasks"]) == {"task1-down", "task2-up"}


def test_cli_errors_name_the_problem(tmp_path: Path, capsys) -> None:
    assert qprl(["eval", str(tmp_path / "nope.ckpt"), "--out", str(tmp_path / "o")]) == 2
    assert "nope.ckpt" in capsys.readouterr().err
    proto = yaml.safe_load((PROTOCOL_DIR / "pointmaze-umaze.yaml").read_text())
    proto["tasks"][2]["goal"] = [2, 2]  # a wall in UMaze
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(proto))
    assert qprl(["eval", "expert", "--cost", UMAZE_COST, "--protocol", str(bad),
                 "--out", str(tmp_path / "o")]) == 2
    err = " ".join(capsys.readouterr().err.split())  # the CLI wraps messages at 100 columns
    assert "task3-climb" in err and "[2, 2]" in err and "wall" in err
    assert qprl(["eval", "expert", "--out", str(tmp_path / "o")]) == 2
    assert "--cost" in capsys.readouterr().err
    assert qprl(["eval", "expert", "--cost", UMAZE_COST, "--workers", "0",
                 "--out", str(tmp_path / "o")]) == 2
    assert "'0': give a count of at least 1, or 'auto'" in capsys.readouterr().err
    assert qprl(["eval", "expert", "--cost", UMAZE_COST, "--vector", "async", "--workers", "2",
                 "--out", str(tmp_path / "o")]) == 2
    assert "--vector async --workers 2" in " ".join(capsys.readouterr().err.split())
    assert qprl(["eval", "expert", "--cost", UMAZE_COST, "--data-support", "0.1",
                 "--out", str(tmp_path / "o")]) == 2
    assert "add --planner" in " ".join(capsys.readouterr().err.split())
    (tmp_path / "empty").mkdir()
    assert qprl(["eval", "aggregate", str(tmp_path / "empty"), "--out", str(tmp_path / "a")]) == 2
    assert "results.json" in capsys.readouterr().err
