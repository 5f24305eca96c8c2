"""``qprl bench --suite eval/suites/pointmaze.yaml``: the paper's comparison under one budget.

    qprl bench --suite SUITE.yaml [--out DIR] [--runs DIR] [--jobs 2] [--only PATTERN]
               [--tables-only] [--dry-run] [--rebuild-datasets]

Builds the suite's missing datasets, trains and evaluates every (method, dataset, seed) run
that has no current result (``--jobs`` single-threaded runs side by side), and rebuilds the
tables (table1.md ...), results.json and figures in DIR from whatever runs have finished.
Interrupt it at any time: the next invocation skips finished runs and resumes the others.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="qprl bench",
        description="Train and evaluate every method of a benchmark suite under one budget, "
        "and write the paper-style tables. Resumable: finished runs are skipped.",
    )
    p.add_argument("--suite", required=True, metavar="SUITE.yaml",
                   help="suite file, e.g. eval/suites/pointmaze.yaml")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="results folder for tables, results.json and figures "
                   "(default: eval/results/<suite name>)")
    p.add_argument("--runs", type=Path, default=Path("runs"), metavar="DIR",
                   help="where run folders go: DIR/<suite>/<run>/ (default: runs)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="runs side by side (default: the CPU's cores / --threads, so the "
                   "runs use every core without oversubscribing it)")
    p.add_argument("--threads", type=int, default=1, metavar="N",
                   help="torch threads per run (default 1)")
    p.add_argument("--only", default=None, metavar="PATTERN",
                   help="only runs whose name (METHOD-DATASET-sSEED) matches one of these "
                   "comma-separated globs or substrings, e.g. 'qprl-*,qrl-medium*'")
    p.add_argument("--tables-only", action="store_true",
                   help="rebuild the tables from finished runs; train nothing")
    p.add_argument("--dry-run", action="store_true",
                   help="show what would be built and run, and the time estimate")
    p.add_argument("--rebuild-datasets", action="store_true",
                   help="rebuild the suite's datasets even if they exist")
    p.add_argument("--heartbeat", type=float, default=60.0, metavar="S",
                   help="seconds between progress lines while runs are in flight (default 60)")
    return p


def default_jobs(threads: int) -> int:
    """Runs side by side so that runs x threads = the CPU's cores (at least one run)."""
    return max(1, (os.cpu_count() or 1) // max(threads, 1))


def main(argv: list[str] | None = None) -> int:
    """Run ``qprl bench``; 0 when every selected run finished, 1 when some failed."""
    from qprl_offline.bench.runner import RunnerOptions, run_suite
    from qprl_offline.bench.suite import load_suite

    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    suite = load_suite(args.suite)
    jobs = args.jobs if args.jobs is not None else default_jobs(args.threads)
    cores = os.cpu_count() or 1
    if jobs * max(args.threads, 1) > cores:
        _log(f"note: {jobs} runs x {args.threads} thread(s) oversubscribe this machine's "
             f"{cores} cores; every run slows down (the budget is in steps, so the numbers "
             "stay the same)")
    options = RunnerOptions(jobs=jobs, threads_per_job=args.threads,
                            heartbeat_s=args.heartbeat, rebuild_datasets=args.rebuild_datasets)
    report = run_suite(
        suite, runs_root=args.runs, out=args.out, options=options, only=args.only,
        dry_run=args.dry_run, tables_only=args.tables_only,
        command="qprl bench " + " ".join(shlex.quote(a) for a in argv), log=_log,
    )
    if report.tables:
        _log(f"wrote {len(report.tables)} files: "
             + ", ".join(str(p) for p in report.tables.values()))
    for name in ("table1", *[n for n in report.tables if n.startswith("table") and n != "table1"]):
        path = report.tables.get(name)
        if path is not None and path.suffix == ".md" and not args.dry_run:
            _log(f"\n{path.read_text()}")
            break
    if report.failed:
        _log(f"{len(report.failed)} run(s) failed: "
             + ", ".join(o.run.name for o in report.failed)
             + ". Their logs are in their run folders; rerun the same command to retry them.")
        return 1
    if not args.dry_run and not args.tables_only:
        _log(f"done in {report.wall_s / 60:.1f} min")
    return 0


def _log(message: str) -> None:
    print(message, flush=True)


if __name__ == "__main__":
    sys.exit(main())
