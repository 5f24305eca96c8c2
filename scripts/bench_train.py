"""Training speed of QPRL: Lightning vs a plain PyTorch loop, FLOP/s, and the reference size.

    .venv/bin/python scripts/bench_train.py [--threads 2] [--steps 200] [--no-compile]

Prints, for the shipped UMaze config (its model section and batch size):
  * steps/s through Lightning (Trainer.fit with the config's loggers and progress bar),
  * steps/s of the same computation in a plain loop (compute_losses, backward, update),
  * their ratio (the Lightning overhead; the target is < 10%),
  * FLOPs per step (torch's FlopCounterMode) and the achieved FLOP/s, against a plain matmul's
    FLOP/s measured in the same run,
and then steps/s at the issue's reference size (width 256, latent 128, IQE 128/16, batch 256,
obs 4, action 2), eager and with torch.compile. Batches are synthetic GoalBatches built
up front, so only the training step is timed (the data module's sampler is benchmarked
separately). The numbers are noisy on a shared machine: each measurement takes the best of
several repeats.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import lightning as L
import torch
import yaml
from torch.utils.data import DataLoader, IterableDataset
from torch.utils.flop_counter import FlopCounterMode

from qprl_offline.data.batch import GoalBatch
from qprl_offline.learners.base import make_spec
from qprl_offline.learners.qprl import QPRL

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "trainers" / "qprl-pointmaze-umaze.yaml"
REFERENCE = {
    "network": {
        "latent_dim": 128,
        "encoder_hidden": [256, 256],
        "transition_hidden": [256, 256],
        "potential_hidden": [256],
        "head_dim": 128,
        "head_components": 16,
        "head_hidden": [256],
        "actor_hidden": [256, 256],
    }
}


def synthetic_batches(count: int, batch_size: int, seed: int = 0) -> list[GoalBatch]:
    g = torch.Generator().manual_seed(seed)

    def r(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=g)

    return [
        GoalBatch(
            observations=r(batch_size, 4),
            actions=r(batch_size, 2).clamp(-1, 1),
            next_observations=r(batch_size, 4),
            costs=r(batch_size).abs() + 0.1,
            goals=r(batch_size, 4),
            goal_costs=r(batch_size).abs() * 20,
            goal_in_trajectory=torch.rand(batch_size, generator=g) < 0.5,
            random_goals=r(batch_size, 4),
        )
        for _ in range(count)
    ]


class Cycle(IterableDataset):
    """Endless stream over pre-built batches (use with DataLoader(batch_size=None))."""

    def __init__(self, batches: list[GoalBatch]):
        self.batches = batches

    def __iter__(self) -> Iterator[GoalBatch]:
        k = 0
        while True:
            yield self.batches[k % len(self.batches)]
            k += 1


class StepTimer(L.Callback):
    """Duration of every training step after ``warmup`` (end of one step to end of the next)."""

    def __init__(self, warmup: int):
        self.warmup = warmup
        self.last: float | None = None
        self.durations: list[float] = []

    def on_train_batch_end(self, trainer: L.Trainer, *args: Any) -> None:
        now = time.perf_counter()
        if self.last is not None and trainer.global_step > self.warmup:
            self.durations.append(now - self.last)
        self.last = now


def build_model(model_cfg: dict[str, Any], seed: int = 0) -> QPRL:
    sections = {k: v for k, v in model_cfg.items() if k not in ("seed", "spec")}
    return QPRL(spec=make_spec(4, 2, [0, 1]), seed=seed, **sections)


def plain_step_times(model: QPRL, batches: list[GoalBatch], steps: int, warmup: int) -> list[float]:
    """The same computation as ``QPRL.training_step``, in a bare loop."""
    opt = model.configure_optimizers()
    durations = []
    for k in range(warmup + steps):
        start = time.perf_counter()
        terms, _ = model.compute_losses(batches[k % len(batches)])
        opt.zero_grad(set_to_none=True)
        sum(terms.values()).backward()
        model.apply_update(opt)
        if k >= warmup:
            durations.append(time.perf_counter() - start)
    return durations


def lightning_step_times(
    model: QPRL, batches: list[GoalBatch], steps: int, warmup: int, trainer_cfg: dict[str, Any]
) -> list[float]:
    """Trainer.fit as the shipped config runs it: CSV + TensorBoard loggers, progress bar."""
    timer = StepTimer(warmup)
    callbacks: list[L.Callback] = [timer]
    for entry in trainer_cfg.get("callbacks") or []:  # the config's own progress bar, if any
        if str(entry.get("class_path", "")).endswith("ProgressBar"):
            module, name = entry["class_path"].rsplit(".", 1)
            bar_cls = getattr(importlib.import_module(module), name)
            callbacks.append(bar_cls(**(entry.get("init_args") or {})))
    with tempfile.TemporaryDirectory() as tmp:
        loggers = [
            L.pytorch.loggers.CSVLogger(tmp, name="csv"),
            L.pytorch.loggers.TensorBoardLogger(tmp, name="tb"),
        ]
        trainer = L.Trainer(
            max_steps=warmup + steps + 1,
            accelerator="cpu",
            devices=1,
            logger=loggers,
            callbacks=callbacks,
            enable_checkpointing=False,
            enable_model_summary=False,
            enable_progress_bar=bool(trainer_cfg.get("enable_progress_bar", True)),
            log_every_n_steps=int(trainer_cfg.get("log_every_n_steps", 50)),
        )
        trainer.fit(model, train_dataloaders=DataLoader(Cycle(batches), batch_size=None))
    return timer.durations


def steps_per_s(durations: list[float]) -> float:
    """1 / median step time: robust to bursts of load from other processes."""
    return 1.0 / statistics.median(durations)


def flops_per_step(model: QPRL, batch: GoalBatch) -> int:
    counter = FlopCounterMode(display=False)
    with counter:
        terms, _ = model.compute_losses(batch)
        sum(terms.values()).backward()
    model.zero_grad(set_to_none=True)
    return int(counter.get_total_flops())


def matmul_flops_per_s(size: tuple[int, int, int] = (1024, 256, 256), reps: int = 200) -> float:
    m, k, n = size
    a, b = torch.randn(m, k), torch.randn(k, n)
    for _ in range(20):
        a @ b
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(reps):
            a @ b
        best = min(best, (time.perf_counter() - start) / reps)
    return 2 * m * k * n / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=2, help="torch threads (this CPU: 2)")
    parser.add_argument("--steps", type=int, default=200, help="timed steps per measurement")
    parser.add_argument("--warmup", type=int, default=20, help="untimed steps first")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many measurements")
    parser.add_argument("--config", type=Path, default=CONFIG, help="training config (YAML)")
    parser.add_argument("--no-compile", action="store_true", help="skip the torch.compile run")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore")

    cfg = yaml.safe_load(args.config.read_text())
    model_cfg = cfg.get("model", {})
    # Trainer configs name the learner by class_path (LightningCLI subclass mode).
    model_cfg = model_cfg.get("init_args", model_cfg)
    batch_size = int(cfg.get("data", {}).get("batch_size", 256))
    batches = synthetic_batches(16, batch_size)
    print(f"config {args.config.name}: batch {batch_size}, threads {args.threads}")

    # Interleaved repeats, so both see the same machine load; medians over all their steps.
    light_times: list[float] = []
    plain_times: list[float] = []
    for _ in range(args.repeats):
        light_times += lightning_step_times(
            build_model(model_cfg), batches, args.steps, args.warmup, cfg.get("trainer", {})
        )
        plain_times += plain_step_times(build_model(model_cfg), batches, args.steps, args.warmup)
    lightning, plain = steps_per_s(light_times), steps_per_s(plain_times)
    flops = flops_per_step(build_model(model_cfg), batches[0])
    peak = matmul_flops_per_s()
    print(f"  Lightning          {lightning:8.1f} steps/s")
    print(f"  plain PyTorch loop {plain:8.1f} steps/s")
    overhead = 100 * (1 - lightning / plain)
    print(f"  Lightning / plain  {lightning / plain:8.3f}  (overhead {overhead:.1f}%)")
    print(f"  FLOPs per step     {flops / 1e9:8.3f} GFLOP (forward + backward)")
    print(f"  achieved           {flops * plain / 1e9:8.1f} GFLOP/s (plain loop)")
    share = 100 * flops * plain / peak
    print(f"  matmul 1024x256x256 {peak / 1e9:7.1f} GFLOP/s  -> {share:.0f}% of it")

    ref_batches = synthetic_batches(16, 256)
    ref_times: list[float] = []
    for _ in range(args.repeats):
        ref_times += plain_step_times(build_model(REFERENCE), ref_batches, args.steps, args.warmup)
    ref = steps_per_s(ref_times)
    ref_flops = flops_per_step(build_model(REFERENCE), ref_batches[0])
    print("reference: width 256, latent 128, IQE 128/16, batch 256, obs 4, act 2")
    print(
        f"  eager              {ref:8.1f} steps/s  ({ref_flops / 1e9:.3f} GFLOP/step, "
        f"{ref * ref_flops / 1e9:.1f} GFLOP/s; target >= 30 on 2 threads)"
    )
    if not args.no_compile:
        start = time.perf_counter()
        compiled = build_model({**REFERENCE, "optim": {"compile": True}})
        plain_step_times(compiled, ref_batches, 3, 0)  # compiles on first use
        compile_s = time.perf_counter() - start
        comp_times: list[float] = []
        eager_times: list[float] = []
        for _ in range(args.repeats):
            comp_times += plain_step_times(compiled, ref_batches, args.steps, args.warmup)
            eager_times += plain_step_times(
                build_model(REFERENCE), ref_batches, args.steps, args.warmup
            )
        print(
            f"  torch.compile      {steps_per_s(comp_times):8.1f} steps/s  vs eager "
            f"{steps_per_s(eager_times):.1f} in the same stretch (compile took {compile_s:.0f} s)"
        )


if __name__ == "__main__":
    main()
