"""Checkpoints a run can trust: written atomically, and ``last.ckpt`` always the final state.

``AtomicCheckpointIO`` writes each checkpoint to a temporary file beside its target and renames
it into place, so a crash or a full disk leaves the previous checkpoint as it was and no
truncated file. ``FinalCheckpoint`` saves ``last.ckpt`` once more when training ends, so a step
budget that is not a multiple of the checkpoint cadence (1,500 steps with checkpoints every
1,000) still ends with ``last.ckpt`` at the last step. ``qprl fit`` installs both.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.plugins.io import TorchCheckpointIO

from qprl_offline.errors import QPRLError


class AtomicCheckpointIO(TorchCheckpointIO):
    """torch.save to ``<name>.tmp-<pid>``, flush to disk, then rename over ``<name>``."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path: Any,
                        storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError("AtomicCheckpointIO takes no storage_options.")
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f"{target.name}.tmp-{os.getpid()}")
        try:
            with open(tmp, "wb") as fh:
                torch.save(checkpoint, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except OSError as err:
            tmp.unlink(missing_ok=True)
            full = err.errno in (errno.ENOSPC, errno.EDQUOT)
            raise QPRLError(
                f"Could not write checkpoint {target}: "
                f"{'the disk is full' if full else err.strerror or err}. Nothing was "
                "half-written: the checkpoints already in that folder are intact, so free some "
                "space and resume with --ckpt_path last."
            ) from err


class FinalCheckpoint(L.Callback):
    """At the end of training, rewrite every ``save_last`` checkpoint callback's ``last.ckpt``
    if it is behind the final step."""

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        for cb in trainer.checkpoint_callbacks:
            if not isinstance(cb, ModelCheckpoint) or not cb.save_last or cb.dirpath is None:
                continue
            path = Path(cb.dirpath) / f"{cb.CHECKPOINT_NAME_LAST}{cb.FILE_EXTENSION}"
            if getattr(cb, "_last_global_step_saved", -1) == trainer.global_step \
                    and path.is_file():
                continue
            trainer.save_checkpoint(path)
            cb.last_model_path = str(path)


def install(trainer: L.Trainer) -> None:
    """Atomic writes and a final ``last.ckpt`` for this trainer (idempotent)."""
    if not isinstance(trainer.strategy.checkpoint_io, AtomicCheckpointIO):
        trainer.strategy.checkpoint_io = AtomicCheckpointIO()
    if not any(isinstance(cb, FinalCheckpoint) for cb in trainer.callbacks):
        trainer.callbacks.append(FinalCheckpoint())
