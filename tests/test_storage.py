"""Minari storage: atomic writes, clear load errors, metadata, finiteness checks.

These use small synthetic episodes (no simulator), so they are fast; the simulator
round trip is in test_build.py.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
import pytest
from minari.data_collector import EpisodeBuffer

from qprl_offline.data.storage import (
    check_finite,
    ensure_writable,
    iter_episodes,
    load_dataset,
    read_qprl_metadata,
    require_goal_observations,
    requirements,
    write_dataset,
)
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import make_env_spec

BOX2 = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
GOAL_SPACE = gym.spaces.Dict(
    {
        "achieved_goal": BOX2,
        "desired_goal": BOX2,
        "observation": gym.spaces.Box(-np.inf, np.inf, (4,), np.float64),
    }
)
ACTION_SPACE = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def _episode(steps: int, rng: np.random.Generator, nan_at: int | None = None) -> EpisodeArrays:
    obs = rng.normal(size=(steps + 1, 4))
    if nan_at is not None:
        obs[nan_at, 1] = np.nan
    term = np.zeros(steps, bool)
    term[-1] = True
    return EpisodeArrays(
        observations={
            "achieved_goal": obs[:, :2].copy(),
            "desired_goal": np.repeat(rng.normal(size=(1, 2)), steps + 1, axis=0),
            "observation": obs,
        },
        actions=rng.uniform(-1, 1, size=(steps, 2)).astype(np.float32),
        rewards=rng.normal(size=steps),
        terminations=term,
        truncations=np.zeros(steps, bool),
        infos={"success": np.zeros(steps + 1, bool)},
    )


def _write(dataset_id: str, episodes: list[EpisodeArrays], force: bool = False, **extra) -> Path:
    return write_dataset(
        dataset_id,
        episodes,
        observation_space=GOAL_SPACE,
        action_space=ACTION_SPACE,
        env_spec=None,
        eval_env_spec=None,
        description="synthetic test data",
        qprl_metadata={"kind": "raw", "seed": 3, **extra},
        force=force,
    )


def _entries(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_round_trip_through_plain_minari(minari_root: Path) -> None:
    rng = np.random.default_rng(0)
    episodes = [_episode(n, rng) for n in (5, 9, 3)]
    path = _write("qprl/syn-v0", episodes)
    assert path == minari_root / "qprl" / "syn-v0"
    ds = minari.load_dataset("qprl/syn-v0")  # plain Minari, no qprl code
    assert ds.total_episodes == 3 and ds.total_steps == 17
    for want, got in zip(episodes, ds.iterate_episodes(), strict=True):
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(got.observations[key], want.observations[key])
        np.testing.assert_array_equal(got.actions, want.actions)
        np.testing.assert_array_equal(got.rewards, want.rewards)
        np.testing.assert_array_equal(got.terminations, want.terminations)
        assert got.infos["success"].shape == (len(want) + 1,)
    meta = ds.storage.metadata
    assert meta["author"] == {"qprl-offline"}
    assert meta["description"] == "synthetic test data"
    assert meta["data_format"] == "hdf5"
    assert any(r.startswith("minari==") for r in meta["requirements"])
    assert any(r.startswith("mujoco==") for r in meta["requirements"])
    qprl = read_qprl_metadata(ds)
    assert qprl["kind"] == "raw" and qprl["seed"] == 3
    assert qprl["versions"]["minari"] == minari.__version__
    # The namespace is registered, so `minari list` shows the dataset.
    assert "qprl/syn-v0" in minari.list_local_datasets()
    # Our reader agrees with Minari's.
    ours = list(iter_episodes(load_dataset("qprl/syn-v0", require_goals=True)))
    np.testing.assert_array_equal(ours[1].observations["observation"],
                                  episodes[1].observations["observation"])


def test_requirements_are_pinned() -> None:
    reqs = requirements()
    names = {r.split("==")[0] for r in reqs}
    assert {"minari", "gymnasium", "gymnasium-robotics", "mujoco", "numpy"} <= names
    assert all("==" in r for r in reqs)


def test_existing_id_needs_force_and_force_replaces(minari_root: Path) -> None:
    rng = np.random.default_rng(1)
    _write("qprl/syn-v0", [_episode(4, rng)])
    with pytest.raises(QPRLError, match="--force"):
        _write("qprl/syn-v0", [_episode(6, rng)])
    assert minari.load_dataset("qprl/syn-v0").total_steps == 4  # untouched
    _write("qprl/syn-v0", [_episode(6, rng), _episode(2, rng)], force=True)
    ds = minari.load_dataset("qprl/syn-v0")
    assert ds.total_episodes == 2 and ds.total_steps == 8
    assert not [e for e in _entries(minari_root) if e.startswith(".qprl")]


def test_failed_write_leaves_nothing_behind(minari_root: Path) -> None:
    rng = np.random.default_rng(2)

    def broken():
        yield _episode(4, rng)
        raise RuntimeError("collector crashed")

    with pytest.raises(RuntimeError):
        _write("qprl/syn-v0", broken())
    assert _entries(minari_root) == []
    # With --force over an existing dataset, a failure keeps the old one intact.
    _write("qprl/syn-v0", [_episode(5, rng)])
    before = _entries(minari_root)
    with pytest.raises(RuntimeError):
        _write("qprl/syn-v0", broken(), force=True)
    assert _entries(minari_root) == before
    assert load_dataset("qprl/syn-v0").total_steps == 5


def test_ensure_writable_checks_before_work(minari_root: Path) -> None:
    ensure_writable("qprl/new-v0")
    _write("qprl/new-v0", [_episode(3, np.random.default_rng(0))])
    with pytest.raises(QPRLError, match="already exists.*--force"):
        ensure_writable("qprl/new-v0")
    ensure_writable("qprl/new-v0", force=True)


def test_missing_id_names_path_env_and_command(minari_root: Path) -> None:
    with pytest.raises(QPRLError) as err:
        load_dataset("qprl/pointmaze-umaze-asym-v0")
    msg = str(err.value)
    assert str(minari_root / "qprl" / "pointmaze-umaze-asym-v0") in msg
    assert f"MINARI_DATASETS_PATH={minari_root}" in msg
    assert "qprl dataset build" in msg and "pointmaze-umaze.yaml" in msg
    with pytest.raises(QPRLError, match="qprl dataset build RECIPE.yaml"):
        load_dataset("someone/unknown-v3")


@pytest.mark.parametrize("bad_id", ["../escape-v0", "qprl/../../x-v0", "/abs/path-v0", "noversion"])
def test_path_escaping_ids_are_rejected(bad_id: str, minari_root: Path) -> None:
    with pytest.raises(QPRLError, match="dataset id"):
        load_dataset(bad_id)
    with pytest.raises(QPRLError, match="dataset id"):
        _write(bad_id, [_episode(3, np.random.default_rng(0))])
    assert _entries(minari_root) == []


def test_truncated_and_corrupt_hdf5_are_named(minari_root: Path) -> None:
    rng = np.random.default_rng(3)
    path = _write("qprl/syn-v0", [_episode(50, rng) for _ in range(4)])
    file = path / "data" / "main_data.hdf5"
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])
    with pytest.raises(QPRLError) as err:
        load_dataset("qprl/syn-v0")
    assert str(file) in str(err.value) and "--force" in str(err.value)
    file.write_bytes(b"not an hdf5 file at all" * 100)
    with pytest.raises(QPRLError, match="truncated or corrupt"):
        load_dataset("qprl/syn-v0")
    meta = path / "data" / "metadata.json"
    meta.write_text("{ half a json")
    with pytest.raises(QPRLError, match="metadata.json"):
        load_dataset("qprl/syn-v0")


def test_episode_count_mismatch_is_corruption(minari_root: Path) -> None:
    path = _write("qprl/syn-v0", [_episode(5, np.random.default_rng(4))])
    meta_file = path / "data" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    meta["total_episodes"] = 3
    meta_file.write_text(json.dumps(meta))
    with pytest.raises(QPRLError, match="metadata says 3 episodes, file holds 1"):
        load_dataset("qprl/syn-v0")


def test_non_goal_observations_are_rejected(minari_root: Path) -> None:
    # A dataset somebody else wrote with plain Minari and flat observations.
    buffers = [
        EpisodeBuffer(
            observations=np.zeros((4, 3)),
            actions=np.zeros((3, 2), np.float32),
            rewards=np.zeros(3),
            terminations=np.array([False, False, True]),
            truncations=np.zeros(3, bool),
        )
    ]
    with pytest.warns(UserWarning):
        minari.create_dataset_from_buffers(
            "other/flat-v0",
            buffers,
            observation_space=gym.spaces.Box(-1, 1, (3,)),
            action_space=ACTION_SPACE,
            data_format="hdf5",
        )
    ds = load_dataset("other/flat-v0")  # loading works
    assert read_qprl_metadata(ds) == {}  # foreign dataset: no provenance
    with pytest.raises(QPRLError, match="does not have goal-dict observations"):
        require_goal_observations(ds)
    with pytest.raises(QPRLError, match="observation.*achieved_goal.*desired_goal"):
        load_dataset("other/flat-v0", require_goals=True)


def test_check_finite_names_the_episode(minari_root: Path) -> None:
    rng = np.random.default_rng(5)
    _write("qprl/syn-v0", [_episode(5, rng), _episode(5, rng), _episode(7, rng, nan_at=4)])
    with pytest.raises(QPRLError, match=r"episode 2 has NaN or inf in observations.*step 4"):
        check_finite(load_dataset("qprl/syn-v0"))
    _write("qprl/ok-v0", [_episode(5, rng)])
    check_finite(load_dataset("qprl/ok-v0"))  # no error


def test_episode_arrays_check_lengths() -> None:
    rng = np.random.default_rng(6)
    good = _episode(4, rng)
    with pytest.raises(QPRLError, match="T \\+ 1 = 5"):
        EpisodeArrays(
            observations=good.observations["observation"][:-1],
            actions=good.actions,
            rewards=good.rewards,
            terminations=good.terminations,
            truncations=good.truncations,
        )
    with pytest.raises(QPRLError, match="infos"):
        EpisodeArrays(
            observations=good.observations,
            actions=good.actions,
            rewards=good.rewards,
            terminations=good.terminations,
            truncations=good.truncations,
            infos={"success": np.zeros(4, bool)},
        )


def test_env_spec_carries_custom_maze_map() -> None:
    maze = [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    spec = make_env_spec("PointMaze_UMaze-v3", {"maze_map": maze}, 123)
    assert spec.kwargs["maze_map"] == maze and spec.max_episode_steps == 123
    assert json.loads(spec.to_json())["kwargs"]["maze_map"] == maze
    with pytest.raises(QPRLError, match="Unknown gymnasium env id 'PointMaze_Nope-v3'"):
        make_env_spec("PointMaze_Nope-v3")


def test_chunked_writes_keep_episode_order(
    minari_root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import qprl_offline.data.storage as storage

    monkeypatch.setattr(storage, "_WRITE_CHUNK", 2)
    rng = np.random.default_rng(7)
    episodes = [_episode(n, rng) for n in (3, 4, 5, 6, 7)]
    _write("qprl/chunks-v0", episodes)
    ds = minari.load_dataset("qprl/chunks-v0")
    assert ds.total_episodes == 5 and ds.total_steps == 25
    assert [len(e) for e in ds.iterate_episodes()] == [3, 4, 5, 6, 7]
    np.testing.assert_array_equal(ds[4].actions, episodes[4].actions)
    assert read_qprl_metadata(ds)["kind"] == "raw"


def test_summary_is_stored_at_write_time(minari_root: Path) -> None:
    rng = np.random.default_rng(8)
    episodes = [_episode(n, rng) for n in (3, 8, 5)]
    episodes[1] = dataclasses.replace(
        episodes[1],
        terminations=np.zeros(8, bool),
        truncations=np.eye(8, dtype=bool)[-1],
        infos={"success": np.zeros(9, bool), "cost": np.full(9, 0.5),
               "hazard_entry": np.eye(9, dtype=bool)[4]},
    )
    _write("qprl/sum-v0", episodes)
    summary = read_qprl_metadata(load_dataset("qprl/sum-v0"))["summary"]
    assert summary["episodes"] == 3 and summary["steps"] == 16
    assert summary["episode_length"] == {"mean": 16 / 3, "min": 3, "max": 8}
    assert summary["terminated"] == 2
    returns = [float(e.rewards.sum()) for e in episodes]
    assert summary["mean_return"] == pytest.approx(sum(returns) / 3)
    assert summary["mean_step_cost"] == pytest.approx(8 * 0.5 / 16)
    assert summary["hazard_entries"] == 1
