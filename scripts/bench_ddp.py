"""Samples/s of `qprl fit` in one process against Lightning's DDP over N CPU processes.

Each measurement is a real `qprl fit` of the config for ``--steps`` steps with one torch
thread per process (gloo on CPU), without loggers, checkpoints or a progress bar; the
``TrainTimer`` callback times the training loop alone (start-up and data loading excluded).
Every DDP rank draws its own batch each step, so DDP trains on N x batch_size samples a
step. Rounds alternate the two set-ups; the script prints the median samples/s of each,
their range, and the ratio (the issue's target: >= 1.6x for 2 processes x 1 thread).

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
    rates: dict[int, list[float]] = {1: [], args.processes: []}
    with tempfile.TemporaryDirectory(prefix="bench-ddp-") as tmp:
        for _ in range(args.rounds):
            for devices in rates:
                rates[devices].append(measure(args.config, devices, args.steps, Path(tmp)))
    print(f"{args.config.name}, {args.steps} steps, 1 thread per process, "
          f"{args.rounds} rounds; median [min, max]")
    for devices, values in rates.items():
        print(f"  {devices} process(es)  {statistics.median(values):9.0f} samples/s "
              f"[{min(values):.0f}, {max(values):.0f}]")
    ratio = statistics.median(rates[args.processes]) / statistics.median(rates[1])
    verdict = "meets" if ratio >= TARGET else "misses"
    print(f"  DDP / one process  {ratio:.2f}x ({verdict} the {TARGET}x target)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
