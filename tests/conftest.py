"""Shared fixtures: each test gets its own empty MINARI_DATASETS_PATH, as in Minari's suite."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch


@pytest.fixture(autouse=True)
def minari_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "minari"
    root.mkdir()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


@pytest.fixture(autouse=True, scope="session")
def _single_torch_thread() -> None:
    # Tests run beside each other and beside builds; one thread is steadier than two here.
    torch.set_num_threads(1)
