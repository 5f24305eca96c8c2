"""Run a benchmark suite: build missing datasets, train and evaluate every run, keep the results.

Each run trains through the ``qprl fit`` CLI in a subprocess of its own, single-threaded
(``OMP_NUM_THREADS=1``), with the method's trainer config followed by a generated override file
that applies the suite's budget and redirects logs and checkpoints into the run's folder; then
``qprl eval`` evaluates its last checkpoint in another subprocess. ``jobs`` runs go side by side
(on this 2-core CPU two single-threaded trainings beat one two-threaded one). Processes, not
threads, do the work; the threads here only wait on them.

A run is finished when ``runs/<suite>/<run>/results.json`` exists and carries the run's current
fingerprint (a hash of everything that decides its numbers), so a second invocation skips it,
and a changed budget reruns it instead of mixing budgets in one table. A crashed run writes
``failed.json`` with the tail of its log, is reported, and does not stop the others; the next
invocation retries it, resuming from its last checkpoint.
"""

from __future__ import annotations

import concurrent.futures as cf
import fnmatch
import json
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from qprl_offline.bench import tables
from qprl_offline.bench.commands import (
    TIMING_FILE,
    checkpoint_interval,
    eval_args,
    fit_args,
    fit_overrides,
    shown,
)
from qprl_offline.bench.store import RECORD_FILE, metrics_files, read_record, run_folder
from qprl_offline.bench.suite import (
    RunSpec,
    Suite,
    build_differences,
    dataset_build,
    suite_recipe,
)
from qprl_offline.bench.timer import TrainTimer
from qprl_offline.errors import QPRLError
from qprl_offline.version import __version__

"""A finished run's record, written last (its presence marks the run done)."""
FAILED_FILE = "failed.json"
SPEC_FILE = "run.json"
OVERRIDES_FILE = "bench-overrides.yaml"
RECORD_SCHEMA = 1
"""Version of the run record's keys (RECORD_KEYS)."""
RECORD_KEYS = ("schema_version", "kind", "library_version", "created", "suite", "run", "method",
               "dataset", "dataset_id", "dataset_build", "seed", "fingerprint", "spec", "config",
               "commands", "budget", "model_config", "timing", "evaluation", "metrics_csv",
               "overall", "tasks", "random_goals", "diagnostics")

_BOOT = "import sys; from qprl_offline.cli import main; sys.exit(main(sys.argv[1:]))"
"""Runs ``qprl ARGS`` with this interpreter (the package has no ``__main__`` module)."""
_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
_LOG_TAIL_LINES = 25


@dataclass(frozen=True)
class RunnerOptions:
    """How the suite is executed (none of this changes the numbers)."""

    jobs: int = 2
    """Runs side by side, each one single-threaded process."""
    threads_per_job: int = 1
    """Torch / BLAS threads of each run (OMP_NUM_THREADS)."""
    heartbeat_s: float = 60.0
    """Seconds between progress lines while runs are in flight."""
    rebuild_datasets: bool = False
    """Rebuild the suite's datasets even if they exist (e.g. at another size)."""
    tables_after_each_run: bool = True
    """Rebuild the tables whenever a run finishes, so they are current at any moment."""
    python: str = sys.executable
    """Interpreter that runs ``qprl fit`` / ``qprl eval``."""


@dataclass
class RunState:
    """Where one run stands before the runner starts."""

    run: RunSpec
    folder: Path
    status: str
    """done (current record), stale (record of another spec), failed, partial (a checkpoint,
    no record), todo."""
    record: dict[str, Any] | None = None


@dataclass
class Outcome:
    """What happened to one run in this invocation."""

    run: RunSpec
    ok: bool
    seconds: float
    record: dict[str, Any] | None = None
    stage: str = ""
    """Where it failed: train or eval."""
    message: str = ""
    folder: Path | None = None
    """The run's folder (its logs and failed.json)."""
    log_tail: str = ""
    """The last lines of the failing stage's log."""


@dataclass
class BenchReport:
    """What an invocation did (``qprl bench`` prints it and returns 1 if any run failed)."""

    states: list[RunState]
    outcomes: list[Outcome] = field(default_factory=list)
    built: list[str] = field(default_factory=list)
    tables: dict[str, Path] = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def failed(self) -> list[Outcome]:
        return [o for o in self.outcomes if not o.ok]


