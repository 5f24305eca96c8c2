"""GoalDataModule on tiny REAL Minari datasets written here from a real PointMaze rollout.

The rollout (random actions in MuJoCo PointMaze UMaze) is made once per module; each test writes
the dataset variant it needs with `minari.create_dataset_from_buffers` into its own temporary
MINARI_DATASETS_PATH (the autouse `minari_root` fixture), as a user outside this project would.
"""

from __future__ import annotations

import copy
import os
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import lightning as L
import minari
import numpy as np
import pytest
import torch
from minari.data_collector import EpisodeBuffer

from qprl_offline.data.batch import GOAL_BATCH_FIELDS, GoalBatch
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.data.episode_cache import cache_dir, load_cached
from qprl_offline.errors import QPRLError
from qprl_offline.families.registry import register_envs

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

ENV_ID = "PointMaze_UMaze-v3"
EPISODES, STEPS = 5, 80


def step_cost(obs: np.ndarray) -> np.ndarray:
    """A positive, direction-dependent cost per step (stands in for a relabelled cost model)."""
    dxy = np.diff(obs[:, :2], axis=0)
    return 1.0 + np.linalg.norm(dxy, axis=1) + 0.5 * np.maximum(dxy[:, 0], 0.0)


@pytest.fixture(scope="module")
def rollout() -> dict[str, Any]:
    """Episodes of random actions in PointMaze UMaze, with goal-dict observations."""
    register_envs()
    env = gym.make(ENV_ID, max_episode_steps=STEPS)
    rng = np.random.default_rng(0)
    episodes = []
    for e in range(EPISODES):
        obs, _ = env.reset(seed=e)
        o = {k: [v] for k, v in obs.items()}
        actions, rewards, terms, truncs = [], [], [], []
        for _ in range(STEPS):
            a = rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
            obs, r, te, tr, _ = env.step(a)
            for k, v in obs.items():
                o[k].append(v)
            actions.append(a)
            rewards.append(r)
            terms.append(te)
            truncs.append(tr)
            if te or tr:
                break
        episodes.append(
            {
                "observations": {k: np.asarray(v) for k, v in o.items()},
                "actions": np.asarray(actions),
                "rewards": np.asarray(rewards, dtype=np.float64),
                "terminations": np.asarray(terms),
                "truncations": np.asarray(truncs),
            }
        )
    spec = env.spec
    spaces = (env.observation_space, env.action_space)
    env.close()
    return {"episodes": episodes, "spec": spec, "spaces": spaces}


