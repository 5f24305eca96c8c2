"""Writing and reading Minari datasets through Minari's own API, safely.

Every dataset this library writes is a plain Minari (hdf5) dataset that
``minari.load_dataset(id)`` opens without this library installed. Writes are
atomic: the dataset is created in a hidden temporary folder inside
``datasets_root()`` (Minari skips hidden folders) and renamed into place, so a
crash or a bad input never leaves a half-written dataset behind.

Reading goes through :func:`load_dataset`, which turns Minari's and h5py's
exceptions into :class:`~qprl_offline.errors.QPRLError` messages that say what
was searched and how to fix it.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import os
import shutil
import socket
import tempfile
import warnings
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import h5py
import minari
import numpy as np
from gymnasium.envs.registration import EnvSpec
from tqdm.auto import tqdm

from qprl_offline.data.recipes import build_hint
from qprl_offline.episodes import EpisodeArrays, leaves
from qprl_offline.errors import QPRLError
from qprl_offline.paths import dataset_dir, datasets_root, validate_dataset_id
from qprl_offline.plain import to_plain
from qprl_offline.version import __version__

GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")
"""Observation dict keys of a goal-conditioned (gymnasium-robotics GoalEnv) dataset."""

AUTHOR = "qprl-offline"
QPRL_KEY = "qprl"
"""Top-level metadata key that holds this library's provenance (see read_qprl_metadata)."""

_REQUIRED_PACKAGES = ("minari", "gymnasium", "gymnasium-robotics", "mujoco", "numpy")
"""Packages needed to load the data and recover its env; pinned into Minari's ``requirements``."""
_OPTIONAL_PACKAGES = ("torch", "h5py", "box2d", "pygame-ce")
"""Recorded in ``qprl.versions`` only: Minari warns about missing ``requirements``."""
_MAIN_FILE = "main_data.hdf5"
_TMP_PREFIX = ".qprl-tmp-"
_OLD_PREFIX = ".qprl-old-"
_TARGET_FILE = "target"
"""In a moved-aside folder: the path the old dataset came from (to put it back)."""
_WRITE_CHUNK = 1000
"""Episodes per Minari ``update_episodes`` call (progress granularity when writing)."""


# ----- provenance ---------------------------------------------------------------------------


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def requirements() -> list[str]:
    """Pinned versions of the packages that load the data and rebuild its env (pip style)."""
    return [f"{p}=={v}" for p in _REQUIRED_PACKAGES if (v := _version(p)) is not None]


def dependency_versions() -> dict[str, str]:
    """Every relevant installed version, this library's included, for ``qprl.versions``."""
    out = {"qprl-offline": __version__}
    for p in _REQUIRED_PACKAGES + _OPTIONAL_PACKAGES:
        if (v := _version(p)) is not None:
            out[p] = v
    return out


# ----- writing ------------------------------------------------------------------------------


def ensure_writable(dataset_id: str, force: bool = False) -> Path:
    """Fail early (before minutes of collection) if ``dataset_id`` exists and not ``force``."""
    path = dataset_dir(dataset_id)
    if path.exists() and not force:
        raise QPRLError(
            f"Dataset {dataset_id!r} already exists at {path}. Pass --force (force=True) to "
            "replace it, or choose another output id (e.g. bump the -vN version)."
        )
    return path


