"""Peak memory of a `qprl fit` run, every process of it (DDP ranks included).

Starts ``qprl fit`` with the arguments after ``--``, reads every process of its tree from
``/proc/<pid>/smaps_rollup`` every ``--interval`` seconds, and prints each process's peak
RSS and PSS and the peak of their sum. RSS counts every page a process maps, so pages two
ranks share (a memory-mapped dataset in the page cache) are counted once per rank; PSS
divides shared pages among the processes that map them, so the sum of PSS is what the run
costs the machine. Linux only. The script imports nothing of the library, so the run can
be another checkout's (``PYTHONPATH=<worktree>``), e.g. a commit before a change.

    .venv/bin/python scripts/bench_memory.py -- --config trainers/qprl-pointmaze-medium.yaml \\
        --trainer.max_steps 300 --trainer.strategy ddp --trainer.devices 2 \\
        --trainer.logger false --trainer.enable_checkpointing false --trainer.callbacks null
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        parent = int(stat[stat.rindex(")") + 2:].split()[1])
        tree.setdefault(parent, []).append(int(entry.name))
    return tree


def descendants(root: int) -> list[int]:
    tree, out, todo = _children(), [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo.extend(tree.get(pid, []))
    return out


def memory_kib(pid: int) -> tuple[int, int] | None:
    """(RSS, PSS) in KiB, or None once the process is gone."""
    try:
        text = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    fields = dict(line.split(":", 1) for line in text.splitlines()[1:] if ":" in line)
    return int(fields["Rss"].split()[0]), int(fields["Pss"].split()[0])


def command_line(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "?"
    return " ".join(part.decode() for part in raw.split(b"\0") if part)[:70]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--interval", type=float, default=0.1, help="seconds between samples")
    parser.add_argument("--qprl", default=shutil.which("qprl") or str(
        Path(sys.executable).with_name("qprl")), help="the qprl executable")
    parser.add_argument("fit_args", nargs=argparse.REMAINDER,
                        help="-- then the arguments of `qprl fit`")
    args = parser.parse_args(argv)
    fit_args = args.fit_args[1:] if args.fit_args[:1] == ["--"] else args.fit_args
    if not fit_args:
        parser.error("give the arguments of `qprl fit` after --")
    start = time.perf_counter()
    run = subprocess.Popen([args.qprl, "fit", *fit_args], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    peak: dict[int, tuple[int, int]] = {}
    names: dict[int, str] = {}
    peak_sum = (0, 0)
    while run.poll() is None:
        rss_sum = pss_sum = 0
        for pid in descendants(run.pid):
            sample = memory_kib(pid)
            if sample is None:
                continue
            names.setdefault(pid, command_line(pid))
            old = peak.get(pid, (0, 0))
            peak[pid] = (max(old[0], sample[0]), max(old[1], sample[1]))
            rss_sum += sample[0]
            pss_sum += sample[1]
        peak_sum = (max(peak_sum[0], rss_sum), max(peak_sum[1], pss_sum))
        time.sleep(args.interval)
    stderr = run.stderr.read() if run.stderr else ""
    if run.returncode:
        print(stderr[-3000:], file=sys.stderr)
        print(f"qprl fit failed (exit {run.returncode}); nothing measured.", file=sys.stderr)
        return run.returncode
    print(f"qprl fit {' '.join(fit_args)}")
    print(f"PYTHONPATH={os.environ.get('PYTHONPATH', '')!r}; {time.perf_counter() - start:.0f} s")
    print(f"{'pid':>8} {'peak RSS MiB':>13} {'peak PSS MiB':>13}  command")
    for pid, (rss, pss) in sorted(peak.items()):
        if rss > 50 * 1024:  # the launcher shells and helpers are not worth a line
            print(f"{pid:>8} {rss / 1024:>13.0f} {pss / 1024:>13.0f}  {names[pid]}")
    print(f"{'sum':>8} {peak_sum[0] / 1024:>13.0f} {peak_sum[1] / 1024:>13.0f}  "
          "(peak of the per-sample sum)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
