"""D4RL maze2d HDF5 import/export on small files written here with h5py."""

from __future__ import annotations

from pathlib import Path

import h5py
import minari
import numpy as np
import pytest
from helpers_data import build_tiny_pointmaze

from qprl_offline.data.d4rl import export_d4rl, import_d4rl, split_d4rl
from qprl_offline.data.storage import read_qprl_metadata
from qprl_offline.errors import QPRLError

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs


def _maze2d_arrays(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """One continuing trajectory of 40 rows: goal changes after rows 9 and 24, timeout at 31."""
    n = 40
    # a short walk in UMaze's top corridor (cell (1, 2) is at x, y = 0, 1)
    qpos = np.array([0.0, 1.0]) + np.cumsum(rng.normal(0, 0.03, (n, 2)), axis=0)
    qvel = rng.normal(0, 1, (n, 2))
    goal = np.zeros((n, 2))
    goal[:10] = [1.0, 1.0]
    goal[10:25] = [-1.0, 0.5]
    goal[25:] = [0.0, -1.0]
    timeouts = np.zeros(n, bool)
    timeouts[31] = True
    return {
        "observations": np.concatenate([qpos, qvel], axis=1),
        "actions": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
        "rewards": rng.uniform(0, 1, n),
        "terminals": np.zeros(n, bool),
        "timeouts": timeouts,
        "infos/goal": goal,
        "infos/qpos": qpos,
        "infos/qvel": qvel,
    }


def _write(file: Path, arrays: dict[str, np.ndarray]) -> Path:
    with h5py.File(file, "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v)
    return file


def test_import_cuts_at_goal_changes_and_timeouts(tmp_path: Path, minari_root: Path) -> None:
    arrays = _maze2d_arrays(np.random.default_rng(0))
    file = _write(tmp_path / "maze2d-umaze-v1.hdf5", arrays)
    import_d4rl(file, "d4rl/maze2d-umaze-v1", maze_map="umaze")
    ds = minari.load_dataset("d4rl/maze2d-umaze-v1")
    episodes = list(ds.iterate_episodes())
    # Cuts after rows 9 (goal), 24 (goal), 31 (timeout); the last row has no successor.
    assert [len(e) for e in episodes] == [10, 15, 7, 7]
    assert ds.total_steps == 39
    assert [bool(e.terminations[-1]) for e in episodes] == [True, True, False, False]
    assert [bool(e.truncations[-1]) for e in episodes] == [False, False, True, True]
    starts = [0, 10, 25, 32]
    obs = arrays["observations"]
    for ep, s in zip(episodes, starts, strict=True):
        t = len(ep)
        np.testing.assert_array_equal(ep.observations["observation"], obs[s : s + t + 1])
        np.testing.assert_array_equal(ep.observations["achieved_goal"], obs[s : s + t + 1, :2])
        np.testing.assert_array_equal(ep.observations["desired_goal"],
                                      np.repeat(arrays["infos/goal"][s][None], t + 1, axis=0))
        np.testing.assert_array_equal(ep.actions, arrays["actions"][s : s + t])
        # maze2d rewards[t] is for moving into row t, so step t gets rewards[t + 1].
        np.testing.assert_array_equal(ep.rewards, arrays["rewards"][s + 1 : s + t + 1])
        np.testing.assert_array_equal(ep.infos["qpos"], arrays["infos/qpos"][s : s + t + 1])
    meta = read_qprl_metadata(ds)
    assert meta["origin"] == "d4rl-import" and meta["env_id"] == "PointMaze_UMaze-v3"
    env = ds.recover_environment(eval_env=True)
    assert env.spec.max_episode_steps == 300
    env.close()


def test_export_then_import_round_trips(tmp_path: Path, minari_root: Path) -> None:
    arrays = _maze2d_arrays(np.random.default_rng(1))
    _write(tmp_path / "in.hdf5", arrays)
    import_d4rl(tmp_path / "in.hdf5", "d4rl/a-v0")
    export_d4rl("d4rl/a-v0", tmp_path / "out.hdf5")
    with h5py.File(tmp_path / "out.hdf5", "r") as f:
        for key in ("observations", "infos/goal", "infos/qpos", "infos/qvel", "terminals"):
            np.testing.assert_array_equal(f[key][()], arrays[key])
        np.testing.assert_array_equal(f["actions"][:-1], arrays["actions"][:-1])
        np.testing.assert_array_equal(f["rewards"][1:], arrays["rewards"][1:])
    import_d4rl(tmp_path / "out.hdf5", "d4rl/b-v0")
    a = list(minari.load_dataset("d4rl/a-v0").iterate_episodes())
    b = list(minari.load_dataset("d4rl/b-v0").iterate_episodes())
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.observations["observation"], y.observations["observation"])
        np.testing.assert_array_equal(x.observations["desired_goal"],
                                      y.observations["desired_goal"])
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.rewards, y.rewards)
        np.testing.assert_array_equal(x.terminations, y.terminations)
        np.testing.assert_array_equal(x.truncations, y.truncations)


