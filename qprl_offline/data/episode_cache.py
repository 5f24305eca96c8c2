"""A flat-array copy of a dataset's episodes, so every training run after the first loads in
about a second instead of re-reading Minari's file episode by episode (a 1M-step dataset takes
most of a minute that way, which a benchmark of many short runs pays every time).

The copy lives inside the dataset's own folder (``<dataset>/qprl-cache/``), so deleting or
rebuilding the dataset (``--force`` replaces the whole folder) takes the copy with it. It is
also keyed by the content (a hash of the bytes) of every file under ``<dataset>/data``: a
copy that no longer matches is ignored and rewritten, even when an edit kept the file's size
and modification time. Writes are atomic (temp file + rename); a
folder that cannot be written just means no copy.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qprl_offline.paths import dataset_dir

CACHE_FOLDER = "qprl-cache"
_FORMAT = 3  # bump when the arrays or the key change meaning (2: hazard entries,
# 3: keyed by content)


@dataclass
class CachedEpisodes:
    """Per-episode arrays concatenated; ``lengths`` gives the number of steps of each episode
    (each episode stores one more observation / achieved goal than it has steps)."""

    ids: np.ndarray
    lengths: np.ndarray
    observations: np.ndarray
    achieved_goals: np.ndarray
    actions: np.ndarray
    costs: np.ndarray
    cost_source: str
    hazard_entries: np.ndarray
    """Per step: whether it entered a hazard (False where the data records no hazards)."""

    def split(self) -> tuple[list[np.ndarray], ...]:
        """Back to per-episode lists: (observations, achieved goals, actions, costs, hazard
        entries)."""
        step_cuts = np.cumsum(self.lengths)[:-1]
        obs_cuts = np.cumsum(self.lengths + 1)[:-1]
        return (
            np.split(self.observations, obs_cuts),
            np.split(self.achieved_goals, obs_cuts),
            np.split(self.actions, step_cuts),
            np.split(self.costs, step_cuts),
            np.split(self.hazard_entries, step_cuts),
        )


def _content_hash(path: Path) -> str:
    """BLAKE2b of a file's bytes (about 1 s for a 1M-step PointMaze file of 370 MB)."""
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def _fingerprint(dataset_id: str, cost_source: str) -> str:
    data = dataset_dir(dataset_id) / "data"
    stamps = sorted((p.name, p.stat().st_size, _content_hash(p))
                    for p in data.iterdir() if p.is_file())
    blob = json.dumps([_FORMAT, cost_source, stamps]).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def cache_file(dataset_id: str, cost_source: str) -> Path:
    return dataset_dir(dataset_id) / CACHE_FOLDER / f"episodes-{cost_source}.npz"


def load_cached(dataset_id: str, cost_source: str) -> CachedEpisodes | None:
    """The cached episodes, or None when there is no copy or it no longer matches the data."""
    file = cache_file(dataset_id, cost_source)
    if not file.is_file():
        return None
    try:
        with np.load(file, allow_pickle=False) as z:
            if str(z["fingerprint"]) != _fingerprint(dataset_id, cost_source):
                return None
            return CachedEpisodes(
                ids=z["ids"],
                lengths=z["lengths"],
                observations=z["observations"],
                achieved_goals=z["achieved_goals"],
                actions=z["actions"],
                costs=z["costs"],
                cost_source=str(z["cost_source"]),
                hazard_entries=z["hazard_entries"],
            )
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None  # unreadable or partial: read the dataset instead


def store_cached(dataset_id: str, requested_source: str, episodes: CachedEpisodes) -> Path | None:
    """Write the copy atomically; returns its path, or None if the folder is not writable."""
    file = cache_file(dataset_id, requested_source)
    try:
        file.parent.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=file.parent, prefix=".tmp-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as out:
                np.savez(
                    out,
                    fingerprint=np.asarray(_fingerprint(dataset_id, requested_source)),
                    ids=episodes.ids,
                    lengths=episodes.lengths,
                    observations=episodes.observations,
                    achieved_goals=episodes.achieved_goals,
                    actions=episodes.actions,
                    costs=episodes.costs,
                    cost_source=np.asarray(episodes.cost_source),
                    hazard_entries=episodes.hazard_entries,
                )
            os.replace(tmp, file)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        return None
    return file
