"""A check that a multi-process run (Lightning's DDP) trains one model, not several.

Under DDP every rank must hold the same parameters after every step (the dual multipliers
included, which are parameters here), while drawing its own batches (the sampler keys each
batch by rank). ``RankConsistency`` checks both every ``every_n_steps`` steps and at the end
by gathering a checksum of the parameters and of the last batch from every rank; a
difference stops the run with a message. Add it to any config:

    trainer:
      callbacks:
        - class_path: qprl_offline.learners.rank_check.RankConsistency
          init_args: {every_n_steps: 500, report: runs/my-run/ranks.json}
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import lightning as L
import torch

from qprl_offline.errors import QPRLError


def parameter_checksum(module: torch.nn.Module) -> float:
    """A float64 sum of every parameter and buffer, weighted by position (order-sensitive)."""
    total = torch.zeros((), dtype=torch.float64)
    for i, tensor in enumerate([*module.parameters(), *module.buffers()]):
        if tensor.is_floating_point():
            total += (i + 1) * tensor.detach().double().sum().cpu()
    return float(total)


class RankConsistency(L.Callback):
    """Stop a DDP run whose ranks disagree on the weights or share their batches."""

    def __init__(self, every_n_steps: int = 0, report: str | None = None) -> None:
        self.every_n_steps = int(every_n_steps)
        self.report = report
        self._last_batch = 0.0
        self.checks: list[dict[str, Any]] = []

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule,
                           outputs: Any, batch: Any, batch_idx: int) -> None:
        self._last_batch = float(batch.observations.double().sum())
        if self.every_n_steps and trainer.global_step % self.every_n_steps == 0:
            self._check(trainer, pl_module)

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._check(trainer, pl_module)
        if self.report and trainer.is_global_zero:
            path = Path(self.report)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps({"world_size": trainer.world_size,
                                        "checks": self.checks}, indent=2))

    def _check(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        local = torch.tensor([parameter_checksum(pl_module), self._last_batch],
                             dtype=torch.float64)
        gathered = pl_module.all_gather(local.to(pl_module.device))
        rows = gathered.reshape(-1, 2).cpu()
        params, batches = rows[:, 0].tolist(), rows[:, 1].tolist()
        self.checks.append({"step": int(trainer.global_step), "parameters": params,
                            "last_batch": batches})
        if trainer.world_size <= 1:
            return
        if max(params) - min(params) > 1e-9 * max(1.0, abs(params[0])):
            raise QPRLError(
                f"At step {trainer.global_step} the {trainer.world_size} ranks hold different "
                f"weights (parameter checksums {params}): the run is training several models. "
                "A learner must update every parameter through the optimizer (no per-rank "
                "state outside it); report this with the config."
            )
        if len(set(batches)) < len(batches):
            raise QPRLError(
                f"At step {trainer.global_step} two ranks trained on the same batch: the data "
                "stream is not keyed by rank, so DDP adds no data per step."
            )