# ---------------------------------------------------------------------- planning


def select_runs(runs: Sequence[RunSpec], only: str | None) -> list[RunSpec]:
    """Runs whose name matches one of the comma-separated glob patterns (all when None).

    A pattern without wildcards matches as a substring, so ``--only qrl`` picks every QRL run
    and ``--only medium-asym`` every run on that dataset.
    """
    if not only:
        return list(runs)
    patterns = [p.strip() for p in only.split(",") if p.strip()]
    chosen = [
        r for r in runs
        if any(fnmatch.fnmatchcase(r.name, p if any(c in p for c in "*?[") else f"*{p}*")
               for p in patterns)
    ]
    if not chosen:
        names = ", ".join(r.name for r in runs[:6])
        raise QPRLError(
            f"--only {only!r} matches no run of this suite. Run names are "
            f"METHOD-DATASET-sSEED, e.g. {names}{', ...' if len(runs) > 6 else ''}; patterns "
            "are comma-separated globs (or substrings)."
        )
    return chosen



def plan(suite: Suite, runs_root: Path, only: str | None = None) -> list[RunState]:
    """The selected runs with their status, without touching anything."""
    states = []
    for run in select_runs(suite.runs(), only):
        folder = run_folder(runs_root, run)
        record = read_record(folder)
        if record is not None and record.get("fingerprint") == run.fingerprint:
            status = "done"
        elif record is not None:
            status = "stale"
        elif (folder / FAILED_FILE).is_file():
            status = "failed"
        elif (folder / "checkpoints" / "last.ckpt").is_file():
            status = "partial"
        else:
            status = "todo"
        states.append(RunState(run, folder, status, record))
    return states


# ---------------------------------------------------------------------- datasets


def _dataset_steps(dataset_id: str) -> int | None:
    from qprl_offline.data.storage import load_dataset
    from qprl_offline.paths import dataset_dir

    if not dataset_dir(dataset_id).exists():
        return None
    return int(load_dataset(dataset_id).total_steps)


def ensure_datasets(
    suite: Suite,
    runs: Iterable[RunSpec],
    *,
    rebuild: bool = False,
    dry_run: bool = False,
    log: Callable[[str], None] = print,
) -> list[str]:
    """Build the datasets the runs need (a recipe builds its raw and relabelled ids at once).

    An existing dataset of another size than the suite's is an error (its numbers would be
    mislabelled) unless ``rebuild``; use the suite's dataset_suffix to keep sizes apart.
    """
    from qprl_offline.data.collect import build_dataset

    needed = {r.dataset.name: r.dataset for r in runs}
    groups: dict[Path, list[Any]] = {}
    for ds in needed.values():
        groups.setdefault(ds.recipe, []).append(ds)
    built: list[str] = []
    for recipe_path, members in groups.items():
        sizes = {ds.steps for ds in members}
        if len(sizes) > 1:
            raise QPRLError(
                f"Datasets {[d.name for d in members]} come from one recipe ({recipe_path}) but "
                f"ask for different sizes {sorted(sizes)}; one build makes all of them, so give "
                "them the same 'steps'."
            )
        recipe = suite_recipe(members[0], suite.dataset_suffix)
        outputs = [recipe.dataset_id, *(e.dataset_id for e in recipe.relabel)]
        existing = {i: _dataset_steps(i) for i in outputs}
        wanted = [ds.dataset_id for ds in members]
        wrong = {i: n for i, n in existing.items() if n is not None and n != recipe.total_steps}
        if wrong and not rebuild:
            listing = ", ".join(f"{i} ({n} steps)" for i, n in wrong.items())
            raise QPRLError(
                f"The suite wants {recipe.total_steps} steps from recipe {recipe_path.name}, but "
                f"{listing} already exist at another size. Pass --rebuild-datasets to rebuild "
                "them at the suite's size, or set a dataset_suffix in the suite so its datasets "
                "get ids of their own."
            )
        if not rebuild and all(existing[i] is not None for i in wanted):
            log(f"datasets: reusing {', '.join(wanted)} ({recipe.total_steps} steps)")
            for dataset_id in wanted:
                differences = build_differences(dataset_build(dataset_id), recipe)
                if differences:
                    log(f"datasets: note: {dataset_id} was built with {', '.join(differences)}; "
                        "the data depends on both, so it is another sample of this recipe than "
                        "a fresh build. Its runs record this and the tables say so; "
                        "--rebuild-datasets rebuilds it as the recipe says.")
            continue
        if dry_run:
            log(f"datasets: would build {', '.join(outputs)} from {recipe_path} "
                f"({recipe.total_steps} steps)")
            continue
        log(f"datasets: building {', '.join(outputs)} from {recipe_path} "
            f"({recipe.total_steps} steps)")
        info = build_dataset(recipe, force=True, progress=False)
        log(f"datasets: built {info['dataset_id']} ({info['episodes']} episodes, "
            f"{info['steps']} steps) in {info['seconds']:.0f} s; relabelled "
            f"{', '.join(info['relabelled'])}")
        built += outputs
    return built