def test_collected_dataset_round_trips_through_d4rl(tmp_path: Path, minari_root: Path) -> None:
    (raw_id,) = build_tiny_pointmaze(steps=1200, relabel_cost=None)
    export_d4rl(raw_id, tmp_path / "x.hdf5")
    import_d4rl(tmp_path / "x.hdf5", "d4rl/x-v0", env_id="PointMaze_UMaze-v3")
    src = list(minari.load_dataset(raw_id).iterate_episodes())
    back = list(minari.load_dataset("d4rl/x-v0").iterate_episodes())
    assert [len(e) for e in src] == [len(e) for e in back]
    for x, y in zip(src, back, strict=True):
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(x.observations[key], y.observations[key])
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.rewards, y.rewards)
        np.testing.assert_array_equal(x.terminations, y.terminations)
        np.testing.assert_array_equal(x.truncations, y.truncations)
    assert read_qprl_metadata("d4rl/x-v0")["env_kwargs"]["maze_map"][0] == [1, 1, 1, 1, 1]


@pytest.mark.parametrize("key", ["observations", "actions", "timeouts", "infos/goal"])
def test_missing_key_is_named(key: str, tmp_path: Path, minari_root: Path) -> None:
    arrays = _maze2d_arrays(np.random.default_rng(2))
    del arrays[key]
    file = _write(tmp_path / "m.hdf5", arrays)
    with pytest.raises(QPRLError, match=f"lacks the key '{key}'"):
        import_d4rl(file, "d4rl/m-v0")
    assert list(minari_root.iterdir()) == []


@pytest.mark.parametrize(
    "key,value,match",
    [
        ("infos/goal", np.zeros((40, 3)), "'infos/goal' has shape \\(40, 3\\)"),
        ("actions", np.zeros((39, 2)), "'actions' has shape \\(39, 2\\)"),
        ("rewards", np.zeros((40, 2)), "'rewards' has shape"),
        ("observations", np.zeros(40), "'observations' has shape \\(40,\\)"),
    ],
)
def test_wrong_shape_is_named(key, value, match, tmp_path: Path, minari_root: Path) -> None:
    arrays = _maze2d_arrays(np.random.default_rng(3))
    arrays[key] = value
    with pytest.raises(QPRLError, match=match):
        import_d4rl(_write(tmp_path / "s.hdf5", arrays), "d4rl/s-v0")


