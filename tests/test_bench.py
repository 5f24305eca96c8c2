"""The benchmark runner end to end on a micro suite, its resumability, suite validation and
tables from partial results.

The micro suite trains two methods on one tiny UMaze dataset (built by the runner) for a few
steps with one seed, in real subprocesses, and evaluates them online with one episode per task.
"""

from __future__ import annotations

import contextlib
import io
import json
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from qprl_offline.bench.commands import eval_args
from qprl_offline.bench.runner import (
    RECORD_FILE,
    RECORD_KEYS,
    RunnerOptions,
    checkpoint_interval,
    fit_overrides,
    plan,
    run_suite,
    select_runs,
)
from qprl_offline.bench.suite import load_suite, parse_suite
from qprl_offline.bench.tables import format_cell, make_cell, write_tables
from qprl_offline.cli.bench import main as bench_main
from qprl_offline.data.recipes import REPO_ROOT
from qprl_offline.errors import QPRLError

TRAIN_STEPS = 30
DATASET_STEPS = 3000


SECOND = {"label": "GCBC", "config": "trainers/gcbc-pointmaze-{maze}.yaml"}
"""A second learner, so the tables compare two methods (a GCBC breakage fails this module)."""


BROKEN = {"label": "Broken", "config": "trainers/qprl-pointmaze-{maze}.yaml",
          "model": {"no_such_section": {"x": 1}}}
"""A method whose training crashes (its config is rejected), to show the others finish."""


ROUTED = {"label": "GCBC on the oracle's route", "evaluates": "second", "oracle_route": 1.5}
"""Trains nothing: evaluates the GCBC run's checkpoint with waypoints along the optimal path."""


CRITIC = {"label": "Q_c", "config": "trainers/constraint-critic-pointmaze-{maze}.yaml",
          "policy": False, "max_steps": 20}
"""A standalone constraint-cost critic: trained for its own steps, never evaluated."""


SHIELDED = {"label": "GCBC + shield", "evaluates": "second",
            "shield": {"critic": "critic", "delta": 0.05}}
"""Evaluates the GCBC run's checkpoint behind the standalone critic's shield."""


def micro_suite(seeds: list[int] | None = None, extra_dataset: bool = False,
                broken: bool = False, routed: bool = False) -> dict[str, Any]:
    datasets: dict[str, Any] = {
        "umaze-asym": {
            "recipe": "datasets/pointmaze-umaze.yaml",
            "dataset_id": "qprl/pointmaze-umaze-asym-v0",
            "protocol": "eval/pointmaze-umaze.yaml",
            "label": "UMaze",
        },
    }
    table_datasets = ["umaze-asym"]
    if extra_dataset:
        datasets["umaze-sym"] = {**datasets["umaze-asym"],
                                 "dataset_id": "qprl/pointmaze-umaze-sym-v0",
                                 "label": "UMaze sym"}
        table_datasets.append("umaze-sym")
    data: dict[str, Any] = {
        "name": "micro",
        "seeds": seeds or [0],
        "budget": {"max_steps": TRAIN_STEPS, "batch_size": 64, "dataset_steps": DATASET_STEPS},
        "training": {"checkpoint_every": 1000, "periodic_eval_every": TRAIN_STEPS,
                     "periodic_eval_episodes": 1},
        "evaluation": {"episodes_per_task": 1, "figures": False},
        "datasets": datasets,
        "methods": {
            "qprl": {"label": "QPRL", "config": "trainers/qprl-pointmaze-{maze}.yaml"},
            "second": SECOND,
        },
        "tables": {
            "table1": {"kind": "main", "title": "Micro table", "methods": ["qprl", "second"],
                       "datasets": table_datasets},
            "table3": {"kind": "ablation", "title": "Micro ablation",
                       "methods": ["qprl", "second"], "datasets": ["umaze-asym"],
                       "reference": "qprl"},
        },
    }
    if broken:
        data["methods"]["broken"] = BROKEN
        data["tables"]["crash"] = {"kind": "main", "title": "Crash", "methods": ["broken"],
                                   "datasets": ["umaze-asym"]}
    if routed:
        data["methods"]["routed"] = dict(ROUTED)
        data["methods"]["critic"] = dict(CRITIC)
        data["methods"]["shielded"] = dict(SHIELDED)
        data["tables"]["routes"] = {"kind": "main", "title": "Routes",
                                    "methods": ["second", "routed", "shielded"],
                                    "datasets": ["umaze-asym"]}
    return data


