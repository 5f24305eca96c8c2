"""`qprl dataset ...` end to end: success paths print summaries, every user mistake exits 2
with a one-paragraph message on stderr (no traceback) and leaves nothing half-written."""

from __future__ import annotations

from pathlib import Path

import h5py
import minari
import numpy as np
import pytest
import yaml
from helpers_data import COSTS, build_tiny_pointmaze

from qprl_offline.cli import main
from qprl_offline.data.recipes import REPO_ROOT

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["dataset", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _fails(capsys: pytest.CaptureFixture[str], *argv: str, match: str) -> str:
    code, _, err = _run(capsys, *argv)
    assert code == 2, err
    assert "Traceback" not in err
    # One "error: ..." paragraph, on its own lines (after any progress bar).
    assert err.startswith("error: ") or "\nerror: " in err, err
    assert _flat(match) in _flat(err), err  # the message is wrapped at spaces and hyphens
    return err


def _flat(text: str) -> str:
    return "".join(text.split())


def _snapshot(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _recipe(tmp_path: Path, **overrides) -> Path:
    data = {
        "dataset_id": "qprl/cli-v0",
        "maze_map": "umaze",
        "total_steps": 800,
        "num_workers": 1,
        "relabel": [{"cost": str(COSTS / "umaze-asym.yaml"), "dataset_id": "qprl/cli-asym-v0"}],
    }
    data.update(overrides)
    file = tmp_path / "recipe.yaml"
    file.write_text(yaml.safe_dump(data, sort_keys=False))
    return file


def test_build_info_list_relabel_export_import(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, minari_root: Path
) -> None:
    code, out, err = _run(capsys, "build", str(_recipe(tmp_path)), "--no-progress")
    assert code == 0, err
    assert "built qprl/cli-v0" in out and "relabelled -> qprl/cli-asym-v0" in out
    assert minari.load_dataset("qprl/cli-asym-v0").total_steps == 800

    code, out, _ = _run(capsys, "info", "qprl/cli-asym-v0")
    assert code == 0
    for needle in ("episodes", "steps        800", "observations Dict(", "kind         relabelled",
                   "source       qprl/cli-v0", "cost model   umaze-asym (asymmetric",
                   "requirements minari==", "eval env     PointMaze_UMaze-v3", "hazard entries"):
        assert needle in out, needle

    code, out, _ = _run(capsys, "list")
    assert code == 0 and "qprl/cli-v0" in out and "relabelled" in out

    code, out, _ = _run(capsys, "relabel", "qprl/cli-v0", "--cost", str(COSTS / "umaze-sym.yaml"),
                        "--out", "qprl/cli-sym-v0")
    assert code == 0 and "qprl/cli-sym-v0" in out

    file = tmp_path / "export.hdf5"
    code, _, _ = _run(capsys, "export-d4rl", "qprl/cli-v0", "--out", str(file))
    assert code == 0
    with h5py.File(file, "r") as f:
        assert f["observations"].shape == (801, 4)
    code, out, _ = _run(capsys, "import-d4rl", str(file), "--out", "d4rl/back-v0",
                        "--maze-map", "umaze")
    assert code == 0 and "d4rl/back-v0" in out
    assert minari.load_dataset("d4rl/back-v0").total_steps == 800


def test_build_steps_and_workers_override(capsys, tmp_path: Path, minari_root: Path) -> None:
    code, out, err = _run(capsys, "build", str(_recipe(tmp_path, relabel=[])), "--steps", "300",
                          "--workers", "2", "--no-progress")
    assert code == 0, err
    meta = minari.load_dataset("qprl/cli-v0").storage.metadata["qprl"]
    assert meta["recipe"]["total_steps"] == 300 and meta["recipe"]["num_workers"] == 2
    _fails(capsys, "build", str(_recipe(tmp_path)), "--steps", "0", match="--steps must be")


def test_missing_dataset(capsys, minari_root: Path) -> None:
    err = _fails(capsys, "info", "qprl/pointmaze-medium-sym-v0", match="not found: searched")
    flat = _flat(err)
    assert _flat(str(minari_root / "qprl" / "pointmaze-medium-sym-v0")) in flat
    assert _flat(f"MINARI_DATASETS_PATH={minari_root}") in flat
    assert "qprldatasetbuild" in flat and "pointmaze-medium.yaml" in flat
    _fails(capsys, "relabel", "qprl/nothing-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "qprl/o-v0", match="not found")
    _fails(capsys, "export-d4rl", "qprl/nothing-v0", "--out", "x.hdf5", match="not found")


def test_path_escaping_ids(capsys, tmp_path: Path, minari_root: Path) -> None:
    _fails(capsys, "info", "../../etc-v0", match="Invalid dataset id")
    _fails(capsys, "build", str(_recipe(tmp_path, dataset_id="../out-v0")),
           match="Invalid dataset id")
    build_tiny_pointmaze("qprl/src-v0", steps=200, relabel_cost=None)
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "qprl/../../../tmp/x-v0", match="Invalid dataset id")
    assert not (minari_root.parent / "out-v0").exists()


def test_no_goal_dict_observations(capsys, minari_root: Path) -> None:
    import gymnasium as gym
    from minari.data_collector import EpisodeBuffer

    buf = EpisodeBuffer(observations=np.zeros((3, 4)), actions=np.zeros((2, 2), np.float32),
                        rewards=np.zeros(2), terminations=np.array([False, True]),
                        truncations=np.zeros(2, bool))
    with pytest.warns(UserWarning):
        minari.create_dataset_from_buffers(
            "other/flat-v0", [buf], observation_space=gym.spaces.Box(-1, 1, (4,)),
            action_space=gym.spaces.Box(-1, 1, (2,)), data_format="hdf5")
    code, out, _ = _run(capsys, "info", "other/flat-v0")  # foreign data can be inspected
    assert code == 0 and "kind         foreign" in out and "1 of 1 end at their goal" in out
    _fails(capsys, "relabel", "other/flat-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "other/flat-asym-v0", match="does not have goal-dict observations")
    _fails(capsys, "export-d4rl", "other/flat-v0", "--out", "f.hdf5",
           match="does not have goal-dict observations")
    assert not (minari_root / "other" / "flat-asym-v0").exists()


def test_nan_in_observations_names_the_episode(capsys, minari_root: Path) -> None:
    build_tiny_pointmaze("qprl/src-v0", steps=1000, relabel_cost=None)
    file = minari_root / "qprl" / "src-v0" / "data" / "main_data.hdf5"
    with h5py.File(file, "a") as f:
        f["episode_2/observations/observation"][3, 1] = np.nan
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "qprl/nan-v0", match="episode 2 has NaN or inf")
    assert not (minari_root / "qprl" / "nan-v0").exists()


def test_unknown_recipe_and_cost_keys(capsys, tmp_path: Path, minari_root: Path) -> None:
    recipe = tmp_path / "r.yaml"
    recipe.write_text("dataset_id: qprl/x-v0\nmaze_map: umaze\nnoise: 0.3\n")
    _fails(capsys, "build", str(recipe), match="unknown key 'noise' in the recipe (line 3)")
    bad_cost = tmp_path / "cost.yaml"
    config = yaml.safe_load((COSTS / "umaze-asym.yaml").read_text())
    config["uphill_weight"] = 2.0
    bad_cost.write_text(yaml.safe_dump(config))
    build_tiny_pointmaze("qprl/src-v0", steps=200, relabel_cost=None)
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(bad_cost), "--out", "qprl/o-v0",
           match="uphill_weight")
    _fails(capsys, "build", str(_recipe(tmp_path, dataset_id="qprl/y-v0", relabel=[
        {"cost": str(bad_cost), "dataset_id": "qprl/y-asym-v0"}])), match="uphill_weight")
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(tmp_path / "none.yaml"),
           "--out", "qprl/o-v0", match="does not exist")
    assert not (minari_root / "qprl" / "o-v0").exists()
    assert not (minari_root / "qprl" / "y-v0").exists()  # costs are checked before collecting