def test_nan_corrupt_and_missing_files(tmp_path: Path, minari_root: Path) -> None:
    arrays = _maze2d_arrays(np.random.default_rng(4))
    arrays["observations"][17, 2] = np.inf
    with pytest.raises(QPRLError, match="'observations' holds NaN or inf at row 17"):
        import_d4rl(_write(tmp_path / "n.hdf5", arrays), "d4rl/n-v0")
    good = _write(tmp_path / "g.hdf5", _maze2d_arrays(np.random.default_rng(5)))
    cut = tmp_path / "cut.hdf5"
    cut.write_bytes(good.read_bytes()[:1500])
    with pytest.raises(QPRLError, match="truncated or corrupt"):
        import_d4rl(cut, "d4rl/c-v0")
    with pytest.raises(QPRLError, match="does not exist"):
        import_d4rl(tmp_path / "nope.hdf5", "d4rl/c-v0")
    wide = _maze2d_arrays(np.random.default_rng(6))
    wide["observations"] = np.concatenate([wide["observations"], np.zeros((40, 2))], axis=1)
    with pytest.raises(QPRLError, match="observations of width 6"):
        import_d4rl(_write(tmp_path / "w.hdf5", wide), "d4rl/c-v0", env_id="PointMaze_UMaze-v3")
    with pytest.raises(QPRLError, match="Unknown gymnasium env id"):
        import_d4rl(good, "d4rl/c-v0", env_id="PointMaze_Nowhere-v3")
    with pytest.raises(QPRLError, match="Unknown maze map name"):
        import_d4rl(good, "d4rl/c-v0", maze_map="twisty")
    assert not any(p.name.startswith(".qprl") for p in minari_root.rglob("*"))
    assert not (minari_root / "d4rl" / "c-v0").exists()


def test_split_puts_boundary_transition_in_the_closing_episode() -> None:
    arrays = _maze2d_arrays(np.random.default_rng(6))
    episodes = split_d4rl(arrays)
    # Each episode's last observation is the next one's first (one continuing trajectory).
    for a, b in zip(episodes[:-1], episodes[1:], strict=True):
        np.testing.assert_array_equal(a.observations["observation"][-1],
                                      b.observations["observation"][0])


def _u_walk(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays with positions along UMaze's U (top corridor, right side, bottom)."""
    n = len(arrays["observations"])
    legs = [np.linspace([-1, 1], [1, 1], n // 3), np.linspace([1, 1], [1, -1], n // 3)]
    path = np.concatenate([*legs, np.linspace([1, -1], [-1, -1], n - 2 * (n // 3))])
    out = dict(arrays)
    out["observations"] = np.concatenate([path, arrays["observations"][:, 2:]], axis=1)
    out["infos/qpos"] = path
    return out


def test_import_refuses_what_it_cannot_store_faithfully(tmp_path: Path,
                                                        minari_root: Path) -> None:
    base = _u_walk(_maze2d_arrays(np.random.default_rng(0)))
    import_d4rl(_write(tmp_path / "ok.hdf5", base), "d4rl/ok-v0", maze_map="umaze")
    cases = {
        "nan-reward": ({**base, "rewards": np.where(np.arange(40) == 7, np.nan,
                                                     base["rewards"])}, {"maze_map": "umaze"},
                       r"'rewards' holds NaN or inf at row 7"),
        "bytes": ({**base, "observations": base["observations"].astype("S8")},
                  {"maze_map": "umaze"}, r"holds \|S8 values, not numbers"),
        "big-actions": ({**base, "actions": base["actions"] * 1e6}, {"maze_map": "umaze"},
                        r"action rows lie outside the env's action space \[-1, 1\]"),
        "wrong-maze": (base, {"maze_map": "large"}, r"does not fit the maze 'large'"),
        "cartpole": (base, {"env_id": "CartPole-v1"}, r"cannot be made as a maze2d env"),
    }
    for name, (arrays, kwargs, match) in cases.items():
        with pytest.raises(QPRLError, match=match):
            import_d4rl(_write(tmp_path / f"{name}.hdf5", arrays), f"d4rl/{name}-v0", **kwargs)
        assert not (minari_root / "d4rl" / f"{name}-v0").exists()  # nothing half-written
