"""A flat-array copy of a dataset's episodes, memory-mapped, so every training run after the
first loads in about a second instead of re-reading Minari's file episode by episode (a
1M-step dataset takes most of a minute that way, which a benchmark of many short runs pays
every time), and so the arrays need not fit in RAM.

The copy is a folder of uncompressed ``.npy`` arrays in the layout of ``FlatTransitions``
(every state, each episode's final one included; actions, costs and hazard entries padded
with a zero row there), opened with ``mmap_mode="r"``. Training on every episode (no
validation split) uses the mapped arrays as they are: the processes of a DDP run share one
copy through the page cache, and pages that batches do not touch are never read.

The copy lives inside the dataset's own folder (``<dataset>/qprl-cache/``), so deleting or
rebuilding the dataset (``--force`` replaces the whole folder) takes the copy with it. It is
keyed by the format version and by the content (a hash of the bytes) of every file under
``<dataset>/data``: a copy that no longer matches, or that an older version wrote, is ignored
and rewritten, even when an edit kept the data file's size and modification time. Writes are
atomic (a temp folder renamed into place); a folder that cannot be written just means no copy.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qprl_offline.data.goal_sampler import FlatTransitions
from qprl_offline.paths import dataset_dir

CACHE_FOLDER = "qprl-cache"
_FORMAT = 4  # bump when the arrays or the key change meaning (2: hazard entries,
# 3: keyed by content, 4: FlatTransitions layout, one memory-mapped .npy per array)
_ARRAYS = ("ids", "lengths", "observations", "achieved_goals", "actions", "costs",
           "hazard_entries")
_META = "meta.json"


@dataclass
class CachedEpisodes:
    """A dataset's episodes in the ``FlatTransitions`` layout (``lengths`` steps per
    episode, one row more per episode in every per-state array)."""

    ids: np.ndarray
    lengths: np.ndarray
    observations: np.ndarray
    achieved_goals: np.ndarray
    actions: np.ndarray
    """(N, A) float32, zero at each episode's final state."""
    costs: np.ndarray
    cost_source: str
    hazard_entries: np.ndarray
    """(N,) bool: whether the step from each state entered a hazard (False at final states
    and where the data records no hazards)."""

    @classmethod
    def from_transitions(cls, flat: FlatTransitions, cost_source: str) -> CachedEpisodes:
        assert flat.achieved_goals is not None
        return cls(ids=flat.episode_ids, lengths=flat.episode_lengths,
                   observations=flat.observations, achieved_goals=flat.achieved_goals,
                   actions=flat.actions, costs=flat.costs, cost_source=cost_source,
                   hazard_entries=flat.hazard_entries)

    def transitions(self) -> FlatTransitions:
        """Every episode as ``FlatTransitions`` over these arrays, without a copy."""
        return FlatTransitions(self.observations, self.actions, self.costs, self.lengths,
                               achieved_goals=self.achieved_goals, episode_ids=self.ids,
                               hazard_entries=self.hazard_entries)

    def subset(self, which: np.ndarray) -> FlatTransitions:
        """The episodes at positions ``which`` (in that order), copied into memory."""
        starts = np.concatenate([[0], np.cumsum(self.lengths + 1)[:-1]])
        pick = [int(i) for i in which]
        rows = [slice(int(starts[i]), int(starts[i] + self.lengths[i] + 1)) for i in pick]
        return FlatTransitions.from_episodes(
            [self.observations[r] for r in rows],
            [self.actions[r][:-1] for r in rows],
            [self.costs[r][:-1] for r in rows],
            achieved_goals=[self.achieved_goals[r] for r in rows],
            episode_ids=[int(self.ids[i]) for i in pick],
            hazard_entries=[self.hazard_entries[r][:-1] for r in rows],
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


def cache_dir(dataset_id: str, cost_source: str) -> Path:
    """The folder of the copy for one cost source."""
    return dataset_dir(dataset_id) / CACHE_FOLDER / f"episodes-{cost_source}"


def load_cached(dataset_id: str, cost_source: str) -> CachedEpisodes | None:
    """The cached episodes (memory-mapped, read-only), or None when there is no copy, it
    no longer matches the data, or another format version wrote it."""
    folder = cache_dir(dataset_id, cost_source)
    try:
        meta = json.loads((folder / _META).read_text())
        if (meta.get("format") != _FORMAT
                or meta.get("fingerprint") != _fingerprint(dataset_id, cost_source)):
            return None
        arrays = {name: np.load(folder / f"{name}.npy", mmap_mode="r", allow_pickle=False)
                  for name in _ARRAYS}
        cached = CachedEpisodes(cost_source=str(meta["cost_source"]), **arrays)
        states = int(cached.lengths.sum() + cached.lengths.size)
        if any(len(getattr(cached, name)) != states for name in _ARRAYS[2:]):
            return None
        return cached
    except (OSError, ValueError, KeyError, TypeError, EOFError):
        return None  # absent, unreadable or partial: read the dataset instead


def store_cached(dataset_id: str, requested_source: str, episodes: CachedEpisodes) -> Path | None:
    """Write the copy atomically; returns its folder, or None if it cannot be written.

    Arrays first, ``meta.json`` (the key) last, all in a temp folder that is then renamed
    into place; a copy being replaced is moved aside first and deleted (processes that
    mapped its files keep reading them until they close them)."""
    folder = cache_dir(dataset_id, requested_source)
    tmp: str | None = None
    try:
        folder.parent.mkdir(exist_ok=True)
        tmp = tempfile.mkdtemp(dir=folder.parent, prefix=".tmp-")
        for name in _ARRAYS:
            np.save(Path(tmp) / f"{name}.npy", np.ascontiguousarray(getattr(episodes, name)),
                    allow_pickle=False)
        meta = {"format": _FORMAT, "fingerprint": _fingerprint(dataset_id, requested_source),
                "cost_source": episodes.cost_source}
        (Path(tmp) / _META).write_text(json.dumps(meta))
        if folder.exists():
            aside = tempfile.mkdtemp(dir=folder.parent, prefix=".old-")
            os.replace(folder, Path(aside) / "copy")
            shutil.rmtree(aside, ignore_errors=True)
        os.replace(tmp, folder)
        tmp = None
        _remove_old_formats(folder.parent, requested_source)
    except OSError:
        return None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return folder


def _remove_old_formats(parent: Path, cost_source: str) -> None:
    """Drop the single-file copy versions before 4 wrote (``episodes-<source>.npz``)."""
    old = parent / f"episodes-{cost_source}.npz"
    if old.is_file():
        old.unlink()
