"""Tables, figures and one JSON of all numbers, rebuilt from whatever runs have finished.

Only run records whose fingerprint matches the suite's current spec count, so a table never
mixes budgets. Every table states the exact budget (gradient steps, batch, network widths,
dataset size, seeds, episodes) and the command that regenerates it; a cell with no finished
run reads "–", and one with fewer seeds than the suite asks for says "(k/n seeds)".
"""

from __future__ import annotations

import datetime as _dt
import math
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qprl_offline.bench.store import metrics_files, read_record, run_folder
from qprl_offline.bench.suite import (
    RunSpec,
    Suite,
    TableSpec,
    build_differences,
    dataset_build,
    suite_recipe,
)
from qprl_offline.metrics import Summary, stratified_bootstrap_iqm, summarize
from qprl_offline.version import __version__

RESULTS_SCHEMA = 1
"""Version of the results folder's results.json keys."""

METRICS = ("success_rate", "cost_efficiency", "hazard_entries", "hazard_episode_share",
           "shield_intervention_rate", "lyapunov_break_rate", "cost_success", "optimal_cost",
           "episode_length", "return", "normalized_return")
"""Per-run overall metrics carried into the cells of results.json."""
DIAGNOSTICS = ("distance_spearman", "potential_spearman", "elevation_spearman")

SUCCESS_KEY = "eval/success"
"""Logged by PeriodicEvalCallback; learning curves use it when present."""
_MISSING = "–"


@dataclass(frozen=True)
class Cell:
    """One (method, dataset): the finished seeds' overall metrics."""

    method: str
    dataset: str
    expected: int
    """Seeds the suite asks for."""
    seeds: tuple[int, ...]
    """Seeds with a finished, current run."""
    values: Mapping[str, tuple[float, ...]]
    """metric -> one value per finished seed (NaN where undefined, e.g. no success)."""

    @property
    def complete(self) -> bool:
        return len(self.seeds) >= self.expected

    def summary(self, metric: str) -> Summary:
        return summarize(np.asarray(self.values.get(metric, ()), dtype=np.float64))

    def by_seed(self, metric: str) -> dict[int, float]:
        return dict(zip(self.seeds, self.values.get(metric, ()), strict=False))


def collect_records(suite: Suite, runs_root: Path) -> dict[str, dict[str, Any]]:
    """Run name -> record, for the suite's runs that finished under the current spec. Each
    record also gets ``folder``, its run folder (in memory only), for per-episode tables."""
    out = {}
    for run in suite.runs():
        folder = run_folder(runs_root, run)
        record = read_record(folder)
        if record is not None and record.get("fingerprint") == run.fingerprint:
            out[run.name] = {**record, "folder": str(folder)}
    return out


def _float(value: Any) -> float:
    try:
        return math.nan if value is None else float(value)
    except (TypeError, ValueError):
        return math.nan


def make_cell(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str,
              dataset: str) -> Cell:
    seeds, rows = [], []
    for run in suite.runs():
        if run.method.name == method and run.dataset.name == dataset and run.name in records:
            seeds.append(run.seed)
            rec = records[run.name]
            merged = {**(rec.get("overall") or {}), **(rec.get("diagnostics") or {})}
            rows.append(merged)
    values = {m: tuple(_float(r.get(m)) for r in rows) for m in (*METRICS, *DIAGNOSTICS)}
    return Cell(method, dataset, len(suite.seeds_of(method)), tuple(seeds), values)


def task_scores(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str,
                dataset: str) -> np.ndarray:
    """Finished seeds x protocol tasks success rates of one cell (tasks in name order)."""
    rows = []
    for run in suite.runs():
        if run.method.name == method and run.dataset.name == dataset and run.name in records:
            tasks = records[run.name].get("tasks") or {}
            rows.append({name: _float((t or {}).get("success_rate"))
                         for name, t in tasks.items()})
    names = sorted({n for r in rows for n in r})
    return np.array([[r.get(n, math.nan) for n in names] for r in rows],
                    dtype=np.float64).reshape(len(rows), len(names))


def format_iqm(scores: np.ndarray, scale: float = 100.0, digits: int = 1) -> str:
    """``IQM [low, high]`` of a seeds x tasks matrix, "–" when no seed finished."""
    if scores.size == 0:
        return _MISSING
    point, lo, hi = stratified_bootstrap_iqm(scores)
    if not math.isfinite(point):
        return _MISSING
    return f"{point * scale:.{digits}f} [{lo * scale:.{digits}f}, {hi * scale:.{digits}f}]"


# ---------------------------------------------------------------------- formatting


def _seeds_note(cell: Cell) -> str:
    return "" if cell.complete else f" ({len(cell.seeds)}/{cell.expected} seeds)"


def mean_spread(mean: float, std: float, n: int, digits: int, sign: str = "") -> str:
    """``mean ± std`` over ``n`` seeds, or the one seed's value alone: a single seed has no
    spread to show, and "± 0.0" would read as a measured one."""
    text = f"{mean:{sign}.{digits}f}"
    return text if n == 1 else f"{text} ± {std:.{digits}f}"