def write(
    dataset_id: str,
    episodes: list[dict[str, Any]],
    env_spec: Any = None,
    observation_space: gym.Space | None = None,
    action_space: gym.Space | None = None,
    qprl: dict[str, Any] | None = None,
) -> minari.MinariDataset:
    buffers = [
        EpisodeBuffer(
            id=i,
            observations=ep["observations"],
            actions=ep["actions"],
            rewards=ep["rewards"],
            terminations=ep["terminations"],
            truncations=ep["truncations"],
            infos=ep.get("infos"),
        )
        for i, ep in enumerate(episodes)
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Minari's "author is None" & co.
        dataset = minari.create_dataset_from_buffers(
            dataset_id,
            buffers,
            env=env_spec,
            observation_space=observation_space,
            action_space=action_space,
        )
    if qprl is not None:
        dataset.storage.update_metadata({"qprl": qprl})
    return dataset


def write_pointmaze(rollout: dict[str, Any], dataset_id: str, **kw: Any) -> minari.MinariDataset:
    obs_space, act_space = rollout["spaces"]
    return write(
        dataset_id,
        kw.pop("episodes", rollout["episodes"]),
        env_spec=rollout["spec"],
        observation_space=obs_space,
        action_space=act_space,
        **kw,
    )


def with_cost_infos(episodes: list[dict[str, Any]], reset_entry: bool = True) -> list[dict]:
    """Relabelled-style episodes: rewards = -cost and a step info 'cost' (T+1 rows like Minari's
    collector, the reset row first, or T rows)."""
    out = []
    for ep in copy.deepcopy(episodes):
        c = step_cost(ep["observations"]["observation"])
        ep["rewards"] = -c
        ep["infos"] = {"cost": np.concatenate([[0.0], c]) if reset_entry else c}
        out.append(ep)
    return out


def batches(dm: GoalDataModule) -> list[GoalBatch]:
    return list(dm.train_dataloader())


# ---------------------------------------------------------------------- loading


def test_loads_foreign_pointmaze_dataset(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")
    dm = GoalDataModule("ext/umaze-random-v0", batch_size=32, steps_per_epoch=3)
    # dims are available before setup(), as QPRL.from_datamodule(dm) needs
    assert (dm.obs_dim, dm.action_dim, dm.goal_dim) == (4, 2, 2)
    assert dm.goal_dims.tolist() == [0, 1]
    assert dm.cost_source_used == "unit"  # no cost info, not relabelled by qprl: like QRL
    assert dm.qprl_metadata == {} and dm.cost_model_config is None
    assert dm.env_id == ENV_ID and dm.env_kwargs["maze_map"][0] == [1, 1, 1, 1, 1]

    ref = minari.load_dataset("ext/umaze-random-v0")
    eps = list(ref.iterate_episodes())
    obs = np.concatenate([e.observations["observation"] for e in eps]).astype(np.float32)
    t = dm.train_transitions
    assert t.num_transitions == ref.total_steps
    assert t.num_states == ref.total_steps + len(eps)
    np.testing.assert_array_equal(t.observations, obs)
    np.testing.assert_allclose(dm.goal_template, obs.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(dm.obs_mean, obs.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(dm.obs_std, obs.std(0), rtol=1e-4)
    first_actions = eps[0].actions.astype(np.float32)
    np.testing.assert_array_equal(t.actions[: len(first_actions)], first_actions)

    arrays_before = t.observations
    dm.setup("fit")
    dm.setup("validate")  # idempotent: nothing is loaded twice
    assert dm.train_transitions.observations is arrays_before


def test_train_batches_are_real_transitions_with_lifted_goals(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")
    dm = GoalDataModule("ext/umaze-random-v0", batch_size=64, steps_per_epoch=4)
    got = batches(dm)
    assert len(got) == 4 == len(dm.train_dataloader())
    t = dm.train_transitions
    row = {tuple(o): i for i, o in enumerate(t.observations.tolist())}
    for b in got:
        assert isinstance(b, GoalBatch) and b.observations.shape == (64, 4)
        idx = np.array([row[tuple(o)] for o in b.observations.tolist()])
        np.testing.assert_array_equal(b.next_observations.numpy(), t.observations[idx + 1])
        assert (t.episode_index[idx] == t.episode_index[idx + 1]).all()
        assert (b.costs == 1.0).all()
        # goals: template except in the goal dims, which hold a dataset state's achieved goal
        assert torch.equal(b.goals[:, 2:], torch.from_numpy(dm.goal_template[2:]).expand(64, 2))
        assert torch.equal(b.random_goals[:, 2:], b.goals[:, 2:])
        xy = {tuple(p) for p in t.achieved_goals.tolist()}
        assert all(tuple(p) in xy for p in b.goals[:, :2].tolist())
        # unit costs: a trajectory cost is a whole number of steps
        in_traj = b.goal_in_trajectory
        assert torch.equal(b.goal_costs[in_traj], b.goal_costs[in_traj].round())
        assert (b.goal_costs[~in_traj] == 0).all()
    lifted = dm.lift_goals(np.array([[0.5, -0.5], [1.0, 1.0]]))
    np.testing.assert_array_equal(lifted[:, :2], [[0.5, -0.5], [1.0, 1.0]])
    np.testing.assert_array_equal(lifted[:, 2:], np.tile(dm.goal_template[2:], (2, 1)))


def test_same_seed_same_batches_per_epoch(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")

    def epochs(seed: int) -> list[list[GoalBatch]]:
        dm = GoalDataModule("ext/umaze-random-v0", batch_size=16, steps_per_epoch=3, seed=seed)
        loader = dm.train_dataloader()
        return [list(loader), list(loader)]

    a, b, c = epochs(0), epochs(0), epochs(1)
    for epoch in range(2):
        for x, y in zip(a[epoch], b[epoch], strict=True):
            for name in GOAL_BATCH_FIELDS:
                assert torch.equal(getattr(x, name), getattr(y, name)), name
    assert not torch.equal(a[0][0].observations, a[1][0].observations)  # epochs differ
    assert not torch.equal(a[0][0].observations, c[0][0].observations)  # seeds differ


def test_resume_without_trainer_continues_stream(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")
    kw = {"batch_size": 8, "steps_per_epoch": 4}
    dm = GoalDataModule("ext/umaze-random-v0", **kw)
    loader = dm.train_dataloader()
    reference = list(loader) + list(loader)
    dm2 = GoalDataModule("ext/umaze-random-v0", **kw)
    it = iter(dm2.train_dataloader())
    first = [next(it) for _ in range(3)]
    state = dm2.state_dict()
    assert state == {"seed": 0, "epoch": 0, "step": 3}
    dm3 = GoalDataModule("ext/umaze-random-v0", **kw)
    dm3.load_state_dict(state)
    loader3 = dm3.train_dataloader()
    rest = list(loader3) + list(loader3)
    got = first + rest
    assert len(got) == len(reference)
    for x, y in zip(got, reference, strict=True):
        assert torch.equal(x.observations, y.observations)
        assert torch.equal(x.goals, y.goals)


class _Recorder(L.LightningModule):
    """A linear model that remembers a fingerprint of every batch it trained on."""

    def __init__(self) -> None:
        super().__init__()
        self.net = torch.nn.Linear(4, 1)
        self.seen: list[float] = []

    def training_step(self, batch: GoalBatch, batch_idx: int) -> torch.Tensor:
        self.seen.append(float(batch.observations.sum() + batch.goals.sum()))
        return (self.net(batch.observations) - batch.goal_costs[:, None]).pow(2).mean()

    def validation_step(self, batch: GoalBatch, batch_idx: int) -> None:
        self.log("val/loss", self.net(batch.observations).pow(2).mean(), batch_size=8)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD(self.parameters(), lr=1e-3)


@pytest.mark.parametrize(
    "trigger, saved_at",
    [("train_steps", (3, 6)), ("validation", (3, 7))],
)
def test_trainer_resume_continues_batch_stream(
    rollout: dict[str, Any], tmp_path: Path, trigger: str, saved_at: tuple[int, int]
) -> None:
    """Resuming from a mid-epoch checkpoint trains on exactly the batches the unbroken run did
    (the loader prefetches one batch ahead, so the position must come from the Trainer)."""
    write_pointmaze(rollout, "ext/umaze-random-v0")
    ckpt_dir = tmp_path / "ckpt"

    def fit(ckpt: str | None = None, save: bool = False) -> list[float]:
        dm = GoalDataModule(
            "ext/umaze-random-v0", batch_size=8, steps_per_epoch=4, val_fraction=0.4, val_batches=1
        )
        model = _Recorder()
        every = 3 if trigger == "train_steps" else None
        callbacks = (
            [
                L.pytorch.callbacks.ModelCheckpoint(
                    ckpt_dir, "{step}", every_n_train_steps=every, save_top_k=-1
                )
            ]
            if save
            else []
        )
        trainer = L.Trainer(
            max_steps=10,
            val_check_interval=3 if trigger == "validation" else 1.0,
            num_sanity_val_steps=0,
            logger=False,
            enable_progress_bar=False,
            enable_model_summary=False,
            enable_checkpointing=save,
            callbacks=callbacks,
        )
        trainer.fit(model, dm, ckpt_path=ckpt)
        return model.seen

    full = fit()
    assert len(full) == 10
    assert fit(save=True) == full
    for step in saved_at:  # mid-epoch positions (epoch, batch) = divmod(step, 4)
        ckpt = ckpt_dir / f"step={step}.ckpt"
        state = torch.load(ckpt, weights_only=False)["GoalDataModule"]
        assert (state["epoch"], state["step"]) == divmod(step, 4)
        assert fit(ckpt=str(ckpt)) == full[step:]


def test_validation_batches_come_from_held_out_episodes(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")
    dm = GoalDataModule("ext/umaze-random-v0", batch_size=16, val_fraction=0.4, val_batches=2)
    train_ids = set(dm.train_transitions.episode_ids.tolist())
    val_ids = set(dm.val_transitions.episode_ids.tolist())
    assert len(val_ids) == 2 and len(train_ids) == 3 and not train_ids & val_ids
    v1, v2 = list(dm.val_dataloader()), list(dm.val_dataloader())
    assert len(v1) == 2 and all(torch.equal(a.goals, b.goals) for a, b in zip(v1, v2, strict=True))
    val_rows = {tuple(o) for o in dm.val_transitions.observations.tolist()}
    assert all(tuple(o) in val_rows for o in v1[0].observations.tolist())
    assert GoalDataModule("ext/umaze-random-v0").val_dataloader() == []
    with pytest.raises(QPRLError, match="leaves none for training"):
        GoalDataModule("ext/umaze-random-v0", val_fraction=0.95).setup()


# ---------------------------------------------------------------------- costs


@pytest.mark.parametrize("reset_entry", [True, False])
def test_cost_from_step_info(rollout: dict[str, Any], reset_entry: bool) -> None:
    episodes = with_cost_infos(rollout["episodes"], reset_entry)
    write_pointmaze(rollout, "ext/umaze-cost-v0", episodes=episodes)
    dm = GoalDataModule("ext/umaze-cost-v0", batch_size=32)
    assert dm.cost_source_used == "info"
    t = dm.train_transitions
    expected = np.concatenate(
        [np.append(step_cost(e["observations"]["observation"]), 0.0) for e in episodes]
    )
    np.testing.assert_allclose(t.costs, expected, rtol=1e-6)
    unit = GoalDataModule("ext/umaze-cost-v0", cost_source="unit")
    assert (unit.train_transitions.costs[unit.train_transitions.valid_indices] == 1).all()


def test_cost_from_reward_of_qprl_relabelled_dataset(rollout: dict[str, Any]) -> None:
    episodes = with_cost_infos(rollout["episodes"])
    for ep in episodes:
        ep.pop("infos")  # only rewards = -cost remain
    cost_model = {"kind": "terrain", "weights": [1.0, 2.0, 0.5]}
    write_pointmaze(
        rollout,
        "qprl/umaze-asym-v0",
        episodes=episodes,
        qprl={"kind": "relabelled", "cost_model": cost_model, "env_id": ENV_ID},
    )
    dm = GoalDataModule("qprl/umaze-asym-v0", batch_size=32)
    assert dm.cost_source_used == "reward"
    assert dm.qprl_metadata["kind"] == "relabelled" and dm.cost_model_config == cost_model
    t = dm.train_transitions
    rewards = np.concatenate([np.append(e["rewards"], 0.0) for e in episodes])
    np.testing.assert_allclose(t.costs, -rewards, rtol=1e-6)
    b = next(iter(dm.train_dataloader()))
    assert (b.costs > 1.0).all()


def test_sparse_reward_as_cost_is_an_error(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/umaze-random-v0")
    with pytest.raises(QPRLError, match=r"strictly positive.*episode 0|episode 0.*strictly"):
        GoalDataModule("ext/umaze-random-v0", cost_source="reward").setup()
    with pytest.raises(QPRLError, match="step info 'cost'"):
        GoalDataModule("ext/umaze-random-v0", cost_source="info").setup()


# ---------------------------------------------------------------------- goal dims


def permuted(rollout: dict[str, Any], order: list[int]) -> tuple[list[dict], gym.Space]:
    episodes = copy.deepcopy(rollout["episodes"])
    for ep in episodes:
        ep["observations"]["observation"] = ep["observations"]["observation"][:, order]
    space = copy.deepcopy(rollout["spaces"][0])
    box = space.spaces["observation"]
    space.spaces["observation"] = gym.spaces.Box(box.low[order], box.high[order], dtype=box.dtype)
    return episodes, space


def test_goal_dims_detected_wherever_they_sit(rollout: dict[str, Any]) -> None:
    episodes, space = permuted(rollout, [2, 1, 3, 0])  # [vx, y, vy, x]
    write("ext/permuted-v0", episodes, observation_space=space, action_space=rollout["spaces"][1])
    dm = GoalDataModule("ext/permuted-v0")
    assert dm.goal_dims.tolist() == [3, 1]
    assert dm.env_id is None and dm.env_kwargs == {}  # no env spec stored
    lifted = dm.lift_goals(np.array([7.0, 8.0]))
    assert lifted[3] == 7.0 and lifted[1] == 8.0 and lifted[0] == dm.goal_template[0]


def test_goal_not_in_observation_needs_explicit_goal_dims(rollout: dict[str, Any]) -> None:
    episodes = copy.deepcopy(rollout["episodes"])
    for ep in episodes:  # the goal is the position in other units (cm): no observation dim
        ep["observations"]["achieved_goal"] = ep["observations"]["achieved_goal"] * 100.0
    write_pointmaze(rollout, "ext/scaled-goal-v0", episodes=episodes)
    with pytest.raises(QPRLError, match=r"ext/scaled-goal-v0.*goal_dims"):
        GoalDataModule("ext/scaled-goal-v0").setup()
    dm = GoalDataModule("ext/scaled-goal-v0", goal_dims=[0, 1])
    b = next(iter(dm.train_dataloader()))
    ag = dm.train_transitions.achieved_goals
    assert np.abs(b.goals[:, :2].numpy()).max() <= np.abs(ag).max()
    assert np.abs(b.goals[:, :2].numpy()).max() > 10.0  # the achieved goal itself, lifted
    with pytest.raises(QPRLError, match="goal_dims"):
        GoalDataModule("ext/scaled-goal-v0", goal_dims=[0, 9]).setup()


# ---------------------------------------------------------------------- bad input


def test_missing_dataset_names_path_and_command(minari_root: Path) -> None:
    with pytest.raises(QPRLError) as err:
        GoalDataModule("qprl/nothing-here-v0").setup()
    text = str(err.value)
    assert "qprl/nothing-here-v0" in text and str(minari_root) in text
    assert "MINARI_DATASETS_PATH" in text and "qprl dataset build" in text


def test_flat_box_observations_are_an_error(rollout: dict[str, Any]) -> None:
    episodes = copy.deepcopy(rollout["episodes"])
    for ep in episodes:
        ep["observations"] = ep["observations"]["observation"]
    box = gym.spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float64)
    write("ext/flat-v0", episodes, observation_space=box, action_space=rollout["spaces"][1])
    with pytest.raises(QPRLError, match=r"ext/flat-v0.*goal-dict.*achieved_goal"):
        GoalDataModule("ext/flat-v0").setup()


@pytest.mark.parametrize("where", ["observation", "actions"])
def test_nan_names_the_episode(rollout: dict[str, Any], where: str) -> None:
    episodes = copy.deepcopy(rollout["episodes"])
    if where == "actions":
        episodes[3]["actions"][5, 1] = np.nan
    else:
        episodes[3]["observations"]["observation"][7, 2] = np.inf
    write_pointmaze(rollout, "ext/nan-v0", episodes=episodes)
    with pytest.raises(QPRLError, match=r"episode 3: .*NaN or inf"):
        GoalDataModule("ext/nan-v0").setup()


def test_nan_cost_names_the_episode(rollout: dict[str, Any]) -> None:
    episodes = with_cost_infos(rollout["episodes"])
    episodes[1]["infos"]["cost"][4] = np.nan
    write_pointmaze(rollout, "ext/nan-cost-v0", episodes=episodes)
    with pytest.raises(QPRLError, match=r"episode 1: costs contain NaN"):
        GoalDataModule("ext/nan-cost-v0").setup()


def test_bad_arguments_fail_before_loading() -> None:
    # no dataset exists: each error must come from the argument check itself
    with pytest.raises(QPRLError, match="sum to 1"):
        GoalDataModule("qprl/absent-v0", p_current=0.5, p_future=0.5, p_random=0.5)
    with pytest.raises(QPRLError, match="cost_source"):
        GoalDataModule("qprl/absent-v0", cost_source="rewards")
    with pytest.raises(QPRLError, match="batch_size"):
        GoalDataModule("qprl/absent-v0", batch_size=0)
    with pytest.raises(QPRLError, match="Invalid dataset id"):
        GoalDataModule("../escape-v0")


# ---------------------------------------------------------------------- flat-array cache


def _flat(dm: GoalDataModule) -> list[np.ndarray]:
    t = dm.train_transitions
    return [t.observations, t.actions, t.costs, t.achieved_goals]


def test_second_load_comes_from_the_cache_and_matches(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/cache-v0", episodes=with_cost_infos(rollout["episodes"]))
    first = GoalDataModule("ext/cache-v0", val_fraction=0.4, batch_size=64)
    first.setup()
    copy_dir = cache_dir("ext/cache-v0", "auto")
    assert (copy_dir / "meta.json").is_file()
    again = GoalDataModule("ext/cache-v0", val_fraction=0.4, batch_size=64)
    again.setup()
    uncached = GoalDataModule("ext/cache-v0", val_fraction=0.4, cache=False, batch_size=64)
    uncached.setup()
    for a, b, c in zip(_flat(first), _flat(again), _flat(uncached), strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    assert again.cost_source_used == first.cost_source_used == "info"
    np.testing.assert_array_equal(
        again.val_transitions.observations, uncached.val_transitions.observations
    )
    for x, y in zip(batches(again), batches(uncached), strict=True):
        for field in GOAL_BATCH_FIELDS:
            torch.testing.assert_close(getattr(x, field), getattr(y, field))


def _is_mapped(array: np.ndarray) -> bool:
    while array is not None:
        if isinstance(array, np.memmap):
            return True
        array = array.base
    return False


def test_whole_dataset_trains_on_the_memory_mapped_copy(rollout: dict[str, Any]) -> None:
    write_pointmaze(rollout, "ext/mapped-v0", episodes=with_cost_infos(rollout["episodes"]))
    GoalDataModule("ext/mapped-v0", batch_size=64).setup()  # writes the copy
    mapped = GoalDataModule("ext/mapped-v0", batch_size=64, steps_per_epoch=4)
    mapped.setup()
    in_ram = GoalDataModule("ext/mapped-v0", batch_size=64, steps_per_epoch=4, cache=False)
    in_ram.setup()
    t = mapped.train_transitions
    assert all(_is_mapped(a) for a in (t.observations, t.actions, t.costs, t.achieved_goals))
    assert not any(_is_mapped(a) for a in _flat(in_ram))
    assert not t.observations.flags.writeable  # nothing can write through to the copy
    for a, b in zip(_flat(mapped), _flat(in_ram), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(mapped.obs_mean, in_ram.obs_mean)
    for x, y in zip(batches(mapped), batches(in_ram), strict=True):
        for field in GOAL_BATCH_FIELDS:
            torch.testing.assert_close(getattr(x, field), getattr(y, field))


def test_copy_of_an_older_format_is_rebuilt_not_misread(rollout: dict[str, Any]) -> None:
    import json

    write_pointmaze(rollout, "ext/oldcopy-v0", episodes=with_cost_infos(rollout["episodes"]))
    truth = GoalDataModule("ext/oldcopy-v0", cache=False)
    truth.setup()
    GoalDataModule("ext/oldcopy-v0").setup()
    folder = cache_dir("ext/oldcopy-v0", "auto")
    meta = json.loads((folder / "meta.json").read_text())
    # Same key, older format, arrays of another meaning (costs doubled): must not be served.
    (folder / "meta.json").write_text(json.dumps({**meta, "format": meta["format"] - 1}))
    costs = np.load(folder / "costs.npy")
    np.save(folder / "costs.npy", 2.0 * costs)
    # The single-file copy versions before the memory-mapped one wrote is removed on rewrite.
    old_file = folder.parent / "episodes-auto.npz"
    np.savez(old_file, costs=np.zeros(3))
    assert load_cached("ext/oldcopy-v0", "auto") is None
    again = GoalDataModule("ext/oldcopy-v0")
    again.setup()
    np.testing.assert_array_equal(again.train_transitions.costs, truth.train_transitions.costs)
    assert json.loads((folder / "meta.json").read_text())["format"] == meta["format"]
    assert load_cached("ext/oldcopy-v0", "auto") is not None
    assert not old_file.exists()


def test_stale_or_corrupt_cache_is_ignored(rollout: dict[str, Any], minari_root: Path) -> None:
    episodes = with_cost_infos(rollout["episodes"])
    write_pointmaze(rollout, "ext/stale-v0", episodes=episodes)
    GoalDataModule("ext/stale-v0").setup()
    copy_file = cache_dir("ext/stale-v0", "auto") / "observations.npy"
    # Rewriting the dataset in place (new costs) must not serve the old copy.
    minari.delete_dataset("ext/stale-v0")
    doubled = copy.deepcopy(episodes)
    for ep in doubled:
        ep["infos"]["cost"] = 2.0 * ep["infos"]["cost"]
    write_pointmaze(rollout, "ext/stale-v0", episodes=doubled)
    fresh = GoalDataModule("ext/stale-v0", cache=False)
    fresh.setup()
    cached = GoalDataModule("ext/stale-v0")
    cached.setup()
    np.testing.assert_array_equal(cached.train_transitions.costs, fresh.train_transitions.costs)
    # An edit that keeps the file's size and modification time (a value patched in place,
    # the mtime restored) changes the content, and so the key: the copy is not served.
    data_file = next((minari_root / "ext" / "stale-v0" / "data").glob("*.hdf5"))
    stat = data_file.stat()
    import h5py

    with h5py.File(data_file, "r+") as f:
        key = next(k for k in f if k.startswith("episode_"))
        f[key]["infos"]["cost"][1] = 123.0  # row 0 is the reset info
    os.utime(data_file, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert data_file.stat().st_size == stat.st_size
    assert data_file.stat().st_mtime_ns == stat.st_mtime_ns
    patched = GoalDataModule("ext/stale-v0")
    patched.setup()
    assert 123.0 in patched.train_transitions.costs or 123.0 in (
        patched.val_transitions.costs if patched.val_transitions is not None else [])
    fresh = GoalDataModule("ext/stale-v0", cache=False)
    fresh.setup()
    # A truncated copy (a crash mid-write by something else) is read around and replaced.
    copy_file.write_bytes(copy_file.read_bytes()[:100])
    repaired = GoalDataModule("ext/stale-v0")
    repaired.setup()
    np.testing.assert_array_equal(repaired.train_transitions.costs, fresh.train_transitions.costs)
    assert load_cached("ext/stale-v0", "auto") is not None


def test_chaining_joins_the_goal_segments_of_each_collection_run(minari_root: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from helpers_data import build_tiny_pointmaze

    _, dataset_id = build_tiny_pointmaze(steps=3000, num_workers=2)
    dm = GoalDataModule(dataset_id, batch_size=64, chain_episodes=True,
                        actor_goals="future_uniform")
    dm.setup()
    t = dm.train_transitions
    # Each of the two workers collected one continuous run of goal segments; chaining gives
    # exactly one trajectory per run, and no goal ever crosses from one run into the other.
    assert t.num_episodes > 10 and t.num_trajectories == 2
    assert dm.describe()["train_trajectories"] == 2
    batch = dm.sample(np.random.default_rng(0), batch_size=4096)
    assert batch.actor_goals is not None
    draw = dm.train_sampler.sample_indices(4096, np.random.default_rng(1))
    assert (t.trajectory_index[draw.actor_goal_indices] == t.trajectory_index[draw.indices]).all()
    assert (t.episode_index[draw.actor_goal_indices] != t.episode_index[draw.indices]).any()


def test_hazard_entries_come_from_the_relabelled_step_infos(minari_root: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from helpers_data import build_tiny_pointmaze

    _, dataset_id = build_tiny_pointmaze(steps=4000)
    logged = sum(int(np.asarray(ep.infos["hazard_entry"]).sum())
                 for ep in minari.load_dataset(dataset_id).iterate_episodes())
    dm = GoalDataModule(dataset_id, batch_size=64, hazard_oversample=20.0, hazard_window=5)
    dm.setup()
    assert logged > 0 and int(dm.train_transitions.hazard_entries.sum()) == logged
    assert dm.describe()["train_hazard_entries"] == logged
    share = dm.sample(np.random.default_rng(0), batch_size=20_000).hazard_entries.float().mean()
    plain = GoalDataModule(dataset_id, batch_size=64)
    base = plain.sample(np.random.default_rng(0), batch_size=20_000).hazard_entries.float().mean()
    assert float(share) > 5 * float(base)  # entries drawn far more often when oversampled
    # The flat-array copy keeps them: a second module reads the cache, not the dataset.
    again = GoalDataModule(dataset_id, batch_size=64)
    again.setup()
    np.testing.assert_array_equal(again.train_transitions.hazard_entries,
                                  dm.train_transitions.hazard_entries)
