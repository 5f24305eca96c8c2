"""Evaluation reports: one JSON of all numbers (stable schema) and a Markdown summary.

The JSON is what tables and aggregation are rebuilt from, so its keys only change with
``SCHEMA_VERSION``. NaN (e.g. cost efficiency without a success) is written as null.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import build_context
from qprl_offline.evaluation.policies import as_eval_policy
from qprl_offline.evaluation.results import METRIC_KEYS, EvalResult
from qprl_offline.families.base import Family, Scenario
from qprl_offline.families.registry import families
from qprl_offline.metrics import Summary, aggregate
from qprl_offline.plain import to_plain
from qprl_offline.version import __version__

SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)
"""Version 2 added the hazard-episode share and the shield's intervention rate (metrics) and
the shield's counts (episodes); a version-1 file reads the same, without them."""
"""Bumped whenever a key below is renamed or removed."""

RESULT_KEYS = (
    "schema_version",
    "kind",
    "library_version",
    "created",
    "checkpoint",
    "dataset_id",
    "policy",
    "shield",
    "env_id",
    "protocol",
    "cost_model",
    "overall",
    "tasks",
    "random_goals",
    "reference",
    "diagnostics",
    "timing",
    "episodes",
)
"""Top-level keys of results.json (kind = 'evaluation')."""

EPISODE_KEYS = (
    "task",
    "mode",
    "episode",
    "seed",
    "start_cell",
    "goal_cell",
    "start_xy",
    "goal_xy",
    "success",
    "length",
    "cost",
    "optimal_cost",
    "cost_efficiency",
    "return",
    "hazard_entries",
    "lyapunov_breaks",
    "lyapunov_checks",
    "shield_interventions",
    "shield_checks",
)
"""Keys of each entry of results.json's 'episodes' list."""

AGGREGATE_KEYS = (
    "schema_version",
    "kind",
    "library_version",
    "created",
    "runs",
    "protocol",
    "overall",
    "tasks",
    "random_goals",
    "diagnostics",
    "bootstrap",
)
"""Top-level keys of an aggregate over runs (kind = 'aggregate'); metrics are Summaries."""

_TABLE_COLUMNS = (
    ("success_rate", "Success", "{:.0%}"),
    ("cost_success", "Cost", "{:.2f}"),
    ("optimal_cost", "C*", "{:.2f}"),
    ("cost_efficiency", "Cost / C*", "{:.2f}"),
    ("hazard_entries", "Hazard entries / ep", "{:.2f}"),
    ("lyapunov_break_rate", "Lyapunov breaks", "{:.1%}"),
    ("episode_length", "Length", "{:.0f}"),
    ("return", "Return", "{:.1f}"),
    ("normalized_return", "Norm. return", "{:.1f}"),
)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def result_to_dict(result: EvalResult) -> dict[str, Any]:
    """The JSON form of one evaluation (keys: RESULT_KEYS, episodes: EPISODE_KEYS)."""
    episodes = [
        {
            "task": e.task,
            "mode": e.mode,
            "episode": e.episode,
            "seed": e.seed,
            "start_cell": list(e.start_cell),
            "goal_cell": list(e.goal_cell),
            "start_xy": list(e.start_xy),
            "goal_xy": list(e.goal_xy),
            "success": e.success,
            "length": e.length,
            "cost": e.cost,
            "optimal_cost": e.optimal_cost,
            "cost_efficiency": e.efficiency,
            "return": e.ret,
            "hazard_entries": e.hazard_entries,
            "lyapunov_breaks": e.lyapunov_breaks,
            "lyapunov_checks": e.lyapunov_checks,
            "shield_interventions": e.shield_interventions,
            "shield_checks": e.shield_checks,
        }
        for e in result.episodes
    ]
    data = {
        "schema_version": SCHEMA_VERSION,
        "kind": "evaluation",
        "library_version": __version__,
        "created": _now(),
        "checkpoint": result.checkpoint,
        "dataset_id": result.dataset_id,
        "policy": result.policy_name,
        "shield": result.shield,
        "env_id": result.env_id or result.protocol.env_id,
        "protocol": result.protocol.to_dict(),
        "cost_model": result.cost_model,
        "overall": result.overall(),
        "tasks": result.by_task(),
        "random_goals": result.random_goals(),
        "reference": result.reference.to_dict() if result.reference else None,
        "diagnostics": dict(result.diagnostics),
        "timing": dict(result.timing),
        "episodes": episodes,
    }
    return to_plain(data, nonfinite_as_none=True)