@contextlib.contextmanager
def _minari_root(path: Path) -> Iterator[None]:
    """Point Minari's own path lookup at ``path`` for the duration of a write."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def write_dataset(
    dataset_id: str,
    episodes: Iterable[EpisodeArrays],
    *,
    observation_space: gym.Space,
    action_space: gym.Space,
    env_spec: EnvSpec | None,
    eval_env_spec: EnvSpec | None,
    description: str,
    qprl_metadata: Mapping[str, Any],
    algorithm_name: str | None = None,
    force: bool = False,
    progress: bool = False,
) -> Path:
    """Create a Minari hdf5 dataset atomically and return its folder.

    The data goes through ``minari.create_dataset_from_buffers`` into a hidden temporary
    folder under ``datasets_root()``; only when everything is written is it renamed into
    place. With ``force`` an existing dataset is moved aside, replaced, then deleted.
    ``qprl_metadata`` is stored under the metadata key ``qprl`` with library and dependency
    versions added.
    """
    recover_interrupted_writes()
    final = ensure_writable(dataset_id, force)
    root = datasets_root()
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{_writer()}-", dir=root))
    try:
        episodes_list = list(episodes)
        buffers = [ep.to_buffer() for ep in episodes_list]
        if not buffers:
            raise QPRLError(f"Refusing to write dataset {dataset_id!r} with no episodes.")
        meta = {"library_version": __version__, "versions": dependency_versions()}
        meta.update(to_plain(dict(qprl_metadata)))
        meta["summary"] = summarize_episodes(episodes_list)
        chunks = [buffers[i : i + _WRITE_CHUNK] for i in range(0, len(buffers), _WRITE_CHUNK)]
        with (
            _minari_root(tmp),
            warnings.catch_warnings(),
            tqdm(total=sum(len(b) for b in buffers), unit="step", desc=f"write {dataset_id}",
                 disable=not progress) as bar,
        ):
            # Minari warns about every metadata field left unset (email, permalink).
            warnings.simplefilter("ignore", UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=chunks[0],
                env=env_spec,
                eval_env=eval_env_spec,
                algorithm_name=algorithm_name,
                author=AUTHOR,
                observation_space=observation_space,
                action_space=action_space,
                description=description,
                data_format="hdf5",
                requirements=requirements(),
            )
            bar.update(sum(len(b) for b in chunks[0]))
            for chunk in chunks[1:]:
                dataset.storage.update_episodes(chunk)
                bar.update(sum(len(b) for b in chunk))
            dataset.storage.update_metadata({QPRL_KEY: meta})
        _ensure_namespace(dataset_id)
        _move_into_place(tmp / dataset_id, final, force)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def summarize_episodes(episodes: Iterable[EpisodeArrays]) -> dict[str, Any]:
    """Counts and means that ``qprl dataset info`` shows, stored at write time (``qprl.summary``)
    so that inspecting a million-step dataset does not mean reading all of it."""
    lengths, terminated, returns = [], 0, 0.0
    cost, entries, has_cost = 0.0, 0, False
    successes: int | None = None  # episodes whose last is_success info is set (Fetch)
    for ep in episodes:
        lengths.append(len(ep))
        terminated += int(bool(np.asarray(ep.terminations)[-1]))
        if "is_success" in ep.infos:
            successes = (successes or 0) + int(bool(np.asarray(ep.infos["is_success"])[-1]))
        returns += float(np.sum(ep.rewards))
        if "cost" in ep.infos:
            has_cost = True
            cost += float(np.sum(np.asarray(ep.infos["cost"])[1:]))
            if "hazard_entry" in ep.infos:
                entries += int(np.sum(ep.infos["hazard_entry"]))
    if not lengths:
        return {"episodes": 0, "steps": 0}
    steps = int(sum(lengths))
    out: dict[str, Any] = {
        "episodes": len(lengths),
        "steps": steps,
        "episode_length": {"mean": steps / len(lengths), "min": min(lengths),
                           "max": max(lengths)},
        "terminated": terminated,
        "mean_return": returns / len(lengths),
    }
    if successes is not None:
        out["successful"] = successes
    if has_cost:
        out["mean_step_cost"] = cost / steps
        out["hazard_entries"] = entries
    return out


def _ensure_namespace(dataset_id: str) -> None:
    """Register the id's namespace in the real root, as Minari would have (for `minari list`)."""
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.namespace import create_namespace, list_local_namespaces

    namespace = parse_dataset_id(dataset_id)[0]
    if namespace is not None and namespace not in list_local_namespaces():
        with contextlib.suppress(ValueError):  # created meanwhile by another process
            create_namespace(namespace)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _writer() -> str:
    """``pid@host`` of this process: who a temporary folder belongs to."""
    return f"{os.getpid()}@{socket.gethostname().replace('-', '_')}"


def _owner(folder: Path, prefix: str) -> tuple[int, str] | None:
    """The (pid, host) a temporary folder was made by, or None for a name of another form."""
    head = folder.name[len(prefix):].rsplit("-", 1)[0]
    pid, _, host = head.partition("@")
    return (int(pid), host) if pid.isdigit() else None


