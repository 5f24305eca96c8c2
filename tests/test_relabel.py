"""Cost relabelling of a real collected dataset: values, layout, metadata, source untouched."""

from __future__ import annotations

import hashlib
from pathlib import Path

import minari
import numpy as np
import pytest
import yaml
from helpers_data import COSTS, build_tiny_pointmaze

from qprl_offline.data.relabel import relabel_dataset
from qprl_offline.data.storage import load_dataset, read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.families.registry import build_cost_model, load_cost_model

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs


def _hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture
def raw_id(minari_root: Path) -> str:
    return build_tiny_pointmaze(steps=2500, relabel_cost=None)[0]


def test_relabelled_costs_match_the_model_and_source_is_untouched(
    raw_id: str, minari_root: Path
) -> None:
    src_dir = minari_root / "qprl" / "pointmaze-umaze-v0"
    before = _hashes(src_dir)
    cost_file = COSTS / "umaze-asym.yaml"
    relabel_dataset(raw_id, cost_file, "qprl/pointmaze-umaze-asym-v0")
    assert _hashes(src_dir) == before  # byte-identical source

    model = load_cost_model(cost_file)
    src = list(minari.load_dataset(raw_id).iterate_episodes())
    out_ds = minari.load_dataset("qprl/pointmaze-umaze-asym-v0")
    out = list(out_ds.iterate_episodes())
    assert len(src) == len(out)
    total_entries = 0
    for s, o in zip(src, out, strict=True):
        obs = s.observations["observation"]
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(o.observations[key], s.observations[key])
        np.testing.assert_array_equal(o.actions, s.actions)
        np.testing.assert_array_equal(o.terminations, s.terminations)
        np.testing.assert_array_equal(o.truncations, s.truncations)
        # Plain-loop reference for the vectorised relabelling.
        want = np.array([model.cost(obs[t], s.actions[t], obs[t + 1]) for t in range(len(s))])
        np.testing.assert_allclose(o.infos["cost"][1:], want, rtol=1e-6)
        np.testing.assert_allclose(o.rewards, -o.infos["cost"][1:], rtol=1e-6)
        assert np.all(o.infos["cost"][1:] > 0)
        hazard = model.hazard(obs)
        np.testing.assert_array_equal(o.infos["hazard"], hazard)
        np.testing.assert_array_equal(o.infos["hazard_entry"][1:], hazard[1:] & ~hazard[:-1])
        assert not o.infos["hazard_entry"][0] and o.infos["cost"][0] == 0
        np.testing.assert_allclose(o.infos["elevation"], model.elevation_at(obs[:, :2]),
                                   rtol=1e-6)
        np.testing.assert_array_equal(o.infos["success"], s.infos["success"])
        total_entries += int(o.infos["hazard_entry"].sum())
    # Hazard entries are penalised: those steps cost at least the penalty.
    penalty = model.describe()["hazard_penalty"]
    entry_costs = np.concatenate([o.infos["cost"][o.infos["hazard_entry"]] for o in out])
    assert np.all(entry_costs >= penalty) and len(entry_costs) == total_entries

    meta = read_qprl_metadata(out_ds)
    assert meta["kind"] == "relabelled"
    assert meta["source_dataset"] == raw_id
    assert meta["cost_model"] == model.describe()
    assert build_cost_model(meta["cost_model"]) == model
    assert meta["env_kwargs"] == read_qprl_metadata(minari.load_dataset(raw_id))["env_kwargs"]
    # The relabelled dataset keeps the env specs, so it can still rebuild its eval env.
    env = out_ds.recover_environment(eval_env=True)
    assert env.spec.max_episode_steps == 300
    env.close()


