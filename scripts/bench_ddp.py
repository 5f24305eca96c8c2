"""Samples/s of `qprl fit` in one process against Lightning's DDP over N CPU processes.

Each measurement is a real `qprl fit` of the config for ``--steps`` steps with one torch
thread per process (gloo on CPU), without loggers, checkpoints or a progress bar; the
``TrainTimer`` callback times the training loop alone (start-up and data loading excluded).
Every DDP rank draws its own batch each step, so DDP trains on N x batch_size samples a
step. Each round also runs N independent one-process fits side by side: what N processes
on this machine train without exchanging anything, the ceiling DDP can reach here (cores
that share caches or memory bandwidth slow each other down). Rounds alternate the three
set-ups; the script prints the median samples/s of each, their range, and the ratios (the
target: DDP >= 1.6x one process, for 2 processes x 1 thread).

    .venv/bin/python scripts/bench_ddp.py [--config trainers/qprl-pointmaze-medium.yaml]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
TARGET = 1.6


def measure(config: Path, devices: int, steps: int, work: Path) -> float:
    """Samples per second of the training loop, all processes together."""
    timing = work / f"timing-{devices}.json"
    timing.unlink(missing_ok=True)
    override = {"trainer": {
        "max_steps": steps, "devices": devices, "accelerator": "cpu",
        "strategy": "ddp" if devices > 1 else "auto", "logger": False,
        "enable_checkpointing": False, "enable_progress_bar": False,
        "default_root_dir": str(work / "run"),
        "callbacks": [{"class_path": "qprl_offline.bench.timer.TrainTimer",
                       "init_args": {"path": str(timing)}}]}}
    override_file = work / "override.yaml"
    override_file.write_text(yaml.safe_dump(override))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    qprl = shutil.which("qprl") or str(Path(sys.executable).with_name("qprl"))
    done = subprocess.run([qprl, "fit", "--config", str(config), "--config", str(override_file)],
                          env=env, cwd=REPO, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"qprl fit failed (exit {done.returncode}):\n{done.stderr[-3000:]}")
    record = json.loads(timing.read_text())
    batch = int(yaml.safe_load(config.read_text())["data"]["batch_size"])
    return float(record["loop_steps_per_s"]) * batch * devices


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path,
                        default=REPO / "trainers" / "qprl-pointmaze-medium.yaml")
    parser.add_argument("--steps", type=int, default=300, help="training steps per measurement")
    parser.add_argument("--processes", type=int, default=2, help="DDP processes")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    n = args.processes
    rates: dict[str, list[float]] = {"one": [], "ddp": [], "independent": []}
    with tempfile.TemporaryDirectory(prefix="bench-ddp-") as tmp:
        work = Path(tmp)
        for _ in range(args.rounds):
            rates["one"].append(measure(args.config, 1, args.steps, work))
            rates["ddp"].append(measure(args.config, n, args.steps, work))
            folders = [work / f"independent-{i}" for i in range(n)]
            for folder in folders:
                folder.mkdir(exist_ok=True)
            with ThreadPoolExecutor(n) as pool:  # each thread waits on its own `qprl fit`
                side_by_side = pool.map(lambda f: measure(args.config, 1, args.steps, f), folders)
                rates["independent"].append(sum(side_by_side))
    print(f"{args.config.name}, {args.steps} steps, 1 thread per process, "
          f"{args.rounds} rounds; median [min, max]")
    labels = {"one": "1 process", "ddp": f"DDP, {n} processes",
              "independent": f"{n} independent processes"}
    for key, values in rates.items():
        print(f"  {labels[key]:<24} {statistics.median(values):9.0f} samples/s "
              f"[{min(values):.0f}, {max(values):.0f}]")
    one = statistics.median(rates["one"])
    ratio = statistics.median(rates["ddp"]) / one
    ceiling = statistics.median(rates["independent"]) / one
    verdict = "meets" if ratio >= TARGET else "misses"
    print(f"  DDP / one process          {ratio:.2f}x ({verdict} the {TARGET}x target)")
    print(f"  independent / one process  {ceiling:.2f}x (this machine's ceiling; DDP reaches "
          f"{100 * ratio / ceiling:.0f}% of it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
