"""The progress bar `qprl fit` installs: Lightning's default Rich bar, redrawn every n steps."""

from __future__ import annotations

import lightning as L
import pytest
from lightning.pytorch.callbacks import RichProgressBar, TQDMProgressBar
from lightning.pytorch.demos.boring_classes import BoringModel

from qprl_offline.learners import progress
from qprl_offline.learners.progress import SparseRichProgressBar


def test_install_swaps_only_lightnings_default_rich_bar() -> None:
    trainer = L.Trainer(enable_progress_bar=True, logger=False, enable_checkpointing=False)
    assert type(trainer.progress_bar_callback) is RichProgressBar  # what Lightning made
    progress.install(trainer, every_n_steps=7)
    progress.install(trainer)  # idempotent: the sparse bar stays as it is
    bars = [c for c in trainer.callbacks if isinstance(c, RichProgressBar)]
    assert len(bars) == 1 and isinstance(bars[0], SparseRichProgressBar)
    assert trainer.progress_bar_callback is bars[0] and bars[0].every_n_steps == 7
    tqdm = L.Trainer(callbacks=[TQDMProgressBar()], logger=False, enable_checkpointing=False)
    progress.install(tqdm)
    assert type(tqdm.progress_bar_callback) is TQDMProgressBar


def test_the_sparse_bar_redraws_every_n_steps_and_at_the_epochs_end(
        monkeypatch: pytest.MonkeyPatch) -> None:
    redrawn: list[int] = []
    parent = RichProgressBar.on_train_batch_end

    def spy(self, trainer, pl_module, outputs, batch, batch_idx):  # noqa: ANN001
        redrawn.append(batch_idx + 1)
        parent(self, trainer, pl_module, outputs, batch, batch_idx)

    monkeypatch.setattr(RichProgressBar, "on_train_batch_end", spy)
    model = BoringModel()
    trainer = L.Trainer(max_epochs=1, limit_train_batches=23, limit_val_batches=0,
                        callbacks=[SparseRichProgressBar(every_n_steps=5)], logger=False,
                        enable_checkpointing=False, enable_model_summary=False)
    trainer.fit(model)
    assert redrawn == [5, 10, 15, 20, 23]