def write_json(data: Mapping[str, Any], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plain = to_plain(data, nonfinite_as_none=True)
    path.write_text(json.dumps(plain, indent=2, allow_nan=False) + "\n")
    return path


def load_results(path: str | Path) -> dict[str, Any]:
    """Read a results.json (or a run folder holding one), checking its schema version."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    if not path.is_file():
        raise QPRLError(
            f"No evaluation results at {path}. Run `qprl eval CHECKPOINT --out DIR` first; it "
            "writes DIR/results.json."
        )
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise QPRLError(f"{path} is not valid JSON ({err}); re-run the evaluation.") from err
    version = data.get("schema_version") if isinstance(data, dict) else None
    if version not in READABLE_VERSIONS:
        raise QPRLError(
            f"{path} has results schema version {version!r}, but this library reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}. Re-run `qprl eval` with this version."
        )
    return data


# ----- Markdown --------------------------------------------------------------------------


def _fmt(value: Any, spec: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return spec.format(value)


def _fmt_summary(value: Mapping[str, Any] | None, spec: str) -> str:
    if not value or not value.get("n"):
        return "–"
    return f"{_fmt(value['mean'], spec)} ± {_fmt(value['std'], spec)}"


def _table(rows: Sequence[tuple[str, Mapping[str, Any]]], cell: Any) -> list[str]:
    head = ["Task", "Episodes", *[c[1] for c in _TABLE_COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for name, metrics in rows:
        episodes = metrics.get("episodes")
        if isinstance(episodes, Mapping):
            episodes = episodes.get("mean")
        cells = [name, _fmt(episodes, "{:.0f}")]
        cells += [cell(metrics.get(key), spec) for key, _, spec in _TABLE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def markdown_summary(data: Mapping[str, Any]) -> str:
    """A Markdown page for one results.json: header, the per-task table, diagnostics."""
    proto = data["protocol"]
    cm = data.get("cost_model") or {}
    title = f"# Evaluation: {data.get('policy')} on {proto['name']}"
    lines = [title, ""]
    facts = [
        f"- env `{data['env_id']}`, cost model `{cm.get('name') or cm.get('type')}`"
        + (" (symmetric)" if cm.get("symmetric") else ""),
        f"- {proto['episodes_per_task']} episode{'' if proto['episodes_per_task'] == 1 else 's'}"
        " per task, at most "
        f"{proto['max_episode_steps']} steps, success within {proto['success_threshold']}, "
        f"seeds from {proto['seed']}",
    ]
    if data.get("checkpoint"):
        facts.append(f"- checkpoint `{data['checkpoint']}`")
    if data.get("dataset_id"):
        facts.append(f"- trained on `{data['dataset_id']}`")
    if data.get("shield"):
        facts.append("- run-time shield on")
    lines += facts + [""]
    rows = [(name, m) for name, m in (data.get("tasks") or {}).items()]
    if rows:
        rows.append(("**all tasks**", data["overall"]))
    if data.get("random_goals"):
        rows.append(("random goals", data["random_goals"]))
    lines += _table(rows, _fmt)
    family = families().get(str(proto.get("family")))
    reference = family.summary_note if family else Family.summary_note
    lines += [
        "",
        f"Cost is the mean traversal cost of successful episodes; {reference}. Norm. return = "
        "100 (R - R_random) / (R_expert - R_random), with R = success bonus - cost, measured "
        "in this protocol.",
    ]
    diag = data.get("diagnostics") or {}
    if diag:
        lines += ["", "Model diagnostics (Spearman rank correlations, then the planner's routes):",
                  ""]
        names = {
            "distance_spearman": "learned d(s, g) vs C*(s -> g), random pairs",
            "potential_spearman": "learned Phi vs true potential",
            "elevation_spearman": "learned Phi vs terrain elevation",
        }
        for key, label in names.items():
            if key in diag:
                lines.append(f"- {label}: {_fmt(diag[key], '{:.3f}')}")
        if "route_arrivals" in diag:
            lines.append(
                f"- planned routes (one per task, priced leg by leg by the oracle): "
                f"{_fmt(100 * diag['route_arrivals'], '{:.0f}')}% reach the goal, at "
                f"{_fmt(diag.get('route_cost_ratio'), '{:.3f}')} x C* on average "
                f"(worst {_fmt(diag.get('route_cost_ratio_max'), '{:.3f}')})")
    timing = data.get("timing") or {}
    if timing.get("episodes_per_s"):
        lines += [
            "",
            f"Ran {timing.get('episodes', 0):.0f} episodes in {timing.get('wall_s', 0):.1f} s "
            f"({timing['episodes_per_s']:.1f} episodes/s, {timing.get('steps_per_s', 0):.0f} "
            f"env steps/s, {timing.get('num_envs', 1):.0f} envs).",
        ]
    return "\n".join(lines) + "\n"


# ----- aggregation over runs ---------------------------------------------------------------


def _summaries(records: Sequence[Mapping[str, Any] | None], seed: int) -> dict[str, Any]:
    recs = [r for r in records if r]
    if not recs:
        return {}
    numeric = [
        {k: v for k, v in r.items() if isinstance(v, (int, float)) or v is None} for r in recs
    ]
    return {k: s.to_dict() for k, s in aggregate(numeric, seed=seed).items()}


def aggregate_results(
    runs: Sequence[Mapping[str, Any]],
    *,
    names: Sequence[str] | None = None,
    seed: int = 0,
    confidence: float = 0.95,
) -> dict[str, Any]:
    """Mean ± std and a seeded 95% bootstrap interval of every metric over runs (seeds or
    checkpoints) evaluated under one protocol."""
    if not runs:
        raise QPRLError("Nothing to aggregate: give at least one run folder with results.json.")
    protocols = {r["protocol"]["name"] for r in runs}
    if len(protocols) > 1:
        raise QPRLError(
            f"Runs were evaluated under different protocols {sorted(protocols)}; aggregate runs "
            "of one protocol at a time."
        )
    task_names: list[str] = []
    for r in runs:
        task_names += [t for t in r.get("tasks") or {} if t not in task_names]
    return to_plain({
        "schema_version": SCHEMA_VERSION,
        "kind": "aggregate",
        "library_version": __version__,
        "created": _now(),
        "runs": list(names) if names is not None else [str(r.get("checkpoint")) for r in runs],
        "protocol": runs[0]["protocol"],
        "overall": _summaries([r.get("overall") for r in runs], seed),
        "tasks": {
            t: _summaries([(r.get("tasks") or {}).get(t) for r in runs], seed) for t in task_names
        },
        "random_goals": _summaries([r.get("random_goals") for r in runs], seed) or None,
        "diagnostics": _summaries([r.get("diagnostics") for r in runs], seed) or None,
        "bootstrap": {"confidence": confidence, "seed": seed, "statistic": "mean"},
    }, nonfinite_as_none=True)


def markdown_aggregate(agg: Mapping[str, Any]) -> str:
    """A Markdown table of mean ± std over runs, with the 95% interval of the overall row."""
    lines = [
        f"# Aggregate over {len(agg['runs'])} runs: {agg['protocol']['name']}",
        "",
        "Mean ± std over runs (seeds or checkpoints).",
        "",
    ]
    rows = [(t, m) for t, m in (agg.get("tasks") or {}).items()]
    if rows:
        rows.append(("**all tasks**", agg["overall"]))
    if agg.get("random_goals"):
        rows.append(("random goals", agg["random_goals"]))
    lines += _table(rows, _fmt_summary)
    head = agg["overall"] or agg.get("random_goals") or {}
    conf = agg["bootstrap"]["confidence"]
    lines += ["", f"{conf:.0%} bootstrap intervals of the mean (overall):", ""]
    for key, label, spec in _TABLE_COLUMNS:
        s = head.get(key)
        if s and s.get("n"):
            lines.append(
                f"- {label}: {_fmt(s['mean'], spec)} [{_fmt(s['ci_low'], spec)}, "
                f"{_fmt(s['ci_high'], spec)}] (n = {s['n']})"
            )
    diag = agg.get("diagnostics") or {}
    for key in ("distance_spearman", "potential_spearman", "elevation_spearman"):
        s = diag.get(key)
        if s and s.get("n"):
            lines.append(f"- {key}: {_fmt_summary(s, '{:.3f}')}")
    return "\n".join(lines) + "\n"


def summary_from_aggregate(agg: Mapping[str, Any], key: str) -> Summary | None:
    """The overall Summary of one metric, e.g. for a benchmark table."""
    s = (agg.get("overall") or {}).get(key)
    if not s:
        return None
    return Summary(**{k: (math.nan if s[k] is None else s[k]) for k in
                      ("mean", "std", "ci_low", "ci_high", "n")})


# ----- one call for a whole report --------------------------------------------------------


def find_metrics_csv(checkpoint: str | Path | None) -> Path | None:
    """The newest Lightning CSVLogger metrics.csv near a checkpoint (its run folder), if any."""
    if checkpoint is None:
        return None
    here = Path(checkpoint).resolve().parent
    for folder in (here, here.parent, here.parent.parent):
        found = sorted(folder.glob("**/metrics.csv"), key=lambda p: p.stat().st_mtime)
        if found:
            return found[-1]
    return None


def write_report(
    result: EvalResult,
    out_dir: str | Path,
    *,
    policy: Any | None = None,
    scenario: Scenario | None = None,
    metrics_csv: str | Path | None = None,
    figures: bool = True,
) -> dict[str, Path]:
    """Write results.json, summary.md and the PNG figures into ``out_dir``; return the paths.

    Figures: the scenario's own (PointMaze: trajectories.png, optimal_cost.png, and
    potential.png / distance.png when the policy exposes Phi and d; pass the evaluation's
    scenario so its oracle is reused), and learning_curves.png when a training metrics.csv
    is given or found near the checkpoint.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = result_to_dict(result)
    paths = {"results": write_json(data, out / "results.json")}
    summary = out / "summary.md"
    summary.write_text(markdown_summary(data))
    paths["summary"] = summary
    if not figures:
        return paths
    from qprl_offline.evaluation import figures as fig

    fdir = out / "figures"
    own = scenario is None
    if own:
        scenario = build_context(result.protocol, result.cost_model, result.env_id).scenario
    try:
        paths.update(scenario.figures(result, as_eval_policy(policy) if policy is not None
                                      else None, fdir))
    finally:
        if own:
            scenario.close()
    csv_path = Path(metrics_csv) if metrics_csv else find_metrics_csv(result.checkpoint)
    if csv_path is not None and csv_path.is_file():
        try:
            paths["learning_curves"] = fig.plot_learning_curves(
                csv_path, fdir / "learning_curves.png"
            )
        except QPRLError:
            pass  # an empty log (e.g. a run stopped before its first log line)
    return paths


__all__ = [
    "AGGREGATE_KEYS",
    "EPISODE_KEYS",
    "METRIC_KEYS",
    "RESULT_KEYS",
    "SCHEMA_VERSION",
    "aggregate_results",
    "load_results",
    "markdown_aggregate",
    "markdown_summary",
    "result_to_dict",
    "write_json",
    "write_report",
]