def test_malformed_maze_map(capsys, tmp_path: Path, minari_root: Path) -> None:
    _fails(capsys, "build", str(_recipe(tmp_path, maze_map=[[1, 1, 1], [1, 0], [1, 1, 1]])),
           match="not rectangular")
    _fails(capsys, "build", str(_recipe(tmp_path, maze_map=[[1, 1, 1], [0, 0, 1], [1, 1, 1]])),
           match="border must be all walls")
    d4rl_file = tmp_path / "d.hdf5"
    with h5py.File(d4rl_file, "w") as f:
        for key, shape in (("observations", (5, 4)), ("actions", (5, 2)), ("infos/goal", (5, 2))):
            f.create_dataset(key, data=np.zeros(shape))
        for key in ("rewards", "terminals", "timeouts"):
            f.create_dataset(key, data=np.zeros(5))
    _fails(capsys, "import-d4rl", str(d4rl_file), "--out", "d4rl/x-v0", "--maze-map",
           "[[1, 1], [1, 0", match="--maze-map is not valid JSON")
    _fails(capsys, "import-d4rl", str(d4rl_file), "--out", "d4rl/x-v0", "--maze-map",
           "[[1, 1, 1], [1, 0, 1], [1, 1, 1]]", match="at least 2")
    assert _snapshot(minari_root) == []