def _write(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Run the micro suite once through ``qprl bench`` (the whole module reuses it)."""
    root = tmp_path_factory.mktemp("bench")
    mp = pytest.MonkeyPatch()
    mp.setenv("MINARI_DATASETS_PATH", str(root / "minari"))
    suite_path = _write(root / "micro.yaml", micro_suite(broken=True, routed=True))
    out, runs = root / "results", root / "runs"
    start = time.perf_counter()
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = bench_main(["--suite", str(suite_path), "--out", str(out), "--runs", str(runs),
                           "--jobs", "2", "--heartbeat", "600"])
    wall = time.perf_counter() - start
    print(printed.getvalue())
    yield {"root": root, "suite": suite_path, "out": out, "runs": runs, "code": code,
           "wall": wall, "printed": printed.getvalue()}
    mp.undo()


GOOD = "qprl-*,second-*"
"""--only pattern of the micro suite's runs that do not crash."""


@pytest.mark.integration
def test_micro_suite_end_to_end(finished: dict[str, Any]) -> None:
    assert finished["code"] == 1  # the broken run failed; the others finished
    suite = load_suite(finished["suite"])
    runs = select_runs(suite.runs(), GOOD)
    assert [r.name for r in suite.runs()] == [
        "qprl-umaze-asym-s0", "second-umaze-asym-s0", "broken-umaze-asym-s0",
        "routed-umaze-asym-s0", "critic-umaze-asym-s0", "shielded-umaze-asym-s0"]
    for run in runs:
        folder = finished["runs"] / "micro" / run.name
        record = json.loads((folder / RECORD_FILE).read_text())
        assert record["kind"] == "bench_run" and record["fingerprint"] == run.fingerprint
        assert set(record) == set(RECORD_KEYS)
        assert record["budget"]["trained_steps"] == TRAIN_STEPS
        assert record["budget"]["batch_size"] == 64
        assert record["overall"]["episodes"] == 5  # one episode per protocol task
        # The record's headline is the run's own evaluation, episode by episode.
        evaluation = json.loads((folder / "eval" / "results.json").read_text())
        episodes = evaluation["episodes"]
        assert len(episodes) == 5
        assert evaluation["policy"] == {"qprl": "QPRL", "second": "GCBC"}[run.method.name]
        assert record["overall"]["success_rate"] == pytest.approx(
            sum(e["success"] for e in episodes) / len(episodes))
        assert record["overall"]["hazard_entries"] == pytest.approx(
            sum(e["hazard_entries"] for e in episodes) / len(episodes))
        assert record["timing"]["steps_per_s"] > 0
        assert record["commands"]["fit"].startswith("qprl fit --config ")
        # the budget reached the trainer: LightningCLI's saved config has it
        saved = yaml.safe_load(next((folder / "csv").glob("version_*/config.yaml")).read_text())
        assert saved["trainer"]["max_steps"] == TRAIN_STEPS
        assert saved["data"]["dataset_id"] == "qprl/pointmaze-umaze-asym-v0"
        assert saved["seed_everything"] == 0  # linked to data.seed and model.seed by qprl fit
    out = finished["out"]
    table1 = (out / "table1.md").read_text()
    assert "| QPRL |" in table1 and f"| {suite.methods['second'].label} |" in table1
    assert f"{TRAIN_STEPS} gradient steps at batch 64" in table1
    assert f"{DATASET_STEPS:,} environment steps" in table1
    assert "qprl bench --suite" in table1 and "2/2 finished" in table1
    assert "(1/1 seeds)" not in table1 and "–" not in table1.split("## Success")[1].split("##")[0]
    assert "Hazards vs QPRL" in (out / "table3.md").read_text()
    results = json.loads((out / "results.json").read_text())
    assert results["finished"] == 5 and results["missing"] == ["broken-umaze-asym-s0"]
    assert set(results["runs"]) == {r.name for r in runs} | {
        "routed-umaze-asym-s0", "critic-umaze-asym-s0", "shielded-umaze-asym-s0"}
    assert "IQM over seeds x tasks" in table1
    iqm = results["cells"]["qprl"]["umaze-asym"]["success_iqm"]
    assert iqm["runs"] == 1 and iqm["tasks"] == 5
    cell = results["cells"]["qprl"]["umaze-asym"]["metrics"]["success_rate"]
    assert cell["n"] == 1 and cell["values"][0] == pytest.approx(
        results["runs"]["qprl-umaze-asym-s0"]["overall"]["success_rate"])
    for png in ("learning_curves_umaze-asym.png", "cost_efficiency.png"):
        assert (out / "figures" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    print(f"micro suite wall time: {finished['wall']:.1f} s")


@pytest.mark.integration
def test_second_invocation_skips_finished_runs(finished: dict[str, Any]) -> None:
    suite = load_suite(finished["suite"])
    records = {r.name: (finished["runs"] / "micro" / r.name / RECORD_FILE).stat().st_mtime_ns
               for r in select_runs(suite.runs(), GOOD)}
    assert [s.status for s in plan(suite, finished["runs"])] == ["done", "done", "failed",
                                                                 "done", "done", "done"]
    lines: list[str] = []
    start = time.perf_counter()
    report = run_suite(suite, runs_root=finished["runs"], out=finished["out"],
                       options=RunnerOptions(jobs=2), only=GOOD, log=lines.append)
    assert time.perf_counter() - start < 20  # no training, no evaluation
    assert report.outcomes == [] and not report.failed
    assert any("2 done" in line for line in lines)
    for name, mtime in records.items():
        assert (finished["runs"] / "micro" / name / RECORD_FILE).stat().st_mtime_ns == mtime


@pytest.mark.integration
def test_evaluation_only_method_reuses_the_checkpoint(finished: dict[str, Any]) -> None:
    suite = load_suite(finished["suite"])
    routed = next(r for r in suite.runs() if r.method.name == "routed")
    assert routed.source is not None and routed.source.name == "second-umaze-asym-s0"
    folder = finished["runs"] / "micro" / routed.name
    record = json.loads((folder / RECORD_FILE).read_text())
    source = json.loads((finished["runs"] / "micro" / routed.source.name / RECORD_FILE)
                        .read_text())
    assert not (folder / "checkpoints").exists() and not (folder / "train.log").exists()
    assert record["timing"]["train_s"] == 0 and record["commands"]["evaluates"] == \
        routed.source.name
    assert record["commands"]["fit"] == source["commands"]["fit"]
    assert "--oracle-route 1.5" in record["commands"]["eval"]
    assert str(finished["runs"] / "micro" / routed.source.name / "checkpoints") in \
        record["commands"]["eval"]
    assert record["budget"]["trained_steps"] == TRAIN_STEPS
    evaluation = json.loads((folder / "eval" / "results.json").read_text())
    assert evaluation["policy"] == "GCBC + oracle route" and len(evaluation["episodes"]) == 5
    routes = (finished["out"] / "routes.md").read_text()
    assert "| GCBC on the oracle's route |" in routes
    # its budget line names the checkpoints it evaluates, not a training speed of its own
    line = next(x for x in routes.splitlines() if x.startswith("- GCBC on the oracle's route:"))
    assert "evaluates GCBC's checkpoints (evaluation" in line and "steps/s" not in line
    # the source's fingerprint is part of the variant's: retraining the source makes it stale
    data = micro_suite(broken=True, routed=True)
    data["methods"]["second"] = {**SECOND, "data": {"p_future": 0.9, "p_random": 0.1}}
    changed = parse_suite(data, path=finished["suite"])
    states = {s.run.name: s.status for s in plan(changed, finished["runs"])}
    assert states["routed-umaze-asym-s0"] == "stale"


@pytest.mark.integration
def test_a_critic_method_trains_without_evaluation_and_shields_other_rows(
        finished: dict[str, Any]) -> None:
    suite = load_suite(finished["suite"])
    runs = {r.method.name: r for r in suite.runs()}
    micro = finished["runs"] / "micro"
    critic = json.loads((micro / runs["critic"].name / RECORD_FILE).read_text())
    assert set(critic) == set(RECORD_KEYS) and critic["budget"]["trained_steps"] == 20
    assert critic["evaluation"] is None and critic["overall"] is None
    assert critic["commands"]["eval"] is None
    assert not (micro / runs["critic"].name / "eval").exists()
    shielded = json.loads((micro / runs["shielded"].name / RECORD_FILE).read_text())
    assert shielded["commands"]["shield_critic"] == runs["critic"].name
    ckpt = micro / runs["critic"].name / "checkpoints" / "last.ckpt"
    assert f"--shield-critic {ckpt} --shield-delta 0.05" in shielded["commands"]["eval"]
    evaluation = json.loads((micro / runs["shielded"].name / "eval" / "results.json").read_text())
    assert evaluation["policy"] == "GCBC + Q_c shield"
    assert evaluation["timing"]["shield_delta"] == 0.05
    assert 0 <= shielded["overall"]["shield_intervention_rate"] <= 1
    assert "| GCBC + shield |" in (finished["out"] / "routes.md").read_text()
    # only the critic's spec says so: every other run's fingerprint is what it was
    assert runs["critic"].spec()["policy"] is False
    assert all("policy" not in r.spec() for n, r in runs.items() if n != "critic")


def test_a_critic_method_is_nothing_else_would_evaluate() -> None:
    for change, match in (
            (lambda d: d["tables"]["routes"]["methods"].append("critic"),
             r"lists \['critic'\], which have policy: false"),
            (lambda d: d["methods"]["critic"].update(planner={"reach": 3.0}),
             r"has policy: false, so nothing evaluates it, but it sets \['planner'\]"),
            (lambda d: d["methods"]["routed"].update(evaluates="critic"),
             r"evaluates names 'critic', whose checkpoints act as no policy"),
            (lambda d: d["methods"].update(planned={
                "label": "p", "evaluates": "qprl", "planner": {}, "controller": "critic"}),
             r"controller names 'critic', which is not a method of this suite that trains a "
             r"policy"),
            (lambda d: d["methods"]["critic"].update(policy="no"),
             r"policy must be true or false"),
            (lambda d: d["methods"]["qprl"].update(max_steps=10),
             r"qprl.max_steps: only a method with policy: false")):
        data = micro_suite(routed=True)
        change(data)
        with pytest.raises(QPRLError, match=match):
            parse_suite(data)


def test_evaluation_only_methods_are_checked() -> None:
    data = micro_suite(routed=True)
    data["methods"]["routed"] = {**ROUTED, "model": {"actor": {"lr": 1.0}}}
    with pytest.raises(QPRLError, match=r"trains nothing; \['model'\]"):
        parse_suite(data)
    data["methods"]["routed"] = {**ROUTED, "evaluates": "nope"}
    with pytest.raises(QPRLError, match=r"evaluates names 'nope'"):
        parse_suite(data)
    data["methods"]["routed"] = ROUTED
    data["methods"]["again"] = {"evaluates": "routed", "label": "x"}
    with pytest.raises(QPRLError, match=r"itself trains nothing"):
        parse_suite(data)
    data["methods"].pop("again")
    data["methods"]["routed"] = {**ROUTED, "planner": {"reach": 3.0}}
    with pytest.raises(QPRLError, match=r"both 'planner' and 'oracle_route'"):
        parse_suite(data)
    data["methods"]["routed"] = {"label": "x"}
    with pytest.raises(QPRLError, match=r"needs a 'config'"):
        parse_suite(data)
    # only the variant is shown: the run it evaluates comes along, first
    data = micro_suite(routed=True)
    data["tables"] = {"t": {"kind": "main", "title": "t", "methods": ["routed"],
                            "datasets": ["umaze-asym"]}}
    assert [r.name for r in parse_suite(data).runs()] == ["second-umaze-asym-s0",
                                                          "routed-umaze-asym-s0"]


def test_planner_rows_can_name_a_controller(tmp_path: Path) -> None:
    data = micro_suite()
    data["methods"]["planned"] = {"label": "QPRL + planner, GCBC acts", "evaluates": "qprl",
                                  "planner": {"reach_steps": 2}, "controller": "second"}
    data["tables"] = {"t": {"kind": "main", "title": "t", "methods": ["planned"],
                            "datasets": ["umaze-asym"]}}
    suite = parse_suite(data)
    # the planning model's run and the controller's come along, before the row itself
    assert [r.name for r in suite.runs()] == ["qprl-umaze-asym-s0", "second-umaze-asym-s0",
                                              "planned-umaze-asym-s0"]
    run = suite.runs()[-1]
    assert [d.name for d in run.dependencies] == ["qprl-umaze-asym-s0", "second-umaze-asym-s0"]
    assert run.spec()["controller"] == run.controller.fingerprint
    low = tmp_path / "second" / "last.ckpt"
    args = eval_args(run, tmp_path / "qprl.ckpt", tmp_path / "out", None, controller=low)
    assert args[args.index("--controller") + 1] == str(low) and "--planner" in args
    # another controller is another result
    data["methods"]["planned"]["controller"] = "qprl"
    assert parse_suite(data).runs()[-1].fingerprint != run.fingerprint
    data["methods"]["planned"] = {"label": "x", "evaluates": "qprl", "controller": "second"}
    with pytest.raises(QPRLError, match=r"has no 'planner'"):
        parse_suite(data)
    data["methods"]["planned"] = {"label": "x", "evaluates": "qprl", "planner": {},
                                  "controller": "nope"}
    with pytest.raises(QPRLError, match=r"controller names 'nope'"):
        parse_suite(data)


def test_planner_rows_can_route_around_hazards(tmp_path: Path) -> None:
    data = micro_suite()
    data["methods"]["planned"] = {"label": "QPRL + planner", "evaluates": "qprl",
                                  "planner": {"reach": 3.0, "avoid_hazards": True}}
    data["tables"] = {"t": {"kind": "main", "title": "t", "methods": ["planned"],
                            "datasets": ["umaze-asym"]}}
    run = parse_suite(data).runs()[-1]
    args = eval_args(run, tmp_path / "qprl.ckpt", tmp_path / "out", None)
    # a switch: the flag alone, never followed by a value
    assert args[args.index("--avoid-hazards") - 2:args.index("--avoid-hazards")] == [
        "--reach", "3.0"] or args[-1] == "--avoid-hazards"
    assert "True" not in args
    data["methods"]["planned"]["planner"] = {"reach": 3.0, "avoid_hazards": False}
    off = parse_suite(data).runs()[-1]
    assert "--avoid-hazards" not in eval_args(off, tmp_path / "q.ckpt", tmp_path / "o", None)
    assert off.fingerprint != run.fingerprint
    data["methods"]["planned"]["planner"] = {"avoid_hazards": "yes"}
    with pytest.raises(QPRLError, match=r"avoid_hazards must be true or false"):
        parse_suite(data)
    data["methods"]["planned"]["planner"] = {"reach": 3.0, "break_loops": True}
    bumps = eval_args(parse_suite(data).runs()[-1], tmp_path / "q.ckpt", tmp_path / "o", None)
    assert "--break-loops" in bumps and "--avoid-hazards" not in bumps and "True" not in bumps
    data["methods"]["planned"]["planner"] = {"break_loops": 1}
    with pytest.raises(QPRLError, match=r"break_loops must be true or false"):
        parse_suite(data)


def test_shielded_rows_name_the_run_whose_critic_shields_them(tmp_path: Path) -> None:
    data = micro_suite()
    data["methods"]["shielded"] = {"label": "GCBC + shield", "evaluates": "second",
                                   "shield": {"critic": "qprl", "delta": 0.2}}
    data["tables"] = {"t": {"kind": "main", "title": "t", "methods": ["shielded"],
                            "datasets": ["umaze-asym"]}}
    suite = parse_suite(data)
    # the policy's run and the critic's come along, before the row itself
    assert [r.name for r in suite.runs()] == ["second-umaze-asym-s0", "qprl-umaze-asym-s0",
                                              "shielded-umaze-asym-s0"]
    run = suite.runs()[-1]
    assert [d.name for d in run.dependencies] == ["second-umaze-asym-s0", "qprl-umaze-asym-s0"]
    assert run.spec()["shield"] == {"critic": run.shield_critic.fingerprint, "delta": 0.2}
    critic = tmp_path / "qprl" / "last.ckpt"
    args = eval_args(run, tmp_path / "p.ckpt", tmp_path / "out", None, shield_critic=critic)
    assert args[args.index("--shield-critic") + 1] == str(critic)
    assert args[args.index("--shield-delta") + 1] == "0.2" and "--shield-candidates" not in args
    # another delta is another result; the default is `qprl eval --shield-delta`'s (0.1)
    data["methods"]["shielded"]["shield"] = {"critic": "qprl"}
    assert parse_suite(data).runs()[-1].fingerprint != run.fingerprint
    data["methods"]["shielded"]["shield"] = {"critic": "qprl", "candidates": 8}
    other = parse_suite(data).runs()[-1]
    assert other.fingerprint != run.fingerprint and other.method.shield["delta"] == 0.1
    args = eval_args(other, tmp_path / "p.ckpt", tmp_path / "out", None, shield_critic=critic)
    assert args[args.index("--shield-candidates") + 1] == "8"
    for bad, match in (({"critic": "nope"}, r"shield.critic names 'nope'"),
                       ({"delta": 0.1}, r"critic"), ({"critic": "qprl", "delta": 2},
                                                     r"delta must be a number in \[0, 1\]")):
        data["methods"]["shielded"]["shield"] = bad
        with pytest.raises(QPRLError, match=match):
            parse_suite(data)
    # a braking lookahead needs no critic run; beside one, it changes the result
    data["methods"]["shielded"]["shield"] = {"lookahead": 25}
    braking = parse_suite(data).runs()[-1]
    assert [r.name for r in parse_suite(data).runs()] == ["second-umaze-asym-s0",
                                                         "shielded-umaze-asym-s0"]
    assert braking.shield_critic is None and braking.spec()["shield"]["lookahead"] == 25
    args = eval_args(braking, tmp_path / "p.ckpt", tmp_path / "out", None)
    assert args[args.index("--shield-lookahead") + 1] == "25" and "--shield-critic" not in args
    data["methods"]["shielded"]["shield"] = {"critic": "qprl", "delta": 0.2, "lookahead": 25}
    both = parse_suite(data).runs()[-1]
    assert both.fingerprint not in (run.fingerprint, braking.fingerprint)
    data["methods"]["shielded"]["shield"] = {"lookahead": 0}
    with pytest.raises(QPRLError, match=r"lookahead"):
        parse_suite(data)


def test_method_batch_size_overrides_the_budget(tmp_path: Path) -> None:
    data = micro_suite()
    data["methods"]["big"] = {"label": "QPRL b512", "config": "trainers/qprl-pointmaze-{maze}.yaml",
                              "batch_size": 512}
    data["tables"]["table1"]["methods"].append("big")
    suite = parse_suite(data)
    run = next(r for r in suite.runs() if r.method.name == "big")
    assert fit_overrides(suite, run, tmp_path, run.config_path())["data"]["batch_size"] == 512
    assert run.spec()["batch_size"] == 512
    plain = next(r for r in suite.runs() if r.method.name == "qprl")
    assert plain.spec()["batch_size"] == 64


@pytest.mark.integration
def test_changed_budget_marks_runs_stale(finished: dict[str, Any]) -> None:
    data = micro_suite()
    data["budget"]["max_steps"] = TRAIN_STEPS + 10
    suite = parse_suite(data, path=finished["suite"])
    assert {s.status for s in plan(suite, finished["runs"], GOOD)} == {"stale"}


def test_partial_results_mark_missing_cells(finished: dict[str, Any], tmp_path: Path) -> None:
    # Same finished runs, but the suite now wants two seeds and a second dataset.
    suite = parse_suite(micro_suite(seeds=[0, 1], extra_dataset=True), path=finished["suite"])
    paths = write_tables(suite, finished["runs"], tmp_path, figures=False)
    table1 = paths["table1"].read_text()
    success = table1.split("## Success rate (%)")[1].split("##")[0]
    qprl_row = next(line for line in success.splitlines() if line.startswith("| QPRL |"))
    cells = [c.strip() for c in qprl_row.strip("|").split("|")]
    assert cells[1].endswith("(1/2 seeds)") and "±" not in cells[1]  # one seed: no spread
    assert cells[2] == "–"
    assert "2/8 finished" in table1
    results = json.loads(paths["results"].read_text())
    assert results["finished"] == 2 and len(results["missing"]) == 6
    assert "qprl-umaze-sym-s1" in results["missing"]
    records = {"qprl-umaze-asym-s0": {"overall": {"success_rate": 0.5}}}
    cell = make_cell(suite, records, "qprl", "umaze-asym")
    assert format_cell(cell, "success_rate", 100.0, 1) == "50.0 (1/2 seeds)"
    assert format_cell(make_cell(suite, records, "qprl", "umaze-sym"), "success_rate") == "–"
    records = {"qprl-umaze-asym-s0": {"overall": {"cost_efficiency": 1.25}},
               "qprl-umaze-asym-s1": {"overall": {"cost_efficiency": None}}}
    cell = make_cell(suite, records, "qprl", "umaze-asym")
    assert format_cell(cell, "cost_efficiency") == "1.25 (1/2 defined)"


@pytest.mark.integration
def test_crashed_run_is_reported_and_others_finish(finished: dict[str, Any]) -> None:
    folder = finished["runs"] / "micro" / "broken-umaze-asym-s0"
    assert not (folder / RECORD_FILE).exists()
    failed = json.loads((folder / "failed.json").read_text())
    assert failed["stage"] == "train" and "no_such_section" in failed["tail"]
    assert "FAILED broken-umaze-asym-s0 (train)" in finished["printed"]
    assert "1 run(s) failed: broken-umaze-asym-s0" in finished["printed"]
    crash = (finished["out"] / "crash.md").read_text()
    assert "0/1 finished" in crash and "| Broken | – |" in crash


def test_bad_suite_key_names_the_key(tmp_path: Path) -> None:
    data = micro_suite()
    data["budget"]["max_stepz"] = 10
    with pytest.raises(QPRLError, match=r"unknown key 'max_stepz' in budget"):
        load_suite(_write(tmp_path / "bad.yaml", data))
    data = micro_suite()
    data["methods"]["qprl"]["configg"] = "x.yaml"
    with pytest.raises(QPRLError, match=r"'configg' in methods\.qprl"):
        parse_suite(data)
    data = micro_suite()
    data["tables"]["table1"]["methods"] = ["qprl", "nope"]
    with pytest.raises(QPRLError, match=r"tables\.table1\.methods names 'nope'"):
        parse_suite(data)
    data = micro_suite()
    data["datasets"]["umaze-asym"]["dataset_id"] = "qprl/pointmaze-medium-asym-v0"
    with pytest.raises(QPRLError, match="is not made by recipe"):
        parse_suite(data)


def test_only_patterns_and_overrides(tmp_path: Path) -> None:
    suite = parse_suite(micro_suite(seeds=[0, 1]))
    runs = suite.runs()
    assert [r.name for r in runs][:2] == ["qprl-umaze-asym-s0", "second-umaze-asym-s0"]
    assert [r.name for r in select_runs(runs, "qprl-*")] == ["qprl-umaze-asym-s0",
                                                            "qprl-umaze-asym-s1"]
    assert [r.name for r in select_runs(runs, "s1")] == ["qprl-umaze-asym-s1",
                                                        "second-umaze-asym-s1"]
    with pytest.raises(QPRLError, match="matches no run"):
        select_runs(runs, "sac*")
    run = runs[-1]
    assert run.seed == 1
    overrides = fit_overrides(suite, run, tmp_path, run.config_path())
    assert overrides["seed_everything"] == 1  # qprl fit links it to data.seed and model.seed
    assert overrides["trainer"]["max_steps"] == TRAIN_STEPS
    assert overrides["data"]["batch_size"] == 64 and "seed" not in overrides["data"]
    assert checkpoint_interval(10_000, 3_000) == 1_000
    assert checkpoint_interval(30, 1_000) == 30


def test_shipped_suites_parse() -> None:
    full = load_suite(REPO_ROOT / "eval" / "suites" / "pointmaze.yaml")
    smoke = load_suite(REPO_ROOT / "eval" / "suites" / "pointmaze-smoke.yaml")
    assert {t.kind for t in full.tables.values()} == {"main", "gap", "ablation", "paired"}
    assert len(full.seeds) == 3
    names = {r.name for r in full.runs()}
    for method in ("qprl", "qrl", "crl", "ddpg-her", "sac-her", "gcbc"):
        for maze in ("umaze", "medium", "large"):
            assert f"{method}-{maze}-asym-s2" in names
    assert len(names) == 93
    assert smoke.dataset_suffix and smoke.budget.max_steps < full.budget.max_steps
    assert smoke.datasets["medium-asym"].dataset_id == "qprl/pointmaze-medium-asym-smoke-v0"
    for run in full.runs():  # every shipped trainer config the suite names exists
        assert run.config_path().is_file()
    fetch = load_suite(REPO_ROOT / "eval" / "suites" / "fetchpush.yaml")
    assert {r.name for r in fetch.runs()} >= {"qprl-fetchpush-asym-s0", "qrl-fetchpush-sym-s2"}
    assert fetch.budget.max_steps == full.budget.max_steps  # the same per-run budget
    assert fetch.budget.batch_size == full.budget.batch_size
    for run in fetch.runs():
        assert run.config_path().is_file() and run.dataset.protocol is not None
    long = load_suite(REPO_ROOT / "eval" / "suites" / "pointmaze-long.yaml")
    assert long.budget.max_steps == 4 * full.budget.max_steps  # the same runs, 4x the steps
    for run in long.runs():
        assert run.config_path().is_file()
        assert run.dataset.dataset_id == full.datasets[run.dataset.name].dataset_id


def test_every_shipped_suite_parses_and_names_shipped_configs() -> None:
    for path in sorted((REPO_ROOT / "eval" / "suites").glob("*.yaml")):
        suite = load_suite(path)
        for run in suite.runs():
            assert run.trained.config_path().is_file(), (path.name, run.name)
    safety = load_suite(REPO_ROOT / "eval" / "suites" / "pointmaze-safety.yaml")
    shielded = [r for r in safety.runs() if r.shield_critic is not None]
    shields = [m for m in safety.methods.values() if m.shield is not None]
    assert len(shields) >= 4  # QPRL (both layers), QRL and GCBC at least
    assert len(shielded) == len(shields) * 2 * 3  # each on two mazes, three seeds
    assert {r.shield_critic.method.name for r in shielded} == {"qprl-qc"}


def _fake_run(runs_root: Path, run: Any, success: float, hazards: float,
              losses: bool = False) -> None:
    """A finished run's folder as the runner leaves it (record + training log), no training."""
    folder = runs_root / run.suite / run.name
    (folder / "csv" / "version_0").mkdir(parents=True)
    csv = "step,critic/loss,actor/loss\n" + "".join(
        f"{s},{1.0 / (s + 1)},{2.0 / (s + 1)}\n" for s in range(0, 100, 10))
    if not losses:
        csv = "step,eval/success\n10,0.2\n20,0.4\n"
    (folder / "csv" / "version_0" / "metrics.csv").write_text(csv)
    record = {
        "kind": "bench_run", "fingerprint": run.fingerprint, "method": run.method.name,
        "dataset": run.dataset.name, "seed": run.seed,
        "metrics_csv": ["csv/version_0/metrics.csv"],
        "budget": {"trained_steps": run.budget.max_steps},
        "timing": {"steps_per_s": 10.0, "total_s": 60.0},
        "model_config": {"class_path": "x.Y", "init_args": {"network": {"actor_hidden": [64]}}},
        "overall": {"success_rate": success, "cost_efficiency": 1.5, "hazard_entries": hazards,
                    "lyapunov_break_rate": None},
    }
    (folder / RECORD_FILE).write_text(json.dumps(record))


def test_gap_and_ablation_tables_from_records(tmp_path: Path) -> None:
    data = micro_suite(seeds=[0, 1], extra_dataset=True)
    data["tables"] = {
        "table2": {"kind": "gap", "title": "Gap", "methods": ["qprl", "second"],
                   "pairs": [{"symmetric": "umaze-sym", "asymmetric": "umaze-asym"}]},
        "table3": {"kind": "ablation", "title": "Abl", "methods": ["qprl", "second"],
                   "datasets": ["umaze-asym"], "reference": "qprl"},
        "table5": {"kind": "safety", "title": "Safety", "methods": ["qprl", "second"],
                   "datasets": ["umaze-asym"], "reference": "second"},
    }
    suite = parse_suite(data)
    values = {  # (method, dataset, seed) -> (success, hazard entries)
        ("qprl", "umaze-sym", 0): (0.9, 0.0), ("qprl", "umaze-sym", 1): (0.7, 0.0),
        ("qprl", "umaze-asym", 0): (0.8, 0.5), ("qprl", "umaze-asym", 1): (0.6, 0.5),
        ("second", "umaze-asym", 0): (0.4, 2.0),
    }
    for run in suite.runs():
        key = (run.method.name, run.dataset.name, run.seed)
        if key in values:
            _fake_run(tmp_path / "runs", run, *values[key], losses=run.dataset.name == "umaze-sym")
            if key[0] == "qprl" and key[1] == "umaze-asym":  # shielded, entries in a quarter
                path = tmp_path / "runs" / run.suite / run.name / RECORD_FILE
                record = json.loads(path.read_text())
                record["overall"].update(hazard_episode_share=0.25,
                                         shield_intervention_rate=0.01 * (1 + run.seed))
                path.write_text(json.dumps(record))
    paths = write_tables(suite, tmp_path / "runs", tmp_path / "out")
    gap = paths["table2"].read_text()
    qprl_row = next(line for line in gap.splitlines() if "| QPRL |" in line)
    assert "80.0 ± 14.1" in qprl_row and "70.0 ± 14.1" in qprl_row and "+10.0 ± 0.0" in qprl_row
    label = suite.methods["second"].label
    second_row = next(line for line in gap.splitlines() if f"| {label} |" in line)
    assert second_row.rstrip().endswith("| – |")  # no symmetric run: no gap
    abl = paths["table3"].read_text()
    row = next(line for line in abl.splitlines() if line.startswith(f"| {label} |"))
    assert "4.00x" in row and "(1/2 seeds)" in row
    assert "Hazards vs QPRL" in abl
    safety = paths["table5"].read_text()
    assert "Entries vs " + label in safety
    row = next(line for line in safety.splitlines() if line.startswith("| QPRL |"))
    # 0.5 entries against 2.0: a quarter; shield interventions 1% and 2% of steps
    assert row.split(" | ")[1:6] == ["0.50 ± 0.00", "0.25x", "25.0 ± 0.0", "1.50 ± 0.71",
                                     "70.0 ± 14.1"]
    row = next(line for line in safety.splitlines() if line.startswith(f"| {label} |"))
    assert "1.00x" in row and "| – (1/2 seeds) |" in row
    results = json.loads(paths["results"].read_text())
    assert results["gaps"]["table2"][0]["paired_gaps"] == pytest.approx([10.0, 10.0])
    # learning curves: success where logged, the losses otherwise (no main table: no bars)
    for name in ("learning_curves_umaze-asym", "learning_curves_umaze-sym"):
        assert paths[name].read_bytes()[:4] == b"\x89PNG"


def _fake_episodes(folder: Path, episodes: list[tuple[bool, float, list[float]]]) -> None:
    """An evaluation results.json with these (success, cost / C*, start_xy) task episodes."""
    from qprl_offline.evaluation.report import SCHEMA_VERSION

    rows = [{"task": "t", "mode": "task", "episode": k, "success": ok,
             "cost_efficiency": eff if ok else None, "start_xy": start, "goal_xy": [0.0, 0.0]}
            for k, (ok, eff, start) in enumerate(episodes)]
    (folder / "eval").mkdir()
    (folder / "eval" / "results.json").write_text(
        json.dumps({"schema_version": SCHEMA_VERSION, "episodes": rows}))
    record = json.loads((folder / RECORD_FILE).read_text())
    (folder / RECORD_FILE).write_text(json.dumps({**record, "evaluation": "eval/results.json"}))


def test_paired_table_compares_the_episodes_both_solved(tmp_path: Path) -> None:
    data = micro_suite(seeds=[0])
    data["tables"] = {"table4": {"kind": "paired", "title": "Paired", "reference": "qprl",
                                 "methods": ["qprl", "second"], "datasets": ["umaze-asym"]}}
    suite = parse_suite(data)
    episodes = {
        # QPRL also solves the hard episode 1, which raises its own-success mean to 1.6.
        "qprl": [(True, 1.2, [1.0, 1.0]), (True, 2.0, [2.0, 2.0]), (False, 0.0, [3.0, 3.0]),
                 (True, 1.0, [4.0, 4.0])],
        # Episode 3 started elsewhere (another protocol): not the same episode, not paired.
        "second": [(True, 1.0, [1.0, 1.0]), (False, 0.0, [2.0, 2.0]), (True, 1.1, [3.0, 3.0]),
                   (True, 5.0, [9.0, 9.0])],
    }
    for run in suite.runs():
        _fake_run(tmp_path / "runs", run, 0.5, 0.0)
        _fake_episodes(tmp_path / "runs" / run.suite / run.name, episodes[run.method.name])
    paths = write_tables(suite, tmp_path / "runs", tmp_path / "out", figures=False)
    label = suite.methods["second"].label
    row = next(line for line in paths["table4"].read_text().splitlines()
               if line.startswith(f"| UMaze | {label} |"))
    assert row == f"| UMaze | {label} | 0 | 1 of 3 | 1.000 | 1.200 | -0.200 ± 0.000 | 100 |"
    paired = json.loads(paths["results"].read_text())["paired"]["table4"]
    assert paired[0]["both_solved"] == 1 and paired[0]["difference"] == pytest.approx(-0.2)


def test_curve_table_reads_each_seeds_periodic_success(tmp_path: Path) -> None:
    data = micro_suite(seeds=[0, 1])
    data["tables"] = {"steps": {"kind": "curve", "title": "Steps",
                                "methods": ["qprl", "second"], "datasets": ["umaze-asym"]}}
    suite = parse_suite(data)
    logged = {("qprl", 0): "10,0.2\n20,0.6\n", ("qprl", 1): "10,0.4\n20,0.8\n",
              ("second", 0): "10,0.5\n", ("second", 1): "10,0.7\n20,0.9\n"}
    for run in suite.runs():
        _fake_run(tmp_path / "runs", run, 0.5, 0.0)
        csv = tmp_path / "runs" / run.suite / run.name / "csv" / "version_0" / "metrics.csv"
        csv.write_text("step,eval/success\n" + logged[run.method.name, run.seed])
    text = write_tables(suite, tmp_path / "runs", tmp_path / "out", figures=False)["steps"]
    lines = text.read_text().splitlines()
    assert "| Method | 10 steps | 20 steps | Final evaluation |" in lines
    # mean ± sample std over seeds, as in every other table
    assert any(line.startswith("| QPRL | 30.0 ± 14.1 | 70.0 ± 14.1 | 50") for line in lines)
    # a step only one seed logged says so
    label = suite.methods["second"].label
    assert any(line.startswith(f"| {label} | 60.0 ± 14.1 | 90.0 (1/2 seeds) | 50")
               for line in lines)
    data["tables"]["steps"]["reference"] = "qprl"
    with pytest.raises(QPRLError, match="only ablation, paired and safety tables take"):
        parse_suite(data)


def test_planner_table_shows_each_seeds_planning_cost(tmp_path: Path) -> None:
    from qprl_offline.evaluation.report import SCHEMA_VERSION

    data = micro_suite(seeds=[0, 1])
    data["methods"]["planned"] = {"label": "QPRL + planner", "evaluates": "qprl",
                                  "planner": {"landmarks": 100, "reach": 3.0}}
    data["tables"] = {"cost": {"kind": "planner", "title": "Planning cost",
                               "methods": ["planned"], "datasets": ["umaze-asym"]}}
    suite = parse_suite(data)
    for run in suite.runs():
        _fake_run(tmp_path / "runs", run, 0.5, 0.0)
        if run.method.name != "planned":
            continue
        folder = tmp_path / "runs" / run.suite / run.name
        timing = {"planner_landmarks": 100.0, "planner_build_s": 2.0 + run.seed,
                  "planner_plan_ms": 40.0, "planner_controller_ms": 1.0,
                  "planner_overhead_ms": 3.0 + 2 * run.seed,
                  "planner_distances_per_choice": 60.0 + 20 * run.seed}
        if run.seed == 1:  # an evaluation from before the split was logged
            del timing["planner_controller_ms"], timing["planner_overhead_ms"]
        (folder / "eval").mkdir()
        diagnostics = {"route_cost_ratio": 1.1 + 0.1 * run.seed}
        (folder / "eval" / "results.json").write_text(json.dumps(
            {"schema_version": SCHEMA_VERSION, "episodes": [], "timing": timing,
             "diagnostics": diagnostics}))
        record = json.loads((folder / RECORD_FILE).read_text())
        (folder / RECORD_FILE).write_text(json.dumps({**record,
                                                      "evaluation": "eval/results.json"}))
    text = write_tables(suite, tmp_path / "runs", tmp_path / "out", figures=False)["cost"]
    lines = text.read_text().splitlines()
    assert ("| Planner | Landmarks | Distances per waypoint choice | Graph build (s) | "
            "Dijkstra per goal (ms) | Controller per step (ms) | Planner per step (ms) | "
            "Route / C* (oracle) |") in lines
    assert ("| QPRL + planner | 100 ± 0 | 70 ± 14 | 2.5 ± 0.7 | 40 ± 0 | 1.0 (1/2 seeds) | "
            "3.0 (1/2 seeds) | 1.15 ± 0.07 |") in lines
    data["tables"]["cost"]["methods"] = ["qprl", "planned"]
    with pytest.raises(QPRLError, match=r"planner table, but \['qprl'\] plan nothing"):
        parse_suite(data)


def test_tables_say_when_runs_saw_another_build_of_the_recipe(tmp_path: Path) -> None:
    suite = parse_suite(micro_suite(seeds=[0]))
    for run in suite.runs():
        _fake_run(tmp_path / "runs", run, 0.5, 0.0)
    assert not any(line.startswith("**Data.**") for line in write_tables(
        suite, tmp_path / "runs", tmp_path / "same", figures=False)["table1"].read_text()
        .splitlines())
    for run in suite.runs():  # the shipped UMaze recipe collects with seed 0 and 2 workers
        path = tmp_path / "runs" / run.suite / run.name / RECORD_FILE
        record = json.loads(path.read_text())
        build = {"seed": 0, "num_workers": 1, "total_steps": run.dataset.steps}
        path.write_text(json.dumps({**record, "dataset_build": build}))
    text = write_tables(suite, tmp_path / "runs", tmp_path / "other", figures=False)["table1"]
    assert ("**Data.** UMaze: built with num_workers 1 (the recipe: 2). The data depends on the "
            "seed and the worker count, so these runs saw another sample of the recipe than a "
            "fresh build gives.") in text.read_text().splitlines()


def test_paired_table_needs_a_reference() -> None:
    data = micro_suite()
    data["tables"] = {"t": {"kind": "paired", "methods": ["qprl", "second"],
                            "datasets": ["umaze-asym"]}}
    with pytest.raises(QPRLError, match="paired table needs 'reference'"):
        parse_suite(data)


def test_method_seeds_are_a_subset_of_the_suite() -> None:
    data = micro_suite(seeds=[0, 1, 2], routed=True)
    data["methods"]["second"] = {**SECOND, "seeds": [0, 1]}
    suite = parse_suite(data)
    names = [r.name for r in suite.runs()]
    assert "second-umaze-asym-s2" not in names and "qprl-umaze-asym-s2" in names
    assert "routed-umaze-asym-s1" in names and "routed-umaze-asym-s2" not in names
    assert suite.seeds_of("second") == (0, 1) and suite.seeds_of("routed") == (0, 1)
    assert make_cell(suite, {}, "second", "umaze-asym").expected == 2
    assert make_cell(suite, {}, "qprl", "umaze-asym").expected == 3
    data["methods"]["second"] = {**SECOND, "seeds": [0, 7]}
    with pytest.raises(QPRLError, match=r"seeds has \[7\]"):
        parse_suite(data)


def test_recipe_placeholder_finds_each_familys_config() -> None:
    data = micro_suite()
    data["datasets"]["fetch"] = {"recipe": "datasets/fetchpush.yaml",
                                 "dataset_id": "qprl/fetchpush-asym-v0",
                                 "protocol": "eval/fetchpush.yaml", "label": "FetchPush"}
    data["methods"]["any"] = {"label": "QPRL", "config": "trainers/qprl-{recipe}.yaml"}
    data["tables"]["table1"] = {"kind": "main", "title": "t", "methods": ["any"],
                                "datasets": ["umaze-asym", "fetch"]}
    data["tables"].pop("table3")
    runs = {r.dataset.name: r for r in parse_suite(data).runs()}
    assert runs["umaze-asym"].config_text == "trainers/qprl-pointmaze-umaze.yaml"
    assert runs["fetch"].config_text == "trainers/qprl-fetchpush.yaml"
    assert runs["fetch"].config_path().is_file()


def test_a_sampled_evaluation_row_passes_its_temperature_and_has_its_own_fingerprint() -> None:

    data = micro_suite(routed=True)
    data["methods"]["sampled"] = {"label": "sampled", "evaluates": "second", "temperature": 0.5}
    data["tables"]["table1"]["methods"].append("sampled")
    runs = {r.name: r for r in parse_suite(data).runs()}
    sampled, greedy = runs["sampled-umaze-asym-s0"], runs["second-umaze-asym-s0"]
    args = eval_args(sampled, Path("last.ckpt"), Path("eval"), None)
    assert args[args.index("--temperature") + 1] == "0.5"
    assert "--temperature" not in eval_args(greedy, Path("last.ckpt"), Path("eval"), None)
    assert sampled.fingerprint != runs["routed-umaze-asym-s0"].fingerprint
    for bad in (-1, "warm", True):
        data["methods"]["sampled"]["temperature"] = bad
        with pytest.raises(QPRLError, match=r"temperature must be a number >= 0"):
            parse_suite(data)