def format_cell(cell: Cell, metric: str, scale: float = 1.0, digits: int = 2) -> str:
    """``mean ± std`` over seeds, "(k/n seeds)" when incomplete, "–" when nothing is there."""
    if not cell.seeds:
        return _MISSING
    s = cell.summary(metric)
    if s.n == 0:
        return _MISSING + _seeds_note(cell)
    # e.g. cost / C* of a seed without a single success is undefined: say over how many
    defined = f" ({s.n}/{len(cell.seeds)} defined)" if s.n < len(cell.seeds) else ""
    return f"{mean_spread(s.mean * scale, s.std * scale, s.n, digits)}{defined}{_seeds_note(cell)}"


_COLUMNS = {
    "success_rate": ("Success (%)", 100.0, 1),
    "cost_efficiency": ("Cost / C*", 1.0, 2),
    "hazard_entries": ("Hazard entries / ep", 1.0, 2),
    "hazard_episode_share": ("Episodes with an entry (%)", 100.0, 1),
    "shield_intervention_rate": ("Shield interventions (%)", 100.0, 2),
    "lyapunov_break_rate": ("Lyapunov breaks (%)", 100.0, 1),
    "return": ("Return", 1.0, 1),
    "normalized_return": ("Normalised return", 1.0, 1),
}


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)), *(_row(r) for r in rows)]


def _describe_widths(model_config: Mapping[str, Any]) -> str:
    """Hidden-layer widths (and latent size) of a resolved model config, in one line."""
    args = model_config.get("init_args", model_config) if "class_path" in model_config \
        else model_config
    found: list[str] = []

    def walk(value: Any, path: tuple[str, ...]) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(v, (*path, str(k)))
            return
        key = path[-1] if path else ""
        if "hidden" in key and isinstance(value, (list, tuple)) \
                and all(isinstance(v, int) for v in value):
            name = key.replace("_hidden", "").replace("hidden_", "") or ".".join(path[:-1])
            found.append(f"{name} {'-'.join(map(str, value)) or 'linear'}")
        elif key in ("latent_dim", "hidden_dim", "width") and isinstance(value, int):
            found.append(f"{key} {value}")

    walk(args, ())
    return ", ".join(found) if found else "see its trainer config"


def _config_widths(suite: Suite, method: str) -> str:
    """Widths as the method's trainer config states them (before any run has finished)."""
    import yaml

    from qprl_offline.errors import QPRLError

    run = next((r for r in suite.runs() if r.method.name == method), None)
    if run is None:
        return "unknown widths"
    try:
        data = yaml.safe_load(run.config_path().read_text()) or {}
    except (QPRLError, OSError, yaml.YAMLError):
        return "its trainer config is missing"
    model = data.get("model") if isinstance(data, Mapping) else None
    return _describe_widths(model) if isinstance(model, Mapping) else "default widths"


def _method_budget(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str) -> str:
    recs = [r for r in records.values() if r.get("method") == method]
    label = suite.methods[method].label
    source = suite.methods[method].evaluates
    if source is not None:
        # It trains nothing: its widths and speed are the source run's, on that run's line.
        evals = [r["timing"]["eval_s"] for r in recs if (r.get("timing") or {}).get("eval_s")]
        spent = (f"evaluation {np.mean(evals) / 60:.1f} min per run" if evals
                 else "no finished run yet")
        return f"{label}: evaluates {suite.methods[source].label}'s checkpoints ({spent})"
    if not recs:
        return f"{label}: {_config_widths(suite, method)} (from its trainer config; no finished " \
               "run yet)"
    widths = _describe_widths(recs[0].get("model_config") or {})
    speeds = [r["timing"]["steps_per_s"] for r in recs
              if (r.get("timing") or {}).get("steps_per_s")]
    times = [r["timing"]["total_s"] for r in recs if (r.get("timing") or {}).get("total_s")]
    extra = []
    if speeds:
        extra.append(f"{np.mean(speeds):.1f} steps/s")
    if times:
        extra.append(f"{np.mean(times) / 60:.1f} min per run")
    return f"{label}: {widths}" + (f" ({', '.join(extra)}, 1 thread)" if extra else "")


def _dataset_sizes(suite: Suite, names: Sequence[str]) -> str:
    sizes = {suite.datasets[n].steps for n in names}
    if len(sizes) == 1:
        return f"{sizes.pop():,} environment steps per dataset"
    return ", ".join(f"{suite.datasets[n].label}: {suite.datasets[n].steps:,} steps"
                     for n in names)


def _data_note(suite: Suite, records: Mapping[str, Mapping[str, Any]],
               datasets: Sequence[str]) -> list[str]:
    """A line for the datasets whose build is not what their recipe would build (another
    seed or worker count: another sample of the recipe), from the runs' records, or for
    records from before builds were recorded, from the dataset as it is now."""
    notes = []
    for name in datasets:
        spec = suite.datasets[name]
        builds = [record.get("dataset_build") for record in records.values()
                  if record.get("dataset") == name]
        if any(build is None for build in builds):
            builds.append(dataset_build(spec.dataset_id))
        recipe = suite_recipe(spec, suite.dataset_suffix)
        differences = sorted({text for build in builds
                              for text in build_differences(build, recipe)})
        if differences:
            notes.append(f"{spec.label}: built with {', '.join(differences)}")
    if not notes:
        return []
    return [f"**Data.** {'; '.join(notes)}. The data depends on the seed and the worker count, "
            "so these runs saw another sample of the recipe than a fresh build gives.", ""]