def recover_interrupted_writes() -> list[str]:
    """Clean up after writes a crash (``kill -9``, power loss) interrupted, as the next write
    starts: temporary folders of dead processes are removed, and a dataset that a ``--force``
    replace had moved aside is put back where its replacement never arrived. Returns what was
    done, one line each."""
    root = datasets_root()
    done: list[str] = []
    if not root.is_dir():
        return done
    for folder in sorted(root.iterdir()):
        name = folder.name
        if not folder.is_dir() or not name.startswith((_TMP_PREFIX, _OLD_PREFIX)):
            continue
        prefix = _TMP_PREFIX if name.startswith(_TMP_PREFIX) else _OLD_PREFIX
        owner = _owner(folder, prefix)
        here = _writer().split("@", 1)[1]
        if owner is not None and (owner[1] not in ("", here) or _alive(owner[0])):
            continue  # a write in progress, here or on another machine sharing the folder
        target_file = folder / _TARGET_FILE
        if prefix == _OLD_PREFIX and target_file.is_file() and (folder / "old").is_dir():
            target = Path(target_file.read_text().strip())
            if not target.exists():
                target.parent.mkdir(parents=True, exist_ok=True)
                os.rename(folder / "old", target)
                done.append(f"restored {target} (a --force replace was interrupted)")
        shutil.rmtree(folder, ignore_errors=True)
        done.append(f"removed {folder} (left by an interrupted write)")
    return done


def _move_into_place(src: Path, final: Path, force: bool) -> None:
    final.parent.mkdir(parents=True, exist_ok=True)
    if not final.exists():
        os.rename(src, final)
        return
    if not force:
        raise QPRLError(
            f"Dataset folder {final} appeared while writing; pass --force to replace it."
        )
    holder = Path(tempfile.mkdtemp(prefix=f"{_OLD_PREFIX}{_writer()}-", dir=datasets_root()))
    (holder / _TARGET_FILE).write_text(str(final))
    aside = holder / "old"
    os.rename(final, aside)
    try:
        os.rename(src, final)
    except BaseException:
        os.rename(aside, final)  # put the old dataset back
        raise
    finally:
        shutil.rmtree(aside.parent, ignore_errors=True)


# ----- reading ------------------------------------------------------------------------------


def _missing_message(dataset_id: str, path: Path) -> str:
    env_value = os.environ.get("MINARI_DATASETS_PATH")
    where = (
        f"MINARI_DATASETS_PATH={env_value}"
        if env_value
        else "MINARI_DATASETS_PATH is unset, so Minari's default ~/.minari/datasets is used"
    )
    return (
        f"Dataset {dataset_id!r} not found: searched {path} ({where}). {build_hint(dataset_id)}"
    )


def _corrupt_message(dataset_id: str, file: Path, detail: str) -> str:
    return (
        f"Dataset {dataset_id!r} is unreadable: {file} is truncated or corrupt ({detail}). "
        "Rebuild it with the same command and --force (e.g. `qprl dataset build RECIPE.yaml "
        "--force`), or delete the folder."
    )