def test_existing_output_without_force(capsys, tmp_path: Path, minari_root: Path) -> None:
    build_tiny_pointmaze("qprl/cli-v0", steps=300, relabel_cost=None)
    before = _snapshot(minari_root)
    _fails(capsys, "build", str(_recipe(tmp_path)), match="already exists")
    build_tiny_pointmaze("qprl/src-v0", steps=200, relabel_cost=None)
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "qprl/cli-v0", match="--force")
    d4rl_file = tmp_path / "e.hdf5"
    assert main(["dataset", "export-d4rl", "qprl/src-v0", "--out", str(d4rl_file)]) == 0
    _fails(capsys, "import-d4rl", str(d4rl_file), "--out", "qprl/cli-v0", match="--force")
    assert minari.load_dataset("qprl/cli-v0").total_steps == 300
    assert set(before) <= set(_snapshot(minari_root))
    code, _, err = _run(capsys, "build", str(_recipe(tmp_path, relabel=[])), "--force",
                        "--no-progress")
    assert code == 0, err
    assert minari.load_dataset("qprl/cli-v0").total_steps == 800


def test_truncated_and_corrupt_hdf5(capsys, tmp_path: Path, minari_root: Path) -> None:
    build_tiny_pointmaze("qprl/src-v0", steps=1500, relabel_cost=None)
    file = minari_root / "qprl" / "src-v0" / "data" / "main_data.hdf5"
    file.write_bytes(file.read_bytes()[:4096])
    err = _fails(capsys, "info", "qprl/src-v0", match="truncated or corrupt")
    assert _flat(str(file)) in _flat(err) and "--force" in err
    _fails(capsys, "relabel", "qprl/src-v0", "--cost", str(COSTS / "umaze-asym.yaml"),
           "--out", "qprl/o-v0", match="truncated or corrupt")
    broken = tmp_path / "broken.hdf5"
    broken.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    _fails(capsys, "import-d4rl", str(broken), "--out", "d4rl/b-v0", match="truncated or corrupt")
    assert not (minari_root / "qprl" / "o-v0").exists()
    assert not (minari_root / "d4rl").exists()


def test_usage_errors_return_2(capsys) -> None:
    code, _, err = _run(capsys, "bogus")
    assert code == 2 and "invalid choice" in err
    code, _, err = _run(capsys, "import-d4rl", "f.hdf5")
    assert code == 2 and "--out" in err
    code, out, _ = _run(capsys, "--help")
    assert code == 0 and "import-d4rl" in out


def test_shipped_recipe_builds_through_cli(capsys, minari_root: Path) -> None:
    recipe = REPO_ROOT / "datasets" / "pointmaze-umaze.yaml"
    code, out, err = _run(capsys, "build", str(recipe), "--steps", "400", "--workers", "2",
                          "--no-progress")
    assert code == 0, err
    for dataset_id in ("qprl/pointmaze-umaze-v0", "qprl/pointmaze-umaze-asym-v0",
                       "qprl/pointmaze-umaze-sym-v0"):
        assert minari.load_dataset(dataset_id).total_steps == 400
    # Two workers relabel in two processes; the results equal a sequential relabel.
    from qprl_offline.data.relabel import relabel_dataset

    relabel_dataset("qprl/pointmaze-umaze-v0", COSTS / "umaze-sym.yaml", "qprl/seq-sym-v0")
    a = minari.load_dataset("qprl/pointmaze-umaze-sym-v0")
    b = minari.load_dataset("qprl/seq-sym-v0")
    for x, y in zip(a.iterate_episodes(), b.iterate_episodes(), strict=True):
        np.testing.assert_array_equal(x.rewards, y.rewards)
