"""Training speed of QPRL: Lightning vs a plain PyTorch loop, FLOP/s, and the reference size.

    .venv/bin/python scripts/bench_train.py [--threads 1 2] [--rounds 5] [--steps 200]
        [--reference] [--compile] [--optimizer] [--progress-bar] [--parts] [--profile]

For the shipped UMaze config (its model section, batch size, loggers and progress bar),
each round measures, on each thread count in turn:
  * steps/s through Lightning (Trainer.fit with the config's CSV and TensorBoard loggers,
    its logging cadence and its progress bar),
  * steps/s of the same computation in a plain loop (compute_losses, backward, update),
  * a plain matmul's FLOP/s (1024 x 256 x 256, the shape of the networks' layers).
Steps/s is throughput (timed steps over their total time), so the logging steps count.
Per thread count it prints the median and [min, max] over rounds of each, of the Lightning
overhead (1 - Lightning / plain, target <= 5%) and of the plain loop's share of the matmul
FLOP/s (FLOPs per step from torch's FlopCounterMode; target >= 50%), each round's ratio
taken within the round, so both sides see the same machine load. ``--reference`` adds
steps/s at the reference size (width 256, latent 128, IQE 128/16, batch 256, obs 4,
action 2), ``--compile`` the config's plain loop with ``optim.compile`` (a step's losses
traced whole, forward and backward) in every round beside eager, ``--optimizer`` one AdamW step,
foreach against fused (``--rounds 0`` for that alone), ``--progress-bar`` the bar's own time
per step, Lightning's default Rich bar against the sparse one ``qprl fit`` installs,
``--parts`` the Lightning overhead with one piece left out (the TensorBoard logger, every
logger, the progress bar) in every round, to find what the overhead is made of,
``--profile`` the plain loop's self time per op on each thread count (torch.profiler), to
show which ops do not speed up with a second thread. Batches
are synthetic GoalBatches built up front, so only the training step is timed (the data
module's sampler is benchmarked separately, scripts/bench_sampler.py).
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
from lightning.pytorch.callbacks import RichProgressBar
from torch.utils.data import DataLoader, IterableDataset
from torch.utils.flop_counter import FlopCounterMode

from qprl_offline.data.batch import GoalBatch
from qprl_offline.learners import progress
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


PARTS = ("tensorboard", "loggers", "progress bar")  # what --parts leaves out, one at a time


def lightning_step_times(
    model: QPRL, batches: list[GoalBatch], steps: int, warmup: int, trainer_cfg: dict[str, Any],
    bar: L.Callback | None = None, without: str | None = None,
) -> list[float]:
    """Trainer.fit as ``qprl fit`` runs the shipped config: CSV + TensorBoard loggers, progress
    bar (``bar``: this one instead); ``without`` one of ``PARTS`` leaves that out."""
    timer = StepTimer(warmup)
    callbacks: list[L.Callback] = [timer] + ([bar] if bar is not None else [])
    configured_bar = bar is not None
    for entry in trainer_cfg.get("callbacks") or []:  # the config's own progress bar, if any
        if str(entry.get("class_path", "")).endswith("ProgressBar"):
            module, name = entry["class_path"].rsplit(".", 1)
            bar_cls = getattr(importlib.import_module(module), name)
            callbacks.append(bar_cls(**(entry.get("init_args") or {})))
            configured_bar = True
    with tempfile.TemporaryDirectory() as tmp:
        loggers: list[Any] = [L.pytorch.loggers.CSVLogger(tmp, name="csv")]
        if without != "tensorboard":
            loggers.append(L.pytorch.loggers.TensorBoardLogger(tmp, name="tb"))
        show_bar = bool(trainer_cfg.get("enable_progress_bar", True)) and without != "progress bar"
        trainer = L.Trainer(
            max_steps=warmup + steps + 1,
            accelerator="cpu",
            devices=1,
            logger=loggers if without != "loggers" else False,
            callbacks=callbacks if show_bar else [timer],
            enable_checkpointing=False,
            enable_model_summary=False,
            enable_progress_bar=show_bar,
            log_every_n_steps=int(trainer_cfg.get("log_every_n_steps", 50)),
        )
        if show_bar and not configured_bar:
            progress.install(trainer)  # as `qprl fit` does with Lightning's default bar
        trainer.fit(model, train_dataloaders=DataLoader(Cycle(batches), batch_size=None))
    return timer.durations


def progress_bar_ms(model: QPRL, batches: list[GoalBatch], steps: int, warmup: int,
                    trainer_cfg: dict[str, Any], bar: L.Callback) -> tuple[float, float]:
    """(ms per step in ``bar``'s on_train_batch_end, ms per step in all) over one fit."""
    spent: list[float] = []
    hook = bar.on_train_batch_end

    def timed(*args: Any, **kwargs: Any) -> None:
        start = time.perf_counter()
        hook(*args, **kwargs)
        spent.append(time.perf_counter() - start)

    bar.on_train_batch_end = timed  # type: ignore[method-assign]
    durations = lightning_step_times(model, batches, steps, warmup, trainer_cfg, bar=bar)
    return 1000 * sum(spent) / len(spent), 1000 * sum(durations) / len(durations)


def flops_per_step(model: QPRL, batch: GoalBatch) -> int:
    counter = FlopCounterMode(display=False)
    with counter:
        terms, _ = model.compute_losses(batch)
        sum(terms.values()).backward()
    model.zero_grad(set_to_none=True)
    return int(counter.get_total_flops())


def adamw_step_ms(model: QPRL, kind: str, steps: int = 200, repeats: int = 5) -> float:
    """One AdamW step over every parameter of ``model`` (random gradients), best of repeats."""
    params = list(model.parameters())
    for p in params:
        p.grad = torch.randn_like(p)
    opt = torch.optim.AdamW(params, lr=1e-4, **{kind: True})
    for _ in range(20):
        opt.step()
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            opt.step()
        best = min(best, (time.perf_counter() - start) / steps)
    return 1e3 * best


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


MATMUL_OPS = ("aten::addmm", "aten::mm", "aten::bmm", "aten::matmul", "aten::linear")


def op_profile(model: QPRL, batches: list[GoalBatch], steps: int, warmup: int) -> dict[str, float]:
    """Self CPU time per op, in ms per step, over ``steps`` plain-loop steps (the profiler's
    own cost included, so read ratios between thread counts rather than absolute times)."""
    plain_step_times(model, batches, warmup, 0)
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        plain_step_times(model, batches, steps, 0)
    return {e.key: e.self_cpu_time_total / 1e3 / steps for e in prof.key_averages()}


def print_profile(per_thread: dict[int, dict[str, float]], top: int = 15) -> None:
    """The ops that take most time on the fewest threads, their time on each thread count and
    the speed-up, then matmuls against everything else."""
    counts = sorted(per_thread)
    base = per_thread[counts[0]]
    head = "".join(f"{f'{t} thr ms':>10}" for t in counts)
    print(f"op profile (self CPU ms per step; speed-up = {counts[0]} thread(s) / "
          f"{counts[-1]})\n  {'op':<40}{head}  speed-up")
    for op in sorted(base, key=base.get, reverse=True)[:top]:
        cells = "".join(f"{per_thread[t].get(op, 0.0):10.3f}" for t in counts)
        last = per_thread[counts[-1]].get(op, 0.0)
        print(f"  {op[:40]:<40}{cells}  {base[op] / last if last else float('nan'):.2f}x")
    for label, pick in (("matmuls", lambda op: op in MATMUL_OPS),
                        ("everything else", lambda op: op not in MATMUL_OPS)):
        sums = [sum(v for op, v in per_thread[t].items() if pick(op)) for t in counts]
        cells = "".join(f"{v:10.3f}" for v in sums)
        print(f"  {label:<40}{cells}  {sums[0] / sums[-1] if sums[-1] else float('nan'):.2f}x")


OVERHEAD_TARGET = 5.0  # percent, at most
FLOP_TARGET = 50.0  # percent of the matmul's FLOP/s, at least


def throughput(durations: list[float]) -> float:
    """Steps per second over the timed steps, the slow ones (logging, refreshes) included."""
    return len(durations) / sum(durations)


def spread(values: list[float], fmt: str = "{:.1f}") -> str:
    return (f"{fmt.format(statistics.median(values))} "
            f"[{fmt.format(min(values))}, {fmt.format(max(values))}]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                        help="torch thread counts, each measured every round (this CPU: 2)")
    parser.add_argument("--rounds", type=int, default=5,
                        help="rounds; medians and ranges over them")
    parser.add_argument("--steps", type=int, default=200, help="timed steps per measurement")
    parser.add_argument("--warmup", type=int, default=20, help="untimed steps first")
    parser.add_argument("--config", type=Path, default=CONFIG, help="training config (YAML)")
    parser.add_argument("--reference", action="store_true", help="also the reference size")
    parser.add_argument("--compile", action="store_true",
                        help="also the config's plain loop with optim.compile, in every round")
    parser.add_argument("--optimizer", action="store_true",
                        help="also one AdamW step at the config's size, foreach against fused")
    parser.add_argument("--progress-bar", action="store_true",
                        help="also the progress bar's own time per step, Lightning's default "
                        "Rich bar against the sparse one `qprl fit` installs")
    parser.add_argument("--parts", action="store_true",
                        help="also Lightning without TensorBoard, without any logger and "
                        "without the progress bar, each against the plain loop in every round")
    parser.add_argument("--profile", action="store_true",
                        help="also the plain loop's self time per op on each thread count")
    args = parser.parse_args()
    warnings.filterwarnings("ignore")

    cfg = yaml.safe_load(args.config.read_text())
    model_cfg = cfg.get("model", {})
    # Trainer configs name the learner by class_path (LightningCLI subclass mode).
    model_cfg = model_cfg.get("init_args", model_cfg)
    batch_size = int(cfg.get("data", {}).get("batch_size", 256))
    batches = synthetic_batches(16, batch_size)
    flops = flops_per_step(build_model(model_cfg), batches[0])
    print(f"config {args.config.name}: batch {batch_size}, {flops / 1e9:.3f} GFLOP per step "
          f"(forward + backward), {args.rounds} rounds of {args.steps} steps; "
          "median [min, max] over rounds")

    rows: dict[int, dict[str, list[float]]] = {
        t: {"lightning": [], "plain": [], "peak": [], "overhead": [], "share": [],
            "compiled": [], "speedup": [], "compiled_share": [],
            **{f"without {part}": [] for part in PARTS}}
        for t in args.threads}
    compiled: dict[int, QPRL] = {}
    for threads in args.threads if args.compile and args.rounds > 0 else ():
        torch.set_num_threads(threads)
        start = time.perf_counter()
        compiled[threads] = build_model({**model_cfg, "optim": {
            **(model_cfg.get("optim") or {}), "compile": True}})
        plain_step_times(compiled[threads], batches, 3, 0)  # compiles on first use
        print(f"optim.compile, {threads} thread(s): "
              f"compiled in {time.perf_counter() - start:.0f} s")
    for k in range(args.rounds):
        for threads in args.threads:
            torch.set_num_threads(threads)
            row = rows[threads]
            measure = {
                "lightning": lambda: lightning_step_times(
                    build_model(model_cfg), batches, args.steps, args.warmup,
                    cfg.get("trainer", {})),
                "plain": lambda: plain_step_times(
                    build_model(model_cfg), batches, args.steps, args.warmup),
            }
            # Odd rounds measure the plain loop first, so neither side is always second.
            order = ["lightning", "plain"] if k % 2 == 0 else ["plain", "lightning"]
            if threads in compiled:
                measure["compiled"] = lambda: plain_step_times(
                    compiled[threads], batches, args.steps, args.warmup)  # noqa: B023 - called now
                order.insert(1, "compiled")
            if args.parts:
                for part in PARTS:
                    measure[f"without {part}"] = lambda part=part: lightning_step_times(
                        build_model(model_cfg), batches, args.steps, args.warmup,
                        cfg.get("trainer", {}), without=part)
                    order.insert(1, f"without {part}")
            rate = {name: throughput(measure[name]()) for name in order}
            light, plain = rate["lightning"], rate["plain"]
            peak = matmul_flops_per_s()
            row["lightning"].append(light)
            row["plain"].append(plain)
            row["peak"].append(peak / 1e9)
            row["overhead"].append(100 * (1 - light / plain))
            row["share"].append(100 * flops * plain / peak)
            for part in PARTS if args.parts else ():
                row[f"without {part}"].append(100 * (1 - rate[f"without {part}"] / plain))
            if "compiled" in rate:
                row["compiled"].append(rate["compiled"])
                row["speedup"].append(rate["compiled"] / plain)
                row["compiled_share"].append(100 * flops * rate["compiled"] / peak)
    for threads, row in rows.items() if args.rounds > 0 else ():
        overhead, share = statistics.median(row["overhead"]), statistics.median(row["share"])
        print(f"{threads} thread(s)")
        print(f"  Lightning            {spread(row['lightning'])} steps/s")
        print(f"  plain PyTorch loop   {spread(row['plain'])} steps/s")
        print(f"  Lightning overhead   {spread(row['overhead'])} %  "
              f"({'meets' if overhead <= OVERHEAD_TARGET else 'misses'} <= {OVERHEAD_TARGET:.0f}%)")
        print(f"  matmul 1024x256x256  {spread(row['peak'])} GFLOP/s")
        print(f"  plain loop's share   {spread(row['share'])} % of the matmul's FLOP/s  "
              f"({'meets' if share >= FLOP_TARGET else 'misses'} >= {FLOP_TARGET:.0f}%)")
        for part in PARTS if args.parts else ():
            print(f"  overhead without {part:<13}{spread(row[f'without {part}'])} %")
        if row["compiled"]:
            c_share = statistics.median(row["compiled_share"])
            print(f"  compiled plain loop  {spread(row['compiled'])} steps/s, "
                  f"{spread(row['speedup'], '{:.2f}')}x eager")
            print(f"  compiled loop share  {spread(row['compiled_share'])} % of the matmul's "
                  f"FLOP/s  ({'meets' if c_share >= FLOP_TARGET else 'misses'} >= "
                  f"{FLOP_TARGET:.0f}%)")

    if args.optimizer:
        for threads in args.threads:
            torch.set_num_threads(threads)
            times = {kind: adamw_step_ms(build_model(model_cfg), kind)
                     for kind in ("foreach", "fused")}
            print(f"AdamW step, {threads} thread(s): foreach {times['foreach']:.2f} ms, "
                  f"fused {times['fused']:.2f} ms ({times['foreach'] / times['fused']:.1f}x)")

    if args.progress_bar:
        for threads in args.threads:
            torch.set_num_threads(threads)
            for _ in range(max(args.rounds, 1)):
                cells = []
                for bar in (RichProgressBar(), progress.SparseRichProgressBar()):
                    bar_ms, step_ms = progress_bar_ms(build_model(model_cfg), batches,
                                                      args.steps, args.warmup,
                                                      cfg.get("trainer", {}), bar)
                    cells.append(f"{type(bar).__name__} {bar_ms:.3f} ms of a {step_ms:.1f} ms "
                                 f"step ({100 * bar_ms / step_ms:.2f}%)")
                print(f"progress bar, {threads} thread(s): " + ";  ".join(cells))

    if args.profile:
        per_thread = {}
        for threads in args.threads:
            torch.set_num_threads(threads)
            per_thread[threads] = op_profile(build_model(model_cfg), batches, args.steps,
                                             args.warmup)
        print_profile(per_thread)

    if args.reference:
        torch.set_num_threads(max(args.threads))
        ref_batches = synthetic_batches(16, 256)
        ref_flops = flops_per_step(build_model(REFERENCE), ref_batches[0])
        print(f"reference: width 256, latent 128, IQE 128/16, batch 256, obs 4, act 2 "
              f"({ref_flops / 1e9:.3f} GFLOP/step), {max(args.threads)} thread(s)")
        eager = [throughput(plain_step_times(build_model(REFERENCE), ref_batches, args.steps,
                                             args.warmup)) for _ in range(args.rounds)]
        print(f"  eager                {spread(eager)} steps/s")


if __name__ == "__main__":
    main()