# ---------------------------------------------------------------------- one run


def _saved_config(folder: Path) -> dict[str, Any]:
    found = sorted((Path(folder) / "csv").glob("version_*/config.yaml"),
                   key=lambda p: int(p.parent.name.split("_")[-1]))
    if not found:
        return {}
    try:
        return yaml.safe_load(found[-1].read_text()) or {}
    except yaml.YAMLError:
        return {}


def _init_args(section: Any) -> dict[str, Any]:
    """A saved config section's arguments, whether given by class_path or directly."""
    if not isinstance(section, Mapping):
        return {}
    if "class_path" in section:
        return dict(section.get("init_args") or {})
    return dict(section)


def _global_step(ckpt: Path) -> int | None:
    import torch

    try:
        payload = torch.load(ckpt, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - any unreadable checkpoint is simply "unknown"
        return None
    step = payload.get("global_step") if isinstance(payload, dict) else None
    return int(step) if step is not None else None


class _Processes:
    """The live subprocesses, so an interrupt can stop them all."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._live: set[subprocess.Popen[bytes]] = set()
        self.stopping = threading.Event()

    def run(self, argv: Sequence[str], log: Path, env: Mapping[str, str]) -> int:
        if self.stopping.is_set():
            return -1
        with log.open("ab") as fh:
            fh.write(f"\n$ {shlex.join(argv)}\n".encode())
            fh.flush()
            proc = subprocess.Popen(list(argv), stdout=fh, stderr=subprocess.STDOUT,
                                    env=dict(env))
            with self._lock:
                self._live.add(proc)
            try:
                return proc.wait()
            finally:
                with self._lock:
                    self._live.discard(proc)

    def stop(self) -> None:
        self.stopping.set()
        with self._lock:
            live = list(self._live)
        for proc in live:
            proc.terminate()
        for proc in live:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()


def _env(options: RunnerOptions) -> dict[str, str]:
    env = dict(os.environ)
    for var in _THREAD_VARS:
        env[var] = str(options.threads_per_job)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def _tail(path: Path, lines: int = _LOG_TAIL_LINES) -> str:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    return "\n".join(text.rstrip().splitlines()[-lines:])


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write atomically: a reader never sees half a file (the record marks completion)."""
    from qprl_offline.evaluation.report import write_json

    tmp = path.with_name(path.name + ".tmp")
    write_json(data, tmp)
    tmp.replace(path)


def execute_run(state: RunState, suite: Suite, options: RunnerOptions,
                procs: _Processes) -> Outcome:
    """Train (or resume) and evaluate one run; never raises for a failing run."""
    run, folder = state.run, state.folder
    start = time.perf_counter()
    try:
        outcome = _execute(run, folder, suite, options, procs, start)
        if not outcome.ok and procs.stopping.is_set():
            # stopped by the user, not broken: no failed.json, it resumes next time
            (folder / FAILED_FILE).unlink(missing_ok=True)
            return Outcome(run, ok=False, seconds=outcome.seconds, stage="interrupted",
                           message="stopped by an interrupt")
        return outcome
    except QPRLError as err:
        message = str(err)
    except Exception as err:  # noqa: BLE001 - one broken run must not stop the suite
        message = f"{type(err).__name__}: {err}"
    return _fail(run, folder, "setup", message, time.perf_counter() - start)


def _fail(run: RunSpec, folder: Path, stage: str, message: str, seconds: float,
          log: Path | None = None) -> Outcome:
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(folder / FAILED_FILE, {
        "run": run.name, "stage": stage, "message": message, "fingerprint": run.fingerprint,
        "log": str(log) if log else None, "tail": _tail(log) if log else "",
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    })
    return Outcome(run, ok=False, seconds=seconds, stage=stage, message=message, folder=folder,
                   log_tail=_tail(log, 3) if log else "")


def _execute(run: RunSpec, folder: Path, suite: Suite, options: RunnerOptions,
             procs: _Processes, start: float) -> Outcome:
    for needed in run.dependencies:
        there = folder.parent / needed.name
        record = read_record(there)
        if record is None or record.get("fingerprint") != needed.fingerprint:
            role = ("it evaluates" if needed is run.source
                    else "whose checkpoint follows its route" if needed is run.controller
                    else "whose Q_c shields it")
            return _fail(run, folder, "setup",
                         f"the run {role}, {needed.name}, has not finished (it has no "
                         f"current results.json in {there}); run it first, or select both "
                         "with --only", time.perf_counter() - start)
    if run.source is not None:
        source = folder.parent / run.source.name
        _prepare(run, folder)
        return _evaluate(run, folder, source, suite, options, procs, start, train_s=0.0,
                         resumed_from=None, args=None)
    config = run.config_path()
    _prepare(run, folder)
    overrides_path = folder / OVERRIDES_FILE
    overrides_path.write_text(yaml.safe_dump(fit_overrides(suite, run, folder, config),
                                             sort_keys=False))
    env = _env(options)
    ckpt = folder / "checkpoints" / "last.ckpt"
    resumed_from = _global_step(ckpt) if ckpt.is_file() else None
    args = fit_args(config, overrides_path, run.seed, ckpt if resumed_from is not None else None)
    train_log = folder / "train.log"
    t0 = time.perf_counter()
    if resumed_from is None or resumed_from < run.budget.max_steps:
        code = procs.run([options.python, "-c", _BOOT, *args], train_log, env)
        if code != 0 and resumed_from is not None and not procs.stopping.is_set():
            # A resume that fails (a checkpoint the CLI cannot read back, say) costs only the
            # partial run: start it again from scratch rather than give up on it.
            with train_log.open("a") as fh:
                fh.write(f"\n[bench] resuming from step {resumed_from} failed (status {code}); "
                         "training again from scratch\n")
            for leftover in ("checkpoints", "csv"):
                shutil.rmtree(folder / leftover, ignore_errors=True)
            (folder / TIMING_FILE).unlink(missing_ok=True)
            resumed_from = None
            args = fit_args(config, overrides_path, run.seed, None)
            code = procs.run([options.python, "-c", _BOOT, *args], train_log, env)
        if code != 0:
            return _fail(run, folder, "train", f"qprl fit exited with status {code}",
                         time.perf_counter() - start, train_log)
    train_s = time.perf_counter() - t0
    if not ckpt.is_file():
        return _fail(run, folder, "train", f"training wrote no {ckpt}",
                     time.perf_counter() - start, train_log)
    trained = _global_step(ckpt)
    if trained is not None and trained < run.budget.max_steps:
        return _fail(run, folder, "train",
                     f"the last checkpoint is at step {trained}, short of the budget's "
                     f"{run.budget.max_steps}", time.perf_counter() - start, train_log)
    loop = _read_json(folder / TIMING_FILE)
    batches, first = loop.get("steps"), loop.get("first_step")
    if isinstance(batches, int) and isinstance(first, int) and trained is not None \
            and batches != trained - first:
        return _fail(run, folder, "train",
                     f"the learner ran {batches} training batches but counted {trained - first} "
                     "steps (Lightning's global_step), so trainer.max_steps is not its gradient "
                     "step budget; make global_step count one per batch (one optimizer.step per "
                     "training step)", time.perf_counter() - start, train_log)
    if not run.method.policy:
        return _finished(run, folder, start, _record(
            run, folder, folder, suite, options, start, train_s=train_s, eval_s=0.0,
            resumed_from=resumed_from, args=args, eargs=None, result={}))
    return _evaluate(run, folder, folder, suite, options, procs, start, train_s=train_s,
                     resumed_from=resumed_from, args=args)


def _prepare(run: RunSpec, folder: Path) -> None:
    """The run's folder, holding only what belongs to its current spec."""
    spec_path = folder / SPEC_FILE
    if folder.exists():
        old = {}
        if spec_path.is_file():
            try:
                old = json.loads(spec_path.read_text())
            except json.JSONDecodeError:
                old = {}
        if old.get("fingerprint") != run.fingerprint:
            shutil.rmtree(folder)  # another spec's leftovers: its checkpoint is not ours
    folder.mkdir(parents=True, exist_ok=True)
    (folder / FAILED_FILE).unlink(missing_ok=True)
    _write_json(spec_path, {"run": run.name, "fingerprint": run.fingerprint, "spec": run.spec()})


def _evaluate(run: RunSpec, folder: Path, trained_in: Path, suite: Suite,
              options: RunnerOptions, procs: _Processes, start: float, *, train_s: float,
              resumed_from: int | None, args: list[str] | None) -> Outcome:
    """Evaluate the last checkpoint in ``trained_in`` (this run's folder, or the folder of the
    run it evaluates) and write this run's record."""
    ckpt = trained_in / "checkpoints" / "last.ckpt"
    csvs = metrics_files(trained_in)
    eval_dir = folder / "eval"

    def checkpoint_of(other: RunSpec | None) -> Path | None:
        return (folder.parent / other.name / "checkpoints" / "last.ckpt"
                if other is not None else None)

    eargs = eval_args(run, ckpt, eval_dir, csvs[-1] if csvs else None,
                      controller=checkpoint_of(run.controller),
                      shield_critic=checkpoint_of(run.shield_critic))
    # The run's cores evaluate too: as many episode workers as it has threads.
    eargs += ["--workers", str(options.threads_per_job)]
    eval_log = folder / "eval.log"
    t1 = time.perf_counter()
    code = procs.run([options.python, "-c", _BOOT, *eargs], eval_log, _env(options))
    eval_s = time.perf_counter() - t1
    if code != 0:
        return _fail(run, folder, "eval", f"qprl eval exited with status {code}",
                     time.perf_counter() - start, eval_log)
    from qprl_offline.evaluation.report import load_results

    return _finished(run, folder, start, _record(
        run, folder, trained_in, suite, options, start, train_s=train_s, eval_s=eval_s,
        resumed_from=resumed_from, args=args, eargs=eargs,
        result=load_results(eval_dir / "results.json")))


def _finished(run: RunSpec, folder: Path, start: float, record: dict[str, Any]) -> Outcome:
    """Write the run's record (which marks it done) and report it finished."""
    _write_json(folder / RECORD_FILE, record)
    return Outcome(run, ok=True, seconds=time.perf_counter() - start, record=record)


def _record(run: RunSpec, folder: Path, trained_in: Path, suite: Suite,
            options: RunnerOptions, start: float, *, train_s: float, eval_s: float,
            resumed_from: int | None, args: list[str] | None, eargs: list[str] | None,
            result: Mapping[str, Any]) -> dict[str, Any]:
    """The run's record (RECORD_KEYS); a run that evaluates nothing (``eargs`` None) has no
    evaluation, overall metrics or eval command."""
    trained = _global_step(trained_in / "checkpoints" / "last.ckpt")
    loop = _read_json(trained_in / TIMING_FILE)
    csvs = metrics_files(trained_in)
    saved = _saved_config(trained_in)
    model_config = saved.get("model") if isinstance(saved.get("model"), Mapping) else {}
    data_config = _init_args(saved.get("data"))
    fit_command = (shown(args) if args is not None
                   else (read_record(trained_in) or {}).get("commands", {}).get("fit"))
    return {
        "schema_version": RECORD_SCHEMA,
        "kind": "bench_run",
        "library_version": __version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "suite": suite.name,
        "run": run.name,
        "method": run.method.name,
        "dataset": run.dataset.name,
        "dataset_id": run.dataset.dataset_id,
        "dataset_build": dataset_build(run.dataset.dataset_id),
        "seed": run.seed,
        "fingerprint": run.fingerprint,
        "spec": run.spec(),
        "config": run.config_text,
        "commands": {"fit": fit_command, "eval": shown(eargs) if eargs is not None else None,
                     **({"evaluates": run.source.name} if run.source is not None else {}),
                     **({"controller": run.controller.name} if run.controller is not None
                        else {}),
                     **({"shield_critic": run.shield_critic.name}
                        if run.shield_critic is not None else {})},
        "budget": {
            "max_steps": run.budget.max_steps,
            "trained_steps": trained,
            "batch_size": data_config.get("batch_size", run.batch_size),
            "dataset_steps": run.dataset.steps,
            "episodes_per_task": run.evaluation.episodes_per_task,
        },
        "model_config": model_config,
        "timing": {
            "train_s": round(train_s, 2),
            "eval_s": round(eval_s, 2),
            "total_s": round(time.perf_counter() - start, 2),
            "steps_per_s": loop.get("steps_per_s"),
            "loop_steps_per_s": loop.get("loop_steps_per_s"),
            "loop_s": loop.get("loop_s"),
            "resumed_from": resumed_from,
            "threads": options.threads_per_job,
            "jobs": options.jobs,
        },
        "evaluation": (str(Path("eval") / "results.json") if eargs is not None else None),
        "metrics_csv": [str(p.relative_to(folder)) for p in csvs] if trained_in == folder
        else [],
        "overall": result.get("overall"),
        "tasks": result.get("tasks"),
        "random_goals": result.get("random_goals"),
        "diagnostics": result.get("diagnostics"),
    }


# ---------------------------------------------------------------------- progress


def _current_step(folder: Path) -> int | None:
    """The last logged step of a run in flight (cheap: the header and the file's tail)."""
    files = metrics_files(folder)
    if not files:
        return None
    try:
        with files[-1].open("rb") as fh:
            header = fh.readline().decode().strip().split(",")
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            last = fh.read().decode(errors="replace").strip().splitlines()[-1].split(",")
        return int(float(last[header.index("step")]))
    except (OSError, ValueError, IndexError):
        return None


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def _headline(record: Mapping[str, Any] | None) -> str:
    overall = (record or {}).get("overall") or {}
    parts = []
    if overall.get("success_rate") is not None:
        parts.append(f"success {overall['success_rate']:.0%}")
    if overall.get("cost_efficiency") is not None:
        parts.append(f"cost/C* {overall['cost_efficiency']:.2f}")
    if overall.get("hazard_entries") is not None:
        parts.append(f"hazards {overall['hazard_entries']:.2f}/ep")
    return ", ".join(parts)


class Progress:
    """N/M runs done and an ETA from the measured run times (this and earlier invocations)."""

    def __init__(self, total: int, done: int, jobs: int, measured: Sequence[float],
                 log: Callable[[str], None] = print) -> None:
        self.total, self.done, self.jobs = total, done, jobs
        self.failed = 0
        self.measured = [s for s in measured if s and s > 0]
        self.log = log

    def eta(self) -> float | None:
        if not self.measured:
            return None
        remaining = self.total - self.done - self.failed
        if remaining <= 0:
            return 0.0
        mean = sum(self.measured) / len(self.measured)
        return mean * math.ceil(remaining / max(1, min(self.jobs, remaining)))

    def _eta_text(self) -> str:
        eta = self.eta()
        return "ETA unknown until a run finishes" if eta is None else f"ETA {_duration(eta)}"

    def finished(self, outcome: Outcome) -> None:
        if outcome.ok:
            self.done += 1
            self.measured.append(outcome.seconds)
            timing = (outcome.record or {}).get("timing") or {}
            self.log(
                f"[{self.done}/{self.total}] done {outcome.run.name} in "
                f"{_duration(outcome.seconds)} (train {_duration(timing.get('train_s', 0))}, "
                f"eval {_duration(timing.get('eval_s', 0))}): {_headline(outcome.record)}; "
                f"{self._eta_text()}"
            )
        else:
            self.failed += 1
            where = outcome.folder / FAILED_FILE if outcome.folder else FAILED_FILE
            self.log(
                f"[{self.done}/{self.total}] FAILED {outcome.run.name} ({outcome.stage}): "
                f"{outcome.message}; see {where}. {self._eta_text()}"
            )
            for line in outcome.log_tail.splitlines():
                self.log(f"    | {line}")

    def heartbeat(self, in_flight: Mapping[str, tuple[Path, float, int]]) -> None:
        parts = []
        for name, (folder, started, max_steps) in in_flight.items():
            step = _current_step(folder)
            at = f"step {step}/{max_steps}" if step is not None else "starting"
            parts.append(f"{name} {at}, {_duration(time.perf_counter() - started)}")
        if parts:
            self.log(f"[{self.done}/{self.total}] running: {'; '.join(parts)}. "
                     f"{self._eta_text()}")


# ---------------------------------------------------------------------- the suite


def default_out(suite: Suite) -> Path:
    return Path("eval") / "results" / suite.name


def run_suite(
    suite: Suite,
    *,
    runs_root: Path = Path("runs"),
    out: Path | None = None,
    options: RunnerOptions | None = None,
    only: str | None = None,
    dry_run: bool = False,
    tables_only: bool = False,
    command: str | None = None,
    log: Callable[[str], None] = print,
) -> BenchReport:
    """Everything ``qprl bench`` does: datasets, runs, tables. Returns what happened."""
    options = options or RunnerOptions()
    if options.jobs < 1 or options.threads_per_job < 1:
        raise QPRLError(f"--jobs must be at least 1, got {options.jobs}.")
    out = Path(out) if out is not None else default_out(suite)
    runs_root = Path(runs_root)
    started = time.perf_counter()
    states = plan(suite, runs_root, only)
    report = BenchReport(states=states)
    counts = {s: sum(st.status == s for st in states)
              for s in ("done", "stale", "failed", "partial", "todo")}
    log(f"suite {suite.name}: {len(states)} runs selected ("
        + ", ".join(f"{n} {s}" for s, n in counts.items() if n) + f"); budget "
        f"{suite.budget.max_steps} gradient steps, batch {suite.budget.batch_size}, "
        f"{len(suite.seeds)} seed(s); runs in {runs_root / suite.name}, tables in {out}")

    def write_tables() -> None:
        try:
            report.tables = tables.write_tables(suite, runs_root, out, command=command)
        except Exception as err:  # noqa: BLE001 - a table bug must not kill hours of runs
            log(f"warning: could not rebuild the tables: {type(err).__name__}: {err}")

    if tables_only:
        report.tables = tables.write_tables(suite, runs_root, out, command=command)
        report.wall_s = time.perf_counter() - started
        return report
    pending = [st for st in states if st.status != "done"]
    if dry_run:
        _print_plan(suite, states, runs_root, options.jobs, log)
        ensure_datasets(suite, [st.run for st in pending], dry_run=True,
                        rebuild=options.rebuild_datasets, log=log)
        report.wall_s = time.perf_counter() - started
        return report
    missing = []
    for st in pending:
        try:
            st.run.config_path()
        except QPRLError:
            missing.append(f"{st.run.name} ({st.run.config_text})")
    if missing:
        raise QPRLError(
            f"{len(missing)} selected runs have no trainer config: {', '.join(missing[:5])}"
            f"{', ...' if len(missing) > 5 else ''}. Write the configs, or run the others "
            "with --only (e.g. --only 'qprl-*')."
        )
    report.built = ensure_datasets(suite, [st.run for st in pending],
                                   rebuild=options.rebuild_datasets, log=log)
    measured = [float(((st.record or {}).get("timing") or {}).get("total_s") or 0)
                for st in states if st.status == "done"]
    progress = Progress(len(states), counts["done"], options.jobs, measured, log)
    if pending:
        log(f"running {len(pending)} runs, {options.jobs} at a time, "
            f"{options.threads_per_job} thread(s) each; {progress._eta_text()}")
    procs = _Processes()
    in_flight: dict[str, tuple[Path, float, int]] = {}
    lock = threading.Lock()

    def task(st: RunState) -> Outcome:
        with lock:
            in_flight[st.run.name] = (st.folder, time.perf_counter(), st.run.budget.max_steps)
        log(f"start {st.run.name}: {st.run.config_text} on {st.run.dataset.dataset_id}, seed "
            f"{st.run.seed} (log {st.folder / 'train.log'})")
        try:
            return execute_run(st, suite, options, procs)
        finally:
            with lock:
                in_flight.pop(st.run.name, None)

    pool = cf.ThreadPoolExecutor(max_workers=options.jobs, thread_name_prefix="bench")
    previous = _interrupt_on_sigterm()
    try:
        # A run that evaluates another one's checkpoint starts when that run has finished.
        in_pending = {st.run.name for st in pending}
        blocked = {st.run.name: {d.name for d in st.run.dependencies if d.name in in_pending}
                   for st in pending}
        waiting: dict[str, list[RunState]] = {}
        ready = []
        for st in pending:
            for name in blocked[st.run.name]:
                waiting.setdefault(name, []).append(st)
            if not blocked[st.run.name]:
                ready.append(st)
        # The pool gets a run only when a slot frees, so a finished run's evaluation-only
        # dependents go first (minutes after their source, not after every training run).
        queue = list(ready)
        futures: set[cf.Future[Outcome]] = set()

        def feed() -> None:
            while queue and len(futures) < options.jobs:
                futures.add(pool.submit(task, queue.pop(0)))

        feed()
        while futures:
            done, futures = cf.wait(futures, timeout=options.heartbeat_s,
                                    return_when=cf.FIRST_COMPLETED)
            if not done:
                with lock:
                    snapshot = dict(in_flight)
                progress.heartbeat(snapshot)
                continue
            for fut in done:
                outcome = fut.result()
                report.outcomes.append(outcome)
                progress.finished(outcome)
                # a failed source leaves its dependents to say so themselves (setup stage)
                freed = []
                for st in waiting.pop(outcome.run.name, []):
                    blocked[st.run.name].discard(outcome.run.name)
                    if not blocked[st.run.name]:
                        freed.append(st)
                queue[:0] = freed
                if options.tables_after_each_run:
                    write_tables()
            feed()
    except KeyboardInterrupt:
        log("interrupted: stopping the runs in flight (they resume from their last "
            "checkpoint next time)")
        procs.stop()
        pool.shutdown(wait=True, cancel_futures=True)
        write_tables()
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    pool.shutdown(wait=True)
    write_tables()
    report.wall_s = time.perf_counter() - started
    return report


def _interrupt_on_sigterm() -> Any:
    """Treat SIGTERM like Ctrl-C (stop the runs in flight cleanly); returns the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, handler)


def _print_plan(suite: Suite, states: Sequence[RunState], runs_root: Path, jobs: int,
                log: Callable[[str], None]) -> None:
    for st in states:
        try:
            config = str(st.run.config_path())
            note = ""
        except QPRLError:
            config, note = st.run.config_text, "  [config missing]"
        log(f"  {st.status:<8} {st.run.name:<36} {config}{note}")
    first = next((st for st in states if st.status != "done"), None)
    if first is not None:
        overrides = run_folder(runs_root, first.run) / OVERRIDES_FILE
        log("first command: " + shown(fit_args(Path(first.run.config_text), overrides,
                                               first.run.seed, None)))
    measured = [float(((st.record or {}).get("timing") or {}).get("total_s") or 0)
                for st in states if st.status == "done"]
    if measured:
        left = sum(st.status != "done" for st in states)
        mean = sum(measured) / len(measured)
        log(f"estimate: {left} runs x {_duration(mean)} (mean of {len(measured)} measured) / "
            f"{jobs} jobs = {_duration(mean * left / jobs)}")
    else:
        log("estimate: none yet (no run of this suite has finished; the suite file's header "
            "gives a projection from measured speeds)")


__all__ = [
    "BenchReport",
    "Outcome",
    "RECORD_KEYS",
    "RunState",
    "RunnerOptions",
    "TrainTimer",
    "checkpoint_interval",
    "ensure_datasets",
    "eval_args",
    "execute_run",
    "fit_args",
    "fit_overrides",
    "metrics_files",
    "plan",
    "read_record",
    "run_folder",
    "run_suite",
    "select_runs",
]
