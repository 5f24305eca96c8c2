"""A progress bar that does not slow the training it shows.

Lightning's default bar (``RichProgressBar`` where rich is installed) recomputes every
logged metric and redraws after each training batch: 0.55 ms of a 62 ms step of the shipped
UMaze QPRL config on one thread beside two training runs, against 0.06 ms for this bar
(``scripts/bench_train.py --rounds 0 --progress-bar``, eval/results/speed/); on an idle
machine, where the step takes ~40 ms, about 1.4% of it. ``SparseRichProgressBar`` redraws
every ``every_n_steps`` steps instead; the metrics it shows change only on logging steps
anyway (``log_every_n_steps``). ``qprl fit`` swaps it in for Lightning's default bar; a bar
configured in the trainer's callbacks is kept as it is.
"""

from __future__ import annotations

from typing import Any

import lightning as L
from lightning.pytorch.callbacks import RichProgressBar

DEFAULT_EVERY_N_STEPS = 10
"""Redraw period: 2-3 redraws a second at the 20-30 steps/s of the shipped configs."""


class SparseRichProgressBar(RichProgressBar):
    """Lightning's Rich progress bar, redrawn every ``every_n_steps`` training batches (and
    at the last batch of an epoch)."""

    def __init__(self, every_n_steps: int = DEFAULT_EVERY_N_STEPS, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.every_n_steps = max(1, int(every_n_steps))

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           outputs: Any, batch: Any, batch_idx: int) -> None:
        done = batch_idx + 1
        if done % self.every_n_steps == 0 or done == self.total_train_batches:
            super().on_train_batch_end(trainer, pl_module, outputs, batch, batch_idx)


def install(trainer: L.Trainer, every_n_steps: int = DEFAULT_EVERY_N_STEPS) -> None:
    """Replace the Rich bar Lightning made for ``enable_progress_bar`` by a sparse one.

    Call it on a trainer given no progress bar among its callbacks (``qprl fit`` checks its
    config): the bar there is then Lightning's own default. Idempotent; a TQDM bar stays."""
    for i, callback in enumerate(trainer.callbacks):
        if type(callback) is RichProgressBar:
            trainer.callbacks[i] = SparseRichProgressBar(every_n_steps)


__all__ = ["DEFAULT_EVERY_N_STEPS", "SparseRichProgressBar", "install"]