def load_dataset(dataset_id: str, require_goals: bool = False) -> minari.MinariDataset:
    """``minari.load_dataset`` with user-facing errors and an integrity check.

    Missing ids say which path was searched and which command builds them; unreadable
    metadata or hdf5 files name the file and suggest rebuilding with --force. With
    ``require_goals`` the observations must be goal dicts (see require_goal_observations).
    """
    validate_dataset_id(dataset_id)
    path = dataset_dir(dataset_id)
    data_path = path / "data"
    meta_file = data_path / "metadata.json"
    if not meta_file.is_file() and not path.exists():
        recover_interrupted_writes()  # a --force replace stopped half-way puts it back
    if not meta_file.is_file():
        raise QPRLError(_missing_message(dataset_id, path))
    try:
        metadata = json.loads(meta_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise QPRLError(_corrupt_message(dataset_id, meta_file, str(err))) from None
    if metadata.get("data_format", "hdf5") == "hdf5":
        _check_hdf5(dataset_id, data_path / _MAIN_FILE, metadata)
    try:
        dataset = minari.load_dataset(dataset_id)
    except (OSError, ValueError, KeyError, TypeError, AssertionError) as err:
        detail = f"{type(err).__name__}: {err}"
        raise QPRLError(_corrupt_message(dataset_id, meta_file, detail)) from None
    if require_goals:
        require_goal_observations(dataset)
    return dataset


def _check_hdf5(dataset_id: str, file: Path, metadata: Mapping[str, Any]) -> None:
    expected = metadata.get("total_episodes")
    try:
        with h5py.File(file, "r") as f:
            found = sum(1 for k in f.keys() if k.startswith("episode_"))
            if found and found == expected:
                f[f"episode_{found - 1}"]["rewards"][()]  # touches data at the end of the file
    except (OSError, KeyError) as err:
        raise QPRLError(_corrupt_message(dataset_id, file, str(err))) from None
    if isinstance(expected, int) and found != expected:
        raise QPRLError(
            _corrupt_message(
                dataset_id, file, f"metadata says {expected} episodes, file holds {found}"
            )
        )


def require_goal_observations(dataset: minari.MinariDataset) -> gym.spaces.Dict:
    """Check that observations are goal dicts (observation, achieved_goal, desired_goal)."""
    space = dataset.observation_space
    keys = set(space.spaces) if isinstance(space, gym.spaces.Dict) else set()
    if not set(GOAL_KEYS) <= keys or not all(
        isinstance(space.spaces[k], gym.spaces.Box) for k in GOAL_KEYS
    ):
        raise QPRLError(
            f"Dataset {dataset.spec.dataset_id!r} does not have goal-dict observations: its "
            f"observation space is {space}. Goal-conditioned training needs a Dict space with "
            f"Box entries {list(GOAL_KEYS)} (the gymnasium-robotics GoalEnv layout). Use a "
            "goal-conditioned dataset, or convert a D4RL maze2d file with `qprl dataset "
            "import-d4rl FILE --out ID`."
        )
    return space


def read_qprl_metadata(dataset: minari.MinariDataset | str) -> dict[str, Any]:
    """This library's provenance block (``{}`` for datasets written by others)."""
    if isinstance(dataset, str):
        dataset = load_dataset(dataset)
    value = dataset.storage.metadata.get(QPRL_KEY, {})
    return dict(value) if isinstance(value, Mapping) else {}


def iter_episodes(dataset: minari.MinariDataset) -> Iterator[EpisodeArrays]:
    """All episodes as :class:`EpisodeArrays`, reading the file once (not once per episode)."""
    dataset_id = dataset.spec.dataset_id
    try:
        for ep in dataset.storage.get_episodes(list(dataset.episode_indices)):
            yield EpisodeArrays(
                observations=ep["observations"],
                actions=ep["actions"],
                rewards=ep["rewards"],
                terminations=ep["terminations"],
                truncations=ep["truncations"],
                infos=_aligned_infos(ep.get("infos") or {}, len(ep["rewards"])),
                id=int(ep["id"]),
            )
    except OSError as err:
        file = Path(dataset.storage.data_path) / _MAIN_FILE
        raise QPRLError(_corrupt_message(dataset_id, file, str(err))) from None


def _aligned_infos(infos: Mapping[str, Any], steps: int) -> dict[str, Any]:
    """Keep only info entries with T + 1 rows (foreign datasets may store others)."""
    out: dict[str, Any] = {}
    for k, v in infos.items():
        if isinstance(v, Mapping):
            sub = _aligned_infos(v, steps)
            if sub:
                out[k] = sub
        elif np.ndim(v) >= 1 and len(v) == steps + 1:
            out[k] = np.asarray(v)
    return out


def check_finite(dataset: minari.MinariDataset) -> None:
    """Raise naming the first episode (and step) whose observations or actions hold NaN/inf."""
    for ep in iter_episodes(dataset):
        for name, arr in [*leaves(ep.observations, "observations"), ("actions", ep.actions)]:
            if not np.issubdtype(arr.dtype, np.number):
                continue
            bad = ~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1)
            if bad.any():
                step = int(np.argmax(bad))
                raise QPRLError(
                    f"Dataset {dataset.spec.dataset_id!r}: episode {ep.id} has NaN or inf in "
                    f"{name} at step {step}. Rebuild the dataset, or drop that episode "
                    "(e.g. with minari's filter_episodes) before training."
                )


def list_datasets() -> dict[str, dict[str, Any]]:
    """Local dataset ids and their Minari metadata (misconfigured folders are skipped)."""
    root = datasets_root()
    if not root.exists():
        return {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dict(minari.list_local_datasets())
