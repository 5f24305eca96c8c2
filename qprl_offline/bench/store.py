"""Where a benchmark run keeps its files: one folder per run, its record and its logs.

Shared by the runner, which writes them, and the tables, which read them back.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from qprl_offline.bench.suite import RunSpec

RECORD_FILE = "results.json"
"""A finished run's record (kind ``bench_run``) in its folder."""


def run_folder(runs_root: Path, run: RunSpec) -> Path:
    return Path(runs_root) / run.suite / run.name


def read_record(folder: Path) -> dict[str, Any] | None:
    """A run folder's record, or None if it has none (or an unreadable one)."""
    path = Path(folder) / RECORD_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or data.get("kind") != "bench_run":
        return None
    return data


def metrics_files(folder: Path) -> list[Path]:
    """The run's CSVLogger files in version order (a resumed run adds a version)."""
    return sorted((Path(folder) / "csv").glob("version_*/metrics.csv"),
                  key=lambda p: int(p.parent.name.split("_")[-1]))
