"""``TrainTimer``: a run's training throughput, apart from start-up, loading and evaluation."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import lightning as L


class TrainTimer(L.Callback):
    """Measures a run's training throughput for the tables, apart from process start-up,
    data loading and periodic evaluation: the time inside training steps, and the whole loop.

    Listed first among the run's callbacks, so its batch-end hook runs before the periodic
    evaluation's. Writes ``path`` (JSON) when training ends.
    """

    def __init__(self, path: str) -> None:
        super().__init__()
        self.path = Path(path)
        self._loop_start = 0.0
        self._batch_start = 0.0
        self._step_s = 0.0
        self._steps = 0
        self._first_step = 0

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._loop_start = time.perf_counter()
        self._first_step = int(trainer.global_step)

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule,
                             batch: Any, batch_idx: int) -> None:
        self._batch_start = time.perf_counter()

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           outputs: Any, batch: Any, batch_idx: int) -> None:
        self._step_s += time.perf_counter() - self._batch_start
        self._steps += 1

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        loop_s = time.perf_counter() - self._loop_start
        data = {
            "steps": self._steps,
            "first_step": self._first_step,
            "last_step": int(trainer.global_step),
            "step_s": round(self._step_s, 3),
            "loop_s": round(loop_s, 3),
            "steps_per_s": round(self._steps / self._step_s, 2) if self._step_s > 0 else None,
            "loop_steps_per_s": round(self._steps / loop_s, 2) if loop_s > 0 else None,
            "torch_threads": _torch_threads(),
        }
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(data, indent=2) + "\n")


def _torch_threads() -> int:
    import torch

    return int(torch.get_num_threads())