def test_asymmetric_and_symmetric_relabels_differ_by_direction(raw_id: str) -> None:
    relabel_dataset(raw_id, COSTS / "umaze-asym.yaml", "qprl/a-v0")
    relabel_dataset(raw_id, COSTS / "umaze-sym.yaml", "qprl/s-v0")
    asym = np.concatenate([e.infos["cost"][1:] for e in minari.load_dataset("qprl/a-v0")])
    sym = np.concatenate([e.infos["cost"][1:] for e in minari.load_dataset("qprl/s-v0")])
    assert asym.shape == sym.shape
    assert not np.allclose(asym, sym)
    episodes = list(minari.load_dataset("qprl/a-v0"))
    rise = np.concatenate([np.diff(e.infos["elevation"]) for e in episodes])
    # Steps touching a hazard carry penalties; compare the terrain part on the others.
    clear = np.concatenate([~(e.infos["hazard"][1:] | e.infos["hazard"][:-1]) for e in episodes])
    up, down = (rise > 1e-3) & clear, (rise < -1e-3) & clear
    assert up.sum() > 50 and down.sum() > 50
    # Same terrain, different direction dependence: uphill dearer, downhill cheaper.
    assert np.all(asym[up] >= sym[up]) and np.all(asym[down] <= sym[down])
    assert np.mean(asym[up] - sym[up]) > 0 and np.mean(asym[down] - sym[down]) < 0


def test_relabel_accepts_a_config_dict(raw_id: str) -> None:
    config = yaml.safe_load((COSTS / "umaze-sym.yaml").read_text())
    relabel_dataset(raw_id, config, "qprl/dict-v0")
    assert read_qprl_metadata("qprl/dict-v0")["cost_model"]["symmetric"] is True


def test_relabel_refuses_bad_requests(raw_id: str, minari_root: Path, tmp_path: Path) -> None:
    with pytest.raises(QPRLError, match="onto itself"):
        relabel_dataset(raw_id, COSTS / "umaze-asym.yaml", raw_id)
    relabel_dataset(raw_id, COSTS / "umaze-asym.yaml", "qprl/out-v0")
    with pytest.raises(QPRLError, match="--force"):
        relabel_dataset(raw_id, COSTS / "umaze-sym.yaml", "qprl/out-v0")
    relabel_dataset(raw_id, COSTS / "umaze-sym.yaml", "qprl/out-v0", force=True)
    assert read_qprl_metadata("qprl/out-v0")["cost_model"]["symmetric"] is True
    # A cost model made for another maze.
    with pytest.raises(QPRLError, match="differs from the maze"):
        relabel_dataset(raw_id, COSTS / "medium-asym.yaml", "qprl/wrong-v0")
    # An unknown cost key.
    bad = tmp_path / "bad.yaml"
    config = yaml.safe_load((COSTS / "umaze-asym.yaml").read_text())
    config["w_sideways"] = 3.0
    bad.write_text(yaml.safe_dump(config))
    with pytest.raises(QPRLError, match="w_sideways"):
        relabel_dataset(raw_id, bad, "qprl/bad-v0")
    with pytest.raises(QPRLError, match="not found"):
        relabel_dataset("qprl/missing-v0", COSTS / "umaze-asym.yaml", "qprl/m-v0")
    leftovers = [p.name for p in minari_root.rglob("*") if p.name.startswith(".qprl")]
    assert leftovers == []
    assert not (minari_root / "qprl" / "wrong-v0").exists()
    assert not (minari_root / "qprl" / "bad-v0").exists()


def test_relabel_refuses_nan_and_names_the_episode(raw_id: str, minari_root: Path) -> None:
    import h5py

    file = minari_root / "qprl" / "pointmaze-umaze-v0" / "data" / "main_data.hdf5"
    with h5py.File(file, "a") as f:
        f["episode_3/observations/observation"][5, 0] = np.nan
    with pytest.raises(QPRLError, match=r"episode 3 has NaN or inf.*step 5"):
        relabel_dataset(raw_id, COSTS / "umaze-asym.yaml", "qprl/nan-v0")
    assert not (minari_root / "qprl" / "nan-v0").exists()
    load_dataset(raw_id)  # still loads: NaN is a content problem, reported where it matters