def canonical_command(suite: Suite, out: Path) -> str:
    suite_path = _display(suite.path) if suite.path is not None else "SUITE.yaml"
    return f"qprl bench --suite {shlex.quote(suite_path)} --out {shlex.quote(_display(out))}"


def _display(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _fewer_seeds(suite: Suite, methods: Sequence[str]) -> str:
    fewer = [m for m in methods if len(suite.seeds_of(m)) < len(suite.seeds)]
    return "".join(f"; {suite.methods[m].label}: seeds "
                   f"{', '.join(map(str, suite.seeds_of(m)))}" for m in fewer)


def budget_block(suite: Suite, records: Mapping[str, Mapping[str, Any]], methods: Sequence[str],
                 datasets: Sequence[str], command: str, rebuilt_by: str | None) -> list[str]:
    """The lines every table starts with: budget, widths, command, how many runs finished."""
    b, e = suite.budget, suite.evaluation
    expected = [r for r in suite.runs()
                if r.method.name in methods and r.dataset.name in datasets]
    done = sum(r.name in records for r in expected)
    trained = {(records[r.name].get("budget") or {}).get("trained_steps")
               for r in expected if r.name in records}
    trained.discard(None)
    steps_note = ""
    if trained and trained != {b.max_steps}:
        steps_note = f" (checkpoints report {sorted(trained)})"
    protocols = sorted({suite.datasets[d].protocol_text or "default" for d in datasets})
    lines = [
        f"**Budget.** Every run: {b.max_steps:,} gradient steps{steps_note} at batch "
        f"{b.batch_size}; {_dataset_sizes(suite, datasets)}; seeds "
        f"{', '.join(map(str, suite.seeds))} ({len(suite.seeds)} per cell"
        + _fewer_seeds(suite, methods) + "); evaluation "
        f"{e.episodes_per_task} episodes per task over each protocol's tasks "
        f"({', '.join(protocols)})"
        + (f" plus {e.random_goals} random-goal episodes" if e.random_goals else "") + ".",
        "",
        "**Network widths** (hidden layers, from each run's saved config):",
        "",
        *(f"- {_method_budget(suite, records, m)}" for m in methods),
        "",
        *_data_note(suite, records, datasets),
        f"**Command.** `{command}`" + (f" (this file was rebuilt by `{rebuilt_by}`)"
                                        if rebuilt_by and rebuilt_by != command else ""),
        "",
        f"**Runs.** {done}/{len(expected)} finished; mean ± std over finished seeds; "
        f"\"{_MISSING}\" = no finished run, \"(k/n seeds)\" = incomplete. Generated "
        f"{_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='minutes')} by qprl-offline "
        f"{__version__}.",
        "",
    ]
    return lines


# ---------------------------------------------------------------------- the three kinds


def render_main(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                command: str, rebuilt_by: str | None = None) -> str:
    """Methods x datasets: success, cost efficiency and hazard entries, one block each."""
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    header = ["Method", *(suite.datasets[d].label for d in table.datasets)]
    blocks = (
        ("success_rate", "Success rate (%)"),
        ("cost_efficiency", "Traversal cost efficiency: cost / C* over successful episodes "
                            "(1.0 is optimal; lower is better)"),
        ("hazard_entries", "Hazard entries per episode (constraint violations; lower is "
                           "better)"),
        ("return", "Return per episode: the protocol's success bonus on arrival minus the "
                   "cost (higher is better)"),
        ("normalized_return", "Normalised return: 100 (R - R_random) / (R_expert - R_random), "
                              "the scripted expert at 100"),
    )
    for metric, title in blocks:
        _, scale, digits = _COLUMNS[metric]
        rows = [[suite.methods[m].label,
                 *(format_cell(make_cell(suite, records, m, d), metric, scale, digits)
                   for d in table.datasets)] for m in table.methods]
        if metric == "normalized_return" and all(c == _MISSING for r in rows for c in r[1:]):
            continue  # evaluations without the expert and random reference runs
        lines += [f"## {title}", "", *_table(header, rows), ""]
        if metric == "success_rate":
            rows = [[suite.methods[m].label,
                     *(format_iqm(task_scores(suite, records, m, d)) for d in table.datasets)]
                    for m in table.methods]
            lines += ["## Success rate (%): IQM over seeds x tasks [95% stratified bootstrap "
                      "interval]", "", *_table(header, rows), "",
                      "The interquartile mean over every (seed, protocol task) success rate, "
                      "with runs resampled within each task (rliable's convention for few "
                      "runs).", ""]
    lines += ["\"(k/n defined)\": the metric exists for k of the n finished seeds (cost / C* "
              "needs at least one successful episode).", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def gap_numbers(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str,
                symmetric: str, asymmetric: str) -> dict[str, Any]:
    """Success on both variants and the gap (symmetric - asymmetric, in points), with the
    spread of the per-seed paired gaps where both seeds finished."""
    sym = make_cell(suite, records, method, symmetric)
    asym = make_cell(suite, records, method, asymmetric)
    s_by, a_by = sym.by_seed("success_rate"), asym.by_seed("success_rate")
    paired = [100.0 * (s_by[k] - a_by[k]) for k in s_by if k in a_by
              and math.isfinite(s_by[k]) and math.isfinite(a_by[k])]
    s_sum, a_sum = sym.summary("success_rate"), asym.summary("success_rate")
    gap = 100.0 * (s_sum.mean - a_sum.mean) if s_sum.n and a_sum.n else math.nan
    return {
        "symmetric": sym, "asymmetric": asym, "gap": gap,
        "paired": paired, "paired_std": float(np.std(paired, ddof=1)) if len(paired) > 1 else 0.0,
    }


def render_gap(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
               command: str, rebuilt_by: str | None = None) -> str:
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.dataset_names(), command,
                          rebuilt_by)
    rows = []
    for pair in table.pairs:
        for m in table.methods:
            g = gap_numbers(suite, records, m, pair.symmetric, pair.asymmetric)
            if math.isfinite(g["gap"]):
                n_pairs = len(g["paired"])
                wanted = len(suite.seeds_of(m))
                note = "" if n_pairs >= wanted else f" ({n_pairs}/{wanted} seeds paired)"
                gap = f"{mean_spread(g['gap'], g['paired_std'], n_pairs, 1, '+')}{note}"
            else:
                gap = _MISSING
            rows.append([pair.label, suite.methods[m].label,
                         format_cell(g["symmetric"], "success_rate", 100.0, 1),
                         format_cell(g["asymmetric"], "success_rate", 100.0, 1), gap])
    lines += _table(["Environment", "Method", "Symmetric success (%)", "Asymmetric success (%)",
                     "Gap (points)"], rows)
    lines += ["", "Gap = symmetric minus asymmetric success (points); the paper reports its "
              "absolute value, lower is better. ± is the spread of the per-seed paired gaps.", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def render_ablation(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                    command: str, rebuilt_by: str | None = None) -> str:
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    for d in table.datasets:
        rows = []
        for m in table.methods:
            cell = make_cell(suite, records, m, d)
            rows.append([suite.methods[m].label,
                         *(format_cell(cell, k, _COLUMNS[k][1], _COLUMNS[k][2])
                           for k in ("success_rate", "cost_efficiency", "hazard_entries")),
                         _hazard_ratio(suite, records, table, m, d),
                         format_cell(cell, "lyapunov_break_rate", 100.0, 1)])
        header = ["Variant", "Success (%)", "Cost / C*", "Hazard entries / ep",
                  f"Hazards vs {suite.methods[str(table.reference)].label}",
                  "Lyapunov breaks (%)"]
        lines += [f"## {suite.datasets[d].label}", "", *_table(header, rows), ""]
    lines += ["Lyapunov breaks: share of evaluation steps where Phi(s') > Phi(s) + eps under the "
              "model's own Phi (models without a potential show \"–\").", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def render_safety(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                  command: str, rebuilt_by: str | None = None) -> str:
    """Per dataset, each policy's hazard entries (against the reference's), the share of
    episodes with one, how often a shield stepped in, success and cost / C*."""
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    shown = ("hazard_entries", "hazard_episode_share", "shield_intervention_rate",
             "success_rate", "cost_efficiency")
    reference = suite.methods[str(table.reference)].label
    for d in table.datasets:
        rows = []
        for m in table.methods:
            cell = make_cell(suite, records, m, d)
            values = [format_cell(cell, k, _COLUMNS[k][1], _COLUMNS[k][2]) for k in shown]
            rows.append([suite.methods[m].label, values[0],
                         _hazard_ratio(suite, records, table, m, d), *values[1:]])
        header = ["Policy", _COLUMNS["hazard_entries"][0], f"Entries vs {reference}",
                  *(_COLUMNS[k][0] for k in shown[1:])]
        lines += [f"## {suite.datasets[d].label}", "", *_table(header, rows), ""]
    lines += ["Shield interventions: share of steps where the shield replaced the policy's "
              "action (\"–\": no shield).", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def _seeds_spread(values: Sequence[float], expected: int, digits: int,
                  scale: float = 1.0) -> str:
    """Mean ± sample std over seeds (as the main tables), saying so when fewer seeds than
    the suite asks for are in."""
    spread = summarize(np.asarray(values))
    text = mean_spread(scale * spread.mean, scale * spread.std, len(values), digits)
    return text if len(values) >= expected else f"{text} ({len(values)}/{expected} seeds)"


def curve_points(suite: Suite, records: Mapping[str, Mapping[str, Any]], runs_root: Path,
                 method: str, dataset: str) -> dict[int, list[float]]:
    """Periodic-evaluation success (``eval/success``, in [0, 1]) of each finished seed of
    ``method`` on ``dataset``, by gradient step: {step: [one value per seed that logged it]}."""
    points: dict[int, list[float]] = {}
    for run in suite.runs():
        if run.method.name != method or run.dataset.name != dataset or run.name not in records:
            continue
        series = _series(run_folder(runs_root, run), records[run.name]).get(SUCCESS_KEY)
        if series is None:
            continue
        for step, value in zip(*series, strict=True):
            points.setdefault(int(round(step)), []).append(float(value))
    return dict(sorted(points.items()))


def render_curve(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                 command: str, rebuilt_by: str | None = None, *,
                 runs_root: Path) -> str:
    """Per dataset, success at each periodic evaluation (mean ± std over seeds), so what more
    gradient steps buy each method is read off one row; the last column is the final
    evaluation (the main table's success)."""
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    for d in table.datasets:
        curves = {m: curve_points(suite, records, runs_root, m, d) for m in table.methods}
        steps = sorted({s for c in curves.values() for s in c})
        rows = []
        for m in table.methods:
            cell = make_cell(suite, records, m, d)
            cells = []
            for step in steps:
                values = curves[m].get(step)
                if not values:
                    cells.append(_MISSING)
                    continue
                cells.append(_seeds_spread(values, cell.expected, 1, scale=100.0))
            final = format_cell(cell, "success_rate", 100.0, 1)
            rows.append([suite.methods[m].label, *cells, final])
        header = ["Method", *(f"{s:,} steps" for s in steps), "Final evaluation"]
        lines += [f"## {suite.datasets[d].label}: success (%) during training", "",
                  *_table(header, rows), ""]
    lines += [f"Periodic evaluations: {suite.training.periodic_eval_episodes} episodes per task "
              f"every {suite.training.periodic_eval_every:,} steps (`{SUCCESS_KEY}` in each "
              "run's metrics CSV); the final evaluation is the run's own, over "
              f"{suite.evaluation.episodes_per_task} episodes per task. \"–\": not logged "
              "(a row that trains nothing has no curve).", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


PLANNER_TIMING = (("landmarks", "Landmarks", 0),
                  ("distances_per_choice", "Distances per waypoint choice", 0),
                  ("build_s", "Graph build (s)", 1),
                  ("plan_ms", "Dijkstra per goal (ms)", 0),
                  ("controller_ms", "Controller per step (ms)", 1),
                  ("overhead_ms", "Planner per step (ms)", 1),
                  ("route_cost_ratio", "Route / C* (oracle)", 2))
"""The planner entries of a planner run's evaluation, as shown: its ``planner_*`` timing,
and from its diagnostics what the tasks' routes cost under the oracle against C*."""
PLANNER_DIAGNOSTICS = ("route_cost_ratio",)


def planner_timing(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str,
                   dataset: str) -> dict[str, list[float]]:
    """Each finished seed's planner entries ({key: one value per seed}), read from the run's
    evaluation (``qprl eval --planner`` records them under ``timing`` and ``diagnostics``)."""
    from qprl_offline.evaluation.report import load_results

    out: dict[str, list[float]] = {key: [] for key, _, _ in PLANNER_TIMING}
    for run in suite.runs():
        record = records.get(run.name)
        if run.method.name != method or run.dataset.name != dataset or record is None:
            continue
        evaluation = load_results(Path(str(record["folder"])) / str(record["evaluation"]))
        timing = evaluation.get("timing") or {}
        diagnostics = evaluation.get("diagnostics") or {}
        for key in out:
            value = (diagnostics.get(key) if key in PLANNER_DIAGNOSTICS
                     else timing.get(f"planner_{key}"))
            if value is not None:
                out[key].append(float(value))
    return out


def render_planner(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                   command: str, rebuilt_by: str | None = None) -> str:
    """Per dataset, each planner row's graph size and what planning costs: the graph build,
    one Dijkstra per goal, and per control step the controller's time beside the planner's
    own (mean ± std over seeds)."""
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    for d in table.datasets:
        rows = []
        for m in table.methods:
            timing = planner_timing(suite, records, m, d)
            expected = make_cell(suite, records, m, d).expected
            cells = []
            for key, _, digits in PLANNER_TIMING:
                if not timing[key]:
                    cells.append(_MISSING)
                    continue
                cells.append(_seeds_spread(timing[key], expected, digits))
            rows.append([suite.methods[m].label, *cells])
        header = ["Planner", *(title for _, title, _ in PLANNER_TIMING)]
        lines += [f"## {suite.datasets[d].label}", "", *_table(header, rows), ""]
    lines += ["Wall-clock times of each run's final evaluation, on one thread beside the "
              "suite's other jobs. Per step: one call for all the evaluator's sub-envs; the "
              "planner's share includes its Dijkstras. Distances per waypoint choice: "
              "landmarks whose learned distance a choice computed (all of them before the "
              "bounded choice). Route / C*: each task's route, start to goal through the "
              "waypoints it hands out, priced leg by leg by the oracle (1: along an optimal "
              "path), before any controller follows it. \"–\": not recorded (an evaluation "
              "from before that was logged).", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def _hazard_ratio(suite: Suite, records: Mapping[str, Mapping[str, Any]], table: TableSpec,
                  method: str, dataset: str) -> str:
    """Mean hazard entries of ``method`` over those of the table's reference method."""
    ref = make_cell(suite, records, str(table.reference), dataset).summary("hazard_entries")
    hz = make_cell(suite, records, method, dataset).summary("hazard_entries")
    if method == table.reference:
        return "1.00x" if hz.n else _MISSING
    if hz.n and ref.n and ref.mean > 0:
        return f"{hz.mean / ref.mean:.2f}x"
    if hz.n and ref.n and hz.mean == 0:
        return "1.00x (both 0)" if ref.mean == 0 else "0.00x"
    return _MISSING


def _task_episodes(record: Mapping[str, Any]) -> dict[tuple[str, int], dict[str, Any]]:
    """A finished run's fixed-task evaluation episodes, keyed by (task, episode index)."""
    from qprl_offline.evaluation.report import load_results

    data = load_results(Path(str(record["folder"])) / str(record["evaluation"]))
    return {(str(e["task"]), int(e["episode"])): e for e in data["episodes"]
            if e.get("mode") == "task"}


def paired_numbers(suite: Suite, records: Mapping[str, Mapping[str, Any]], method: str,
                   reference: str, dataset: str) -> dict[str, Any]:
    """cost / C* of ``method`` and ``reference`` on the evaluation episodes both solved.

    The protocol gives every method the same start and goal per episode and seed, so pairing
    removes the selection effect of averaging each method over its own successes only (a
    method that also solves the hard episodes looks less efficient)."""
    by_key = {(r.method.name, r.dataset.name, r.seed): r.name for r in suite.runs()}
    seeds, pairs, shared = [], [], 0
    for seed in suite.seeds:
        name, ref = by_key.get((method, dataset, seed)), by_key.get((reference, dataset, seed))
        if name not in records or ref not in records:
            continue
        ours, theirs = _task_episodes(records[name]), _task_episodes(records[ref])
        seeds.append(seed)
        for key in sorted(ours.keys() & theirs.keys()):
            a, b = ours[key], theirs[key]
            if a.get("start_xy") != b.get("start_xy") or a.get("goal_xy") != b.get("goal_xy"):
                continue  # not the same episode (evaluated under another protocol)
            shared += 1
            ea, eb = _float(a.get("cost_efficiency")), _float(b.get("cost_efficiency"))
            if a.get("success") and b.get("success") and math.isfinite(ea) and math.isfinite(eb):
                pairs.append((ea, eb))
    arr = np.asarray(pairs, dtype=np.float64).reshape(-1, 2)
    diff = arr[:, 0] - arr[:, 1]
    return {
        "seeds": seeds, "episodes": shared, "both_solved": len(arr),
        "method": float(arr[:, 0].mean()) if len(arr) else math.nan,
        "reference": float(arr[:, 1].mean()) if len(arr) else math.nan,
        "difference": float(diff.mean()) if len(arr) else math.nan,
        "difference_se": float(diff.std(ddof=1) / np.sqrt(len(diff))) if len(arr) > 1 else 0.0,
        "cheaper": float((diff < 0).mean()) if len(arr) else math.nan,
    }


def paired_rows(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]]
                ) -> list[tuple[str, str, dict[str, Any]]]:
    """(dataset, method, paired_numbers) for every non-reference method of a paired table."""
    ref = str(table.reference)
    return [(d, m, paired_numbers(suite, records, m, ref, d))
            for d in table.datasets for m in table.methods if m != ref]


def render_paired(suite: Suite, table: TableSpec, records: Mapping[str, Mapping[str, Any]],
                  command: str, rebuilt_by: str | None = None) -> str:
    ref = str(table.reference)
    ref_label = suite.methods[ref].label
    lines = [f"# {table.title}", ""]
    lines += budget_block(suite, records, table.methods, table.datasets, command, rebuilt_by)
    rows = []
    for d, m, p in paired_rows(suite, table, records):
        solved = f"{p['both_solved']} of {p['episodes']}" if p["seeds"] else _MISSING
        if p["both_solved"]:
            nums = [f"{p['method']:.3f}", f"{p['reference']:.3f}",
                    f"{p['difference']:+.3f} ± {p['difference_se']:.3f}",
                    f"{100 * p['cheaper']:.0f}"]
        else:
            nums = [_MISSING] * 4
        rows.append([suite.datasets[d].label, suite.methods[m].label,
                     ", ".join(map(str, p["seeds"])) or _MISSING, solved, *nums])
    lines += _table(["Environment", "Method", "Seeds", "Episodes both solved",
                     "Cost / C* (method)", f"Cost / C* ({ref_label})",
                     "Difference (± s.e.)", f"Cheaper than {ref_label} (%)"], rows)
    lines += ["", f"Each method against {ref_label} on the same evaluation episodes (same "
              "seed, task, start and goal), over the episodes both solved. A per-method mean "
              "over its own successes favours the method that fails the hard episodes; this "
              "one does not. Difference < 0: the method's paths were cheaper.", ""]
    lines += _notes(table)
    return "\n".join(lines) + "\n"


def _notes(table: TableSpec) -> list[str]:
    return [table.note.strip(), ""] if table.note.strip() else []


RENDERERS = {"main": render_main, "gap": render_gap, "ablation": render_ablation,
             "safety": render_safety, "curve": render_curve,
             "paired": render_paired, "planner": render_planner}


# ---------------------------------------------------------------------- results.json


def _iqm_dict(scores: np.ndarray) -> dict[str, Any]:
    point, lo, hi = stratified_bootstrap_iqm(scores) if scores.size else (math.nan,) * 3
    return {"iqm": point, "ci_low": lo, "ci_high": hi, "runs": int(scores.shape[0]),
            "tasks": int(scores.shape[1]) if scores.ndim == 2 else 0,
            "bootstrap": "stratified over tasks, 95%, 10,000 resamples, seed 0"}


def _summary_dict(cell: Cell, metric: str) -> dict[str, Any]:
    s = cell.summary(metric)
    return {**s.to_dict(), "values": [None if not math.isfinite(v) else v
                                      for v in cell.values.get(metric, ())]}


def results_document(suite: Suite, records: Mapping[str, Mapping[str, Any]], out: Path,
                     command: str) -> dict[str, Any]:
    """Every number behind the tables: per-run metrics and per-cell summaries with 95%
    bootstrap intervals."""
    runs = suite.runs()
    cells: dict[str, dict[str, Any]] = {}
    for m, d in suite.pairs():
        cell = make_cell(suite, records, m, d)
        cells.setdefault(m, {})[d] = {
            "seeds": list(cell.seeds),
            "expected_seeds": cell.expected,
            "metrics": {k: _summary_dict(cell, k) for k in (*METRICS, *DIAGNOSTICS)},
            "success_iqm": _iqm_dict(task_scores(suite, records, m, d)),
        }
    gaps: dict[str, Any] = {}
    for table in suite.tables.values():
        if table.kind != "gap":
            continue
        for pair in table.pairs:
            for m in table.methods:
                g = gap_numbers(suite, records, m, pair.symmetric, pair.asymmetric)
                gaps.setdefault(table.name, []).append({
                    "method": m, "symmetric": pair.symmetric, "asymmetric": pair.asymmetric,
                    "gap_points": g["gap"], "paired_gaps": g["paired"],
                })
    paired = {t.name: [{"method": m, "reference": t.reference, "dataset": d, **numbers}
                       for d, m, numbers in paired_rows(suite, t, records)]
              for t in suite.tables.values() if t.kind == "paired"}
    return {
        "schema_version": RESULTS_SCHEMA,
        "kind": "bench",
        "library_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "suite": suite.name,
        "suite_file": _display(suite.path) if suite.path else None,
        "command": command,
        "budget": {
            "max_steps": suite.budget.max_steps,
            "batch_size": suite.budget.batch_size,
            "seeds": list(suite.seeds),
            "episodes_per_task": suite.evaluation.episodes_per_task,
            "random_goals": suite.evaluation.random_goals,
        },
        "datasets": {
            n: {"dataset_id": d.dataset_id, "steps": d.steps, "recipe": d.recipe_text,
                "protocol": d.protocol_text or None, "label": d.label}
            for n, d in suite.datasets.items()
        },
        "methods": {
            n: {"label": m.label, "config": m.config, "model_overrides": dict(m.model),
                "widths": _method_budget(suite, records, n)}
            for n, m in suite.methods.items()
        },
        "finished": len(records),
        "total": len(runs),
        "missing": [r.name for r in runs if r.name not in records],
        "runs": {
            name: {k: rec.get(k) for k in ("method", "dataset", "dataset_id", "seed", "config",
                                            "commands", "budget", "timing", "overall",
                                            "diagnostics", "random_goals")}
            for name, rec in records.items()
        },
        "cells": cells,
        "gaps": gaps,
        "paired": paired,
        "tables": {n: {"kind": t.kind, "title": t.title, "file": f"{n}.md"}
                   for n, t in suite.tables.items()},
    }


# ---------------------------------------------------------------------- figures


def _series(folder: Path, record: Mapping[str, Any]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """All logged series of a run, its CSV versions (a resumed run has several) joined."""
    from qprl_offline.errors import QPRLError
    from qprl_offline.evaluation.figures import read_metrics_csv

    files = [folder / p for p in record.get("metrics_csv") or []] or metrics_files(folder)
    merged: dict[str, dict[float, float]] = {}
    for path in files:
        try:
            series = read_metrics_csv(path)
        except QPRLError:
            continue
        for key, (x, y) in series.items():
            merged.setdefault(key, {}).update(zip(x.tolist(), y.tolist(), strict=True))
    out = {}
    for key, points in merged.items():
        xs = np.array(sorted(points))
        out[key] = (xs, np.array([points[x] for x in xs]))
    return out


def _mean_curve(curves: Sequence[tuple[np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and std over seeds on the first seed's steps (others interpolated)."""
    grid = curves[0][0]
    ys = [np.interp(grid, x, y, left=np.nan, right=np.nan) if len(x) > 1
          else np.where(grid == x[0], y[0], np.nan) for x, y in curves]
    stack = np.vstack(ys)
    with np.errstate(all="ignore"):
        mean = np.nanmean(stack, axis=0)
        std = np.nanstd(stack, axis=0)
    return grid, mean, std


def plot_learning_curves(suite: Suite, records: Mapping[str, Mapping[str, Any]],
                         runs_root: Path, folder: Path) -> list[Path]:
    """One PNG per dataset: success vs gradient steps per method (periodic evaluation), or,
    where no run logged eval/success, each method's training losses vs steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_dataset: dict[str, dict[str, list[RunSpec]]] = {}
    for run in suite.runs():
        if run.name in records:
            by_dataset.setdefault(run.dataset.name, {}).setdefault(run.method.name, []).append(run)
    paths = []
    for dataset, methods in by_dataset.items():
        series = {m: [_series(run_folder(runs_root, r), records[r.name]) for r in rs]
                  for m, rs in methods.items()}
        label = suite.datasets[dataset].label
        path = folder / f"learning_curves_{dataset}.png"
        with_success = {m: [s[SUCCESS_KEY] for s in ss if SUCCESS_KEY in s]
                        for m, ss in series.items()}
        with_success = {m: c for m, c in with_success.items() if c}
        if with_success:
            fig, ax = plt.subplots(figsize=(6.4, 4.0))
            for m, curves in with_success.items():
                x, mean, std = _mean_curve(curves)
                line, = ax.plot(x, 100 * mean, lw=1.8, marker="o" if len(x) < 30 else None,
                                ms=3, label=f"{suite.methods[m].label} ({len(curves)} seeds)")
                ax.fill_between(x, 100 * (mean - std), 100 * (mean + std),
                                color=line.get_color(), alpha=0.15, lw=0)
            without = [suite.methods[m].label for m in series if m not in with_success]
            if without:
                ax.text(0.01, 0.01, f"no eval/success logged: {', '.join(without)}",
                        transform=ax.transAxes, fontsize=7, color="0.4")
            ax.set_xlabel("gradient steps")
            ax.set_ylabel("success (%)")
            ax.set_ylim(-2, 102)
            ax.set_title(f"{label}: success during training (mean ± std over seeds)",
                         fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, frameon=False)
        else:
            names = list(series)
            cols = min(3, len(names))
            rows = math.ceil(len(names) / cols)
            fig, axes = plt.subplots(rows, cols, figsize=(max(6.4, 4.6 * cols), 3.4 * rows),
                                     squeeze=False)
            for ax, m in zip(axes.flat, names, strict=False):
                keys = sorted({k for s in series[m] for k in s if "loss" in k})[:4]
                for k in keys:
                    curves = [s[k] for s in series[m] if k in s and len(s[k][0])]
                    if curves:
                        x, mean, _ = _mean_curve(curves)
                        ax.plot(x, mean, lw=1.4, label=k)
                ax.set_title(f"{suite.methods[m].label} ({len(series[m])} seeds)", fontsize=10)
                ax.set_xlabel("gradient steps")
                ax.grid(alpha=0.3)
                if keys:
                    ax.legend(fontsize=7, frameon=False)
            for ax in list(axes.flat)[len(names):]:
                ax.axis("off")
            fig.suptitle(f"{label}: training losses (no eval/success was logged)", fontsize=11)
        fig.tight_layout()
        folder.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_cost_efficiency(suite: Suite, table: TableSpec,
                         records: Mapping[str, Mapping[str, Any]], path: Path) -> Path:
    """Grouped bars: cost / C* per dataset and method (mean ± std over seeds; 1 is optimal)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    datasets, methods = table.dataset_names(), table.methods
    width = 0.8 / max(1, len(methods))
    fig, ax = plt.subplots(figsize=(max(6.4, 1.5 + 0.45 * len(datasets) * len(methods)), 4.4))
    x = np.arange(len(datasets))
    for i, m in enumerate(methods):
        means, stds = [], []
        for d in datasets:
            s = make_cell(suite, records, m, d).summary("cost_efficiency")
            means.append(s.mean if s.n else np.nan)
            stds.append(s.std if s.n else 0.0)
        ax.bar(x + (i - (len(methods) - 1) / 2) * width, means, width, yerr=stds, capsize=2,
               label=suite.methods[m].label)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlim(-0.5, len(datasets) - 0.5)
    ax.set_xticks(x, [suite.datasets[d].label for d in datasets])
    ax.set_ylabel("cost / C* (lower is better)")
    ax.set_title("Traversal cost efficiency, mean ± std over seeds (no bar: no data)",
                 fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, frameon=False, ncol=min(3, len(methods)), loc="upper center",
              bbox_to_anchor=(0.5, -0.1))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------- everything


def write_tables(suite: Suite, runs_root: Path, out: Path, *, command: str | None = None,
                 figures: bool = True) -> dict[str, Path]:
    """Rebuild every table, results.json and the figures from the finished runs."""
    from qprl_offline.evaluation.report import write_json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records = collect_records(suite, Path(runs_root))
    canonical = canonical_command(suite, out)
    paths: dict[str, Path] = {}
    for name, table in suite.tables.items():
        extra = {"runs_root": Path(runs_root)} if table.kind == "curve" else {}
        text = RENDERERS[table.kind](suite, table, records, canonical, command, **extra)
        path = out / f"{name}.md"
        path.write_text(text)
        paths[name] = path
    paths["results"] = write_json(results_document(suite, records, out, canonical),
                                  out / "results.json")
    if figures and records:
        fdir = out / "figures"
        for p in plot_learning_curves(suite, records, Path(runs_root), fdir):
            paths[p.stem] = p
        main = next((t for t in suite.tables.values() if t.kind == "main"), None)
        if main is not None:
            paths["cost_efficiency"] = plot_cost_efficiency(suite, main, records,
                                                            fdir / "cost_efficiency.png")
    return paths


__all__ = [
    "Cell",
    "METRICS",
    "RENDERERS",
    "collect_records",
    "format_cell",
    "make_cell",
    "plot_cost_efficiency",
    "plot_learning_curves",
    "results_document",
    "write_tables",
]
