"""FetchPush through the same evaluator, data module, learners and CLI as PointMaze.

Real MuJoCo FetchPush-v4, a real Minari dataset from the scripted push expert, relabelled with
the incline cost model: the design test of issue "FetchPush" is that nothing here is
maze-specific (goals are the object's position, C* is the noise-free expert's cost).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import pytest
import yaml

from qprl_offline.cli import main as qprl_main
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import build_context, load_checkpoint
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.evaluation.policies import RandomPolicy
from qprl_offline.families.envs import make_env
from qprl_offline.families.fetchpush.tasks import GRIPPER_START_XY
from qprl_offline.families.protocols import load_protocol, protocol_from_dict
from qprl_offline.families.registry import load_cost_model
from qprl_offline.learners.qprl import QPRL

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

sys.path.insert(0, str(Path(__file__).parent))
from helpers_data import build_tiny_fetchpush  # noqa: E402
from test_baselines import QUIET, SMALL  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
PROTOCOL = load_protocol(REPO / "eval" / "fetchpush.yaml")
ASYM = load_cost_model(REPO / "datasets" / "costs" / "fetchpush-asym.yaml")
METHODS = ("qprl", "qrl", "crl", "ddpg-her", "sac-her", "gcbc")


@pytest.fixture(scope="module")
def tiny_fetch(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        ids = build_tiny_fetchpush(steps=1500, seed=0)
    return root, ids[1]


# ---------------------------------------------------------------------- tasks and protocol


def test_task_reset_places_object_and_goal_with_seeded_noise() -> None:
    env = make_env("FetchPush-v4", cost_model=ASYM)
    assert np.allclose(env.unwrapped.initial_gripper_xpos[:2], GRIPPER_START_XY, atol=1e-3)
    options = {"object_xy": [1.30, 0.70], "goal_xy": [1.45, 0.80]}
    obs, info = env.reset(seed=5, options=options)
    assert np.allclose(obs["achieved_goal"][:2], [1.30, 0.70])
    assert np.allclose(obs["desired_goal"][:2], [1.45, 0.80])
    assert np.allclose(obs["observation"][3:6], obs["achieved_goal"])
    assert info["elevation"] == pytest.approx(float(ASYM.elevation_at(np.array([1.30, 0.70]))))
    noisy = {**options, "position_noise": 0.02}
    a, _ = env.reset(seed=5, options=noisy)
    b, _ = env.reset(seed=5, options=noisy)
    c, _ = env.reset(seed=6, options=noisy)
    assert np.array_equal(a["achieved_goal"], b["achieved_goal"])
    assert not np.array_equal(a["achieved_goal"], c["achieved_goal"])
    assert np.abs(a["achieved_goal"][:2] - [1.30, 0.70]).max() <= 0.02
    env.close()


def test_bad_fetch_protocols_are_clear_errors() -> None:
    base: dict[str, Any] = {"name": "p", "family": "fetchpush", "env_id": "FetchPush-v4",
                            "success_threshold": 0.05}
    with pytest.raises(QPRLError, match="outside the region FetchPush samples"):
        protocol_from_dict({**base, "tasks": [{"name": "t", "start": [1.0, 0.7],
                                                "goal": [1.3, 0.7]}]})
    with pytest.raises(QPRLError, match="within the success threshold"):
        protocol_from_dict({**base, "tasks": [{"name": "t", "start": [1.3, 0.7],
                                                "goal": [1.31, 0.7]}]})
    with pytest.raises(QPRLError, match="Unknown protocol key.*'maze'"):
        protocol_from_dict({**base, "maze": "umaze", "random_goals": 3})
    with pytest.raises(QPRLError, match="family 'antmaze'"):
        protocol_from_dict({**base, "family": "antmaze", "random_goals": 3})
    with pytest.raises(QPRLError, match="fetchpush protocol but the cost model .* pointmaze"):
        build_context(PROTOCOL,
                      load_cost_model(REPO / "datasets" / "costs" / "umaze-asym.yaml"))


# ---------------------------------------------------------------------- the metric can fail


def test_expert_succeeds_at_reference_cost_and_random_fails() -> None:
    context = build_context(PROTOCOL.with_overrides(episodes_per_task=2, random_goals=4), ASYM)
    try:
        expert = evaluate(context.scenario.expert(), context, diagnostics=False)
        random = evaluate(RandomPolicy(4, seed=0), context, diagnostics=False)
    finally:
        context.close()
    assert expert.overall()["success_rate"] == 1.0
    assert expert.random_goals()["success_rate"] == 1.0
    # C* is the noise-free expert's own cost on the same (jittered) push.
    assert expert.overall()["cost_efficiency"] == pytest.approx(1.0, abs=1e-9)
    by_task = expert.by_task()
    assert by_task["task1-uphill"]["cost"] > 1.5 * by_task["task2-downhill"]["cost"]
    assert by_task["task4-hazard"]["hazard_entries"] >= 1  # a straight push crosses the strip
    assert random.overall()["success_rate"] <= 0.2


def test_envs_in_processes_start_each_reference_rollout_in_a_worker_with_the_same_cost(
) -> None:
    protocol = PROTOCOL.with_overrides(episodes_per_task=1, random_goals=2)
    runs = {}
    for mode in ("sync", "async"):
        context = build_context(protocol, ASYM)
        try:
            result = evaluate(RandomPolicy(4, seed=0), context, diagnostics=False,
                              num_envs=4, vector_mode=mode)
            runs[mode] = [(e.optimal_cost, e.cost, e.success) for e in result.episodes]
            # in processes, every C* came from a rollout started in the worker
            assert bool(context.scenario._workers) == (mode == "async")
            assert not context.scenario._pending
        finally:
            context.close()
    assert runs["async"] == runs["sync"]
    assert all(np.isfinite(c) for c, _, _ in runs["sync"])


# ---------------------------------------------------------------------- learners, unchanged


def test_the_data_module_finds_the_object_as_goal(tiny_fetch: tuple[Path, str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    root, dataset_id = tiny_fetch
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    dm = GoalDataModule(dataset_id, batch_size=32)
    dm.setup()
    assert dm.obs_dim == 25 and dm.action_dim == 4 and dm.goal_dim == 3
    assert list(dm.goal_dims) == [3, 4, 5]
    assert dm.cost_source_used in ("info", "reward")
    batch = dm.sample(np.random.default_rng(0))
    assert float(batch.costs.min()) > 0  # every step pays at least the time cost


@pytest.mark.parametrize("method", sorted(SMALL))
def test_every_baseline_trains_and_evaluates_on_fetchpush(
    method: str, tiny_fetch: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    root, dataset_id = tiny_fetch
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    dm = GoalDataModule(dataset_id, batch_size=32, steps_per_epoch=4, seed=0)
    cls, kwargs = SMALL[method]
    model = cls.from_datamodule(dm, **kwargs)
    L.Trainer(max_steps=4, default_root_dir=tmp_path, logger=False, **QUIET).fit(model, dm)
    proto = PROTOCOL.with_overrides(episodes_per_task=1, random_goals=0)
    result = evaluate(model, proto, dm.cost_model_config, env_id=dm.env_id,
                      env_kwargs=dm.env_kwargs, diagnostics=False)
    assert result.overall()["episodes"] == len(proto.tasks)
    assert np.isfinite(result.overall()["cost"])


def test_every_method_has_a_fetchpush_config_with_the_shared_budget() -> None:
    reference = yaml.safe_load((REPO / "trainers" / "qprl-fetchpush.yaml").read_text())
    for method in METHODS:
        cfg = yaml.safe_load((REPO / "trainers" / f"{method}-fetchpush.yaml").read_text())
        assert cfg["data"]["dataset_id"] == "qprl/fetchpush-asym-v0"
        assert cfg["trainer"]["max_steps"] == reference["trainer"]["max_steps"]
        assert cfg["data"]["batch_size"] == reference["data"]["batch_size"]
        her = cfg["model"]["init_args"].get("her")
        if her is not None:  # HER's relabelled success must be the env's own 5 cm
            assert her["success_threshold"] == PROTOCOL.success_threshold


def test_fit_and_eval_end_to_end_through_the_cli(
    tiny_fetch: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    root, dataset_id = tiny_fetch
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    monkeypatch.chdir(tmp_path)
    cfg = yaml.safe_load((REPO / "trainers" / "qprl-fetchpush.yaml").read_text())
    cfg["trainer"].update(max_steps=4, enable_progress_bar=False)
    cfg["trainer"]["callbacks"][0]["init_args"]["every_n_train_steps"] = 2
    cfg["model"]["init_args"]["network"] = {
        "latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
        "potential_hidden": [32], "head_dim": 16, "head_components": 4, "head_hidden": [32],
        "actor_hidden": [32],
    }
    cfg["data"].update(dataset_id=dataset_id, batch_size=32)
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(cfg))
    assert qprl_main(["fit", "--config", "tiny.yaml"]) == 0
    ckpt = tmp_path / "runs" / "qprl-fetchpush" / "checkpoints" / "last.ckpt"
    # Evaluation needs nothing but the checkpoint: its spec carries the env and cost model.
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "no-datasets-here"))
    loaded = load_checkpoint(ckpt)
    assert isinstance(loaded.model, QPRL) and loaded.env_id == "FetchPush-v4"
    assert loaded.cost_model == ASYM
    out = tmp_path / "eval"
    assert qprl_main(["eval", str(ckpt), "--episodes", "1", "--random-goals", "0",
                      "--out", str(out)]) == 0  # the protocol comes from the env id
    data = json.loads((out / "results.json").read_text())
    assert data["protocol"]["family"] == "fetchpush" and data["env_id"] == "FetchPush-v4"
    assert data["overall"]["episodes"] == len(PROTOCOL.tasks)
    assert {"potential_spearman", "distance_spearman"} <= set(data["diagnostics"])
