"""`GoalDataModule`: any goal-dict Minari dataset -> flat arrays -> seeded streams of `GoalBatch`.

The dataset is read once (one pass over its episodes) into `FlatTransitions`; every batch after
that is index arithmetic in `GoalSampler`. Batch `k` of epoch `e` on rank `r` is drawn with the
generator `np.random.default_rng([seed, stream, r, e, k])`, so a batch is a pure function of its
position: the same seed gives the same batches, and a resumed run can continue exactly where it
stopped (the position is what `state_dict()` saves).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, Literal, get_args

import gymnasium as gym
import lightning as L
import numpy as np
from torch.utils.data import DataLoader, IterableDataset

from qprl_offline.data.batch import GoalBatch
from qprl_offline.data.episode_cache import CachedEpisodes, load_cached, store_cached
from qprl_offline.data.goal_sampler import (
    FlatTransitions,
    GoalSampler,
    GoalSamplingConfig,
    lift_goals,
)
from qprl_offline.data.storage import GOAL_KEYS, load_dataset, read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.models.actions import ActionSpace
from qprl_offline.paths import validate_dataset_id

CostSource = Literal["auto", "info", "reward", "unit"]
"""Where step costs come from: see `GoalDataModule`."""
COST_SOURCES: tuple[str, ...] = get_args(CostSource)

_GOAL_MATCH_ATOL = 1e-5  # |observation[:, i] - achieved_goal[:, j]| allowed for "dim i is goal j"
_STD_FLOOR = 1e-6  # obs_std below this (a constant dim) is reported as 1 so normalising is a no-op
_TRAIN_STREAM, _VAL_STREAM = 0, 1  # the stream number in each batch's seed
_VAL_SPLIT_SALT = 0x56414C  # keeps the held-out episode draw apart from the batch streams


class GoalBatchStream(IterableDataset):
    """Yields whole `GoalBatch` objects; use with `DataLoader(batch_size=None, num_workers=0)`.

    `position()` is asked at the start of each pass for (rank, epoch, first batch); batch `k`
    is then drawn with `default_rng([seed, stream, rank, epoch, k])`.
    """

    def __init__(
        self,
        sampler: GoalSampler,
        batch_size: int,
        num_batches: int,
        seed: int,
        stream: int,
        position: Callable[[], tuple[int, int, int]],
        on_batch: Callable[[int, int], None] | None = None,
    ) -> None:
        super().__init__()
        self.sampler = sampler
        self.batch_size = batch_size
        self.num_batches = num_batches
        self.seed = seed
        self.stream = stream
        self._position = position
        self._on_batch = on_batch

    def __len__(self) -> int:
        return self.num_batches

    def batch_at(self, rank: int, epoch: int, step: int) -> GoalBatch:
        """The batch at one stream position (what iteration yields there)."""
        rng = np.random.default_rng([self.seed, self.stream, rank, epoch, step])
        return GoalBatch.from_numpy(self.sampler.sample(self.batch_size, rng))

    def __iter__(self) -> Iterator[GoalBatch]:
        rank, epoch, start = self._position()
        for step in range(start, self.num_batches):
            batch = self.batch_at(rank, epoch, step)
            if self._on_batch is not None:
                self._on_batch(epoch, step + 1)
            yield batch


class GoalDataModule(L.LightningDataModule):
    """Goal-relabelled batches from a Minari dataset whose observations are goal dicts.

    Any such dataset works, not only those this library writes: observations must be a Dict
    space with 'observation', 'achieved_goal' and 'desired_goal' Boxes, actions a Box or a
    Discrete space (whose actions the batches carry as one-hot vectors).

    Args:
        dataset_id: Minari dataset id under MINARI_DATASETS_PATH.
        batch_size: transitions per batch.
        p_current, p_future, p_random: goal mixture (must sum to 1). The defaults are OGBench's
            value-goal mixture for HER-style learners; a learner may set its own.
        gamma: discount of the geometric offset to future goals (mean offset 1 / (1 - gamma)).
        actor_goals: goals the actor trains on: "same" (the mixture above), "future_uniform"
            (OGBench's actor goals: a later state of the trajectory, uniform) or
            "future_geometric"; batches then carry ``actor_goals``.
        chain_episodes: join consecutive episodes that start where the previous one ended
            (PointMaze's goal segments of one collection run, D4RL's cut trajectories) into
            one trajectory, so future goals can lie several segments ahead.
        hazard_oversample, hazard_window: draw the transitions in the ``hazard_window`` steps
            up to a hazard entry ``hazard_oversample`` times as often (batches carry
            ``hazard_entries`` either way, from the relabelled step info ``hazard_entry``).
        seed: seed of every batch stream and of the validation split.
        steps_per_epoch: training batches per epoch (the stream is endless in principle).
        cost_source: "auto" uses the step info 'cost' if the dataset has one, else -reward if
            qprl relabelled it (metadata qprl.kind == "relabelled"), else a unit cost per step
            (as QRL does). "info", "reward" and "unit" force one source.
        val_fraction: fraction of episodes held out for validation batches (0: no validation).
        val_batches: validation batches per validation run (fixed: the same every time).
        goal_dims: observation indices the achieved goal occupies; None detects them from data.
        cache: keep a flat-array copy of the episodes inside the dataset folder so later runs
            load in about a second (see `episode_cache`); False always reads the dataset.
    """

    def __init__(
        self,
        dataset_id: str,
        batch_size: int = 256,
        p_current: float = 0.2,
        p_future: float = 0.5,
        p_random: float = 0.3,
        gamma: float = 0.99,
        seed: int = 0,
        steps_per_epoch: int = 1000,
        cost_source: CostSource = "auto",
        val_fraction: float = 0.0,
        val_batches: int = 10,
        goal_dims: Sequence[int] | None = None,
        cache: bool = True,
        actor_goals: str = "same",
        chain_episodes: bool = False,
        hazard_oversample: float = 1.0,
        hazard_window: int = 10,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        # Check what needs no data first, so a config mistake fails before a long load.
        self.sampling = GoalSamplingConfig(p_current, p_future, p_random, gamma, actor_goals,
                                           hazard_oversample, hazard_window)
        self.chain_episodes = bool(chain_episodes)
        for name, value in (
            ("batch_size", batch_size),
            ("steps_per_epoch", steps_per_epoch),
            ("val_batches", val_batches),
        ):
            if int(value) != value or value <= 0:
                raise QPRLError(f"GoalDataModule: {name}={value!r} must be a positive integer.")
        if cost_source not in COST_SOURCES:
            raise QPRLError(
                f"GoalDataModule: unknown cost_source {cost_source!r}; use one of {COST_SOURCES}."
            )
        if not (0.0 <= val_fraction < 1.0):
            raise QPRLError(
                f"GoalDataModule: val_fraction={val_fraction} must lie in [0, 1) "
                "(the share of episodes held out for validation)."
            )
        self.dataset_id = validate_dataset_id(dataset_id)
        self.batch_size = int(batch_size)
        self.seed = int(seed)
        self.steps_per_epoch = int(steps_per_epoch)
        self.cost_source = cost_source
        self.val_fraction = float(val_fraction)
        self.val_batches = int(val_batches)
        self._goal_dims_arg = None if goal_dims is None else [int(d) for d in goal_dims]
        self.cache = bool(cache)

        self._loaded = False
        self._epoch_counter = 0  # passes over the train stream, when no Trainer is attached
        self._stream_position = (0, 0)  # (epoch, next batch) of the train stream
        self._resume: tuple[int, int] | None = None

    # ------------------------------------------------------------------ loading

    def setup(self, stage: str | None = None) -> None:
        """Load the dataset into flat arrays; later calls (any stage) do nothing."""
        if self._loaded:
            return
        # storage.load_dataset turns a missing or corrupt dataset into a QPRLError that names
        # the path searched (MINARI_DATASETS_PATH) and the command that builds it.
        dataset = load_dataset(self.dataset_id)
        self.qprl_metadata: dict[str, Any] = read_qprl_metadata(dataset)
        spec = dataset.env_spec
        self.env_id: str | None = spec.id if spec is not None else self.qprl_metadata.get("env_id")
        self.env_kwargs: dict[str, Any] = dict(
            spec.kwargs if spec is not None else self.qprl_metadata.get("env_kwargs") or {}
        )
        self.cost_model_config: dict[str, Any] | None = self.qprl_metadata.get("cost_model")
        _check_spaces(dataset, self.dataset_id)
        self.action_space = ActionSpace.from_gym(dataset.action_space,
                                                 f"Dataset {self.dataset_id!r}")

        episodes = self._load_episodes(dataset)
        self.cost_source_used: str = episodes.cost_source
        self.goal_dim = int(episodes.achieved_goals.shape[1])
        self.goal_dims = np.asarray(
            _resolve_goal_dims(episodes.observations, episodes.achieved_goals,
                               self._goal_dims_arg, self.dataset_id),
            dtype=np.int64,
        )

        train_eps, val_eps = _split_episodes(
            episodes.lengths, self.val_fraction, self.seed, self.dataset_id
        )
        # Every episode in order: the (memory-mapped) arrays as they are; a split copies.
        self.train_transitions = (episodes.transitions() if not val_eps.size
                                  else episodes.subset(train_eps))
        self.val_transitions = episodes.subset(val_eps) if val_eps.size else None
        del episodes
        available = self.train_transitions.num_transitions
        if self.batch_size > available:
            raise QPRLError(
                f"batch_size {self.batch_size} exceeds the {available:,} training transitions of "
                f"{self.dataset_id!r}: every batch would repeat most of the data (and a large "
                "one may not fit in memory). Use a batch size of at most the dataset's size, "
                "or build a larger dataset."
            )
        if self.chain_episodes:
            for transitions in (self.train_transitions, self.val_transitions):
                if transitions is not None:
                    transitions.chain()

        obs = self.train_transitions.observations
        self.obs_mean = obs.mean(axis=0, dtype=np.float64).astype(np.float32)
        std = obs.std(axis=0, dtype=np.float64).astype(np.float32)
        self.obs_std = np.where(std < _STD_FLOOR, 1.0, std).astype(np.float32)
        self.goal_template = self.obs_mean.copy()
        self.obs_dim = self.train_transitions.obs_dim
        self.action_dim = self.train_transitions.action_dim

        self.train_sampler = GoalSampler(
            self.train_transitions, self.sampling, self.goal_dims, self.goal_template
        )
        self.val_sampler = (
            None
            if self.val_transitions is None
            else GoalSampler(
                self.val_transitions, self.sampling, self.goal_dims, self.goal_template
            )
        )
        self._loaded = True

    def _load_episodes(self, dataset: Any) -> CachedEpisodes:
        """From the flat-array copy when it matches the data, else from the dataset (and then
        write the copy for the next run, and train on it); see `episode_cache`."""
        if self.cache:
            cached = load_cached(self.dataset_id, self.cost_source)
            if cached is not None:
                return cached
        episodes = _read_episodes(dataset, self.dataset_id, self.cost_source, self.qprl_metadata,
                                  self.action_space).to_flat()
        if self.cache and store_cached(self.dataset_id, self.cost_source, episodes):
            cached = load_cached(self.dataset_id, self.cost_source)
            if cached is not None:  # the mapped copy, so the first run shares it too
                return cached
        return episodes

    def _ensure_setup(self) -> None:
        if not self._loaded:
            self.setup()

    def __getattr__(self, name: str) -> Any:
        # Dataset properties (obs_dim, goal_dims, ...) exist once setup() ran; asking for one
        # earlier loads the data, so `QPRL.from_datamodule(dm)` works before Trainer.fit.
        if name in _LAZY_ATTRIBUTES and not self.__dict__.get("_loaded", True):
            self.setup()
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ------------------------------------------------------------------ goals and batches

    def lift_goals(self, desired_goal: np.ndarray) -> np.ndarray:
        """Goal values (..., goal_dim) -> goal states (..., obs_dim), as the batches lift them."""
        self._ensure_setup()
        return lift_goals(np.asarray(desired_goal), self.goal_template, self.goal_dims)

    def sample(self, rng: np.random.Generator, batch_size: int | None = None) -> GoalBatch:
        """One training-distribution batch drawn with `rng` (outside any epoch stream)."""
        self._ensure_setup()
        return GoalBatch.from_numpy(self.train_sampler.sample(batch_size or self.batch_size, rng))

    def train_stream(self) -> GoalBatchStream:
        self._ensure_setup()
        return GoalBatchStream(
            self.train_sampler,
            self.batch_size,
            self.steps_per_epoch,
            self.seed,
            _TRAIN_STREAM,
            self._train_position,
            self._record_train_position,
        )

    def train_dataloader(self) -> DataLoader:
        return DataLoader(self.train_stream(), batch_size=None, num_workers=0)

    def val_dataloader(self) -> DataLoader | list:
        """Fixed validation batches from held-out episodes; [] when val_fraction is 0."""
        self._ensure_setup()
        if self.val_sampler is None:
            return []
        stream = GoalBatchStream(
            self.val_sampler,
            self.batch_size,
            self.val_batches,
            self.seed,
            _VAL_STREAM,
            lambda: (self._rank(), 0, 0),
        )
        return DataLoader(stream, batch_size=None, num_workers=0)

    # ------------------------------------------------------------------ positions and resume

    def _trainer(self) -> Any:
        """The attached Trainer while it runs `fit` (its progress counters are the truth)."""
        trainer = self.__dict__.get("trainer")
        if trainer is None or getattr(getattr(trainer, "state", None), "fn", None) != "fit":
            return None
        return trainer

    def _rank(self) -> int:
        trainer = self.__dict__.get("trainer")
        return int(getattr(trainer, "global_rank", 0)) if trainer is not None else 0

    def _train_position(self) -> tuple[int, int, int]:
        trainer = self._trainer()
        if trainer is not None:
            epoch = int(trainer.current_epoch)
        else:
            epoch = self._epoch_counter
        start = 0
        if self._resume is not None:
            resume_epoch, resume_step = self._resume
            self._resume = None
            if trainer is None:
                epoch = resume_epoch
            if epoch == resume_epoch:
                start = min(resume_step, self.steps_per_epoch)
        self._epoch_counter = epoch + 1
        self._stream_position = (epoch, start)
        return self._rank(), epoch, start

    def _record_train_position(self, epoch: int, next_step: int) -> None:
        self._stream_position = (epoch, next_step)

    def state_dict(self) -> dict[str, Any]:
        """The train stream's position: batches already *trained on*, not merely prefetched.

        Under a Trainer this is read from its progress counters (the loader runs one batch
        ahead of training); without one, it is the position after the last batch yielded.
        """
        epoch, step = self._stream_position
        trainer = self._trainer()
        if trainer is not None:
            epoch = int(trainer.current_epoch)
            progress = trainer.fit_loop.epoch_loop.batch_progress.current
            step = int(progress.processed)
        if step >= self.steps_per_epoch:
            epoch, step = epoch + 1, 0
        return {"seed": self.seed, "epoch": epoch, "step": step}

    def load_state_dict(self, state_dict: Mapping[str, Any]) -> None:
        """Continue the train stream at a saved position (and with the saved seed)."""
        try:
            seed, epoch, step = (int(state_dict[k]) for k in ("seed", "epoch", "step"))
        except (KeyError, TypeError, ValueError) as err:
            raise QPRLError(
                f"GoalDataModule.load_state_dict: expected keys seed, epoch, step; got "
                f"{dict(state_dict)!r}. The checkpoint was not written by this data module."
            ) from err
        self.seed = seed
        self._resume = (epoch, step)
        self._epoch_counter = epoch
        self._stream_position = (epoch, step)

    # ------------------------------------------------------------------ reporting

    def describe(self) -> dict[str, Any]:
        """A JSON-able summary for logs and `qprl dataset info`-style output."""
        self._ensure_setup()
        t = self.train_transitions
        v = self.val_transitions
        return {
            "dataset_id": self.dataset_id,
            "env_id": self.env_id,
            "train_episodes": t.num_episodes,
            "train_transitions": t.num_transitions,
            "val_episodes": 0 if v is None else v.num_episodes,
            "val_transitions": 0 if v is None else v.num_transitions,
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "action_space": self.action_space.describe(),
            "goal_dims": self.goal_dims.tolist(),
            "cost_source": self.cost_source_used,
            "mean_cost": float(t.costs[t.valid_indices].mean()),
            "train_trajectories": t.num_trajectories,
            "train_hazard_entries": int(t.hazard_entries.sum()),
            "sampling": dataclasses.asdict(self.sampling),
        }


_LAZY_ATTRIBUTES = frozenset(
    {
        "obs_dim",
        "action_dim",
        "goal_dim",
        "goal_dims",
        "goal_template",
        "obs_mean",
        "obs_std",
        "qprl_metadata",
        "env_id",
        "env_kwargs",
        "cost_model_config",
        "cost_source_used",
        "action_space",
        "train_transitions",
        "val_transitions",
        "train_sampler",
        "val_sampler",
    }
)


# ---------------------------------------------------------------------- dataset reading


class _Episodes:
    """Per-episode arrays from one pass over a dataset (float32), before flattening."""

    def __init__(self, cost_source: str) -> None:
        self.cost_source = cost_source
        self.ids: list[int] = []
        self.observations: list[np.ndarray] = []
        self.achieved_goals: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.costs: list[np.ndarray] = []
        self.hazard_entries: list[np.ndarray] = []

    @property
    def lengths(self) -> np.ndarray:
        return np.asarray([len(a) for a in self.actions], dtype=np.int64)

    def to_flat(self) -> CachedEpisodes:
        """The episodes in the flat layout of the cache (in memory)."""
        flat = FlatTransitions.from_episodes(
            self.observations, self.actions, self.costs, achieved_goals=self.achieved_goals,
            episode_ids=self.ids, hazard_entries=self.hazard_entries)
        return CachedEpisodes.from_transitions(flat, self.cost_source)


def _check_spaces(dataset: Any, dataset_id: str) -> None:
    space = dataset.observation_space
    if not isinstance(space, gym.spaces.Dict) or not all(k in space.spaces for k in GOAL_KEYS):
        raise QPRLError(
            f"Dataset {dataset_id!r} does not have goal-dict observations: its observation space "
            f"is {space}. GoalDataModule needs a Dict space with keys 'observation', "
            "'achieved_goal' and 'desired_goal' (as gymnasium-robotics goal envs give)."
        )
    for key in GOAL_KEYS:
        if not isinstance(space.spaces[key], gym.spaces.Box):
            raise QPRLError(
                f"Dataset {dataset_id!r}: observation key {key!r} is {space.spaces[key]}, "
                "but GoalDataModule needs a Box (a flat float array) there."
            )
    ag, dg = space.spaces["achieved_goal"].shape, space.spaces["desired_goal"].shape
    if int(np.prod(ag)) != int(np.prod(dg)):
        raise QPRLError(
            f"Dataset {dataset_id!r}: achieved_goal has shape {ag} but desired_goal {dg}; "
            "they must live in the same goal space."
        )
    if not isinstance(dataset.action_space, (gym.spaces.Box, gym.spaces.Discrete)):
        raise QPRLError(
            f"Dataset {dataset_id!r}: action space {dataset.action_space} is neither a Box nor "
            "a Discrete space; GoalDataModule reads continuous (Box) or discrete actions."
        )


def _resolve_cost_source(requested: str, first_infos: Any, metadata: Mapping[str, Any]) -> str:
    if requested != "auto":
        return requested
    if isinstance(first_infos, Mapping) and "cost" in first_infos:
        return "info"
    if metadata.get("kind") == "relabelled":
        return "reward"
    warnings.warn(
        "The dataset has no step costs (no step info 'cost', not relabelled by qprl), so it "
        "trains on a unit cost per step (QRL's convention). Relabel it with `qprl dataset "
        "relabel` for asymmetric costs, or pass data.cost_source: unit to say so.",
        UserWarning, stacklevel=2,
    )
    return "unit"


def _episode_costs(episode: Any, source: str, dataset_id: str) -> np.ndarray:
    steps = len(episode.actions)
    if source == "unit":
        return np.ones(steps, dtype=np.float32)
    if source == "reward":
        costs = -np.asarray(episode.rewards, dtype=np.float64).reshape(-1)
    else:
        infos = episode.infos if isinstance(episode.infos, Mapping) else {}
        if "cost" not in infos:
            raise QPRLError(
                f"Dataset {dataset_id!r}, episode {episode.id}: cost_source 'info' needs a "
                "step info 'cost', which this episode lacks. Use cost_source='reward' or 'unit', "
                "or relabel the dataset with `qprl dataset relabel`."
            )
        costs = np.asarray(infos["cost"], dtype=np.float64).reshape(-1)
        if costs.size == steps + 1:  # Minari's collector also records the reset info
            costs = costs[1:]
    if costs.size != steps:
        raise QPRLError(
            f"Dataset {dataset_id!r}, episode {episode.id}: {costs.size} costs for {steps} steps."
        )
    return costs.astype(np.float32)


def _episode_hazard_entries(episode: Any, steps: int) -> np.ndarray:
    """Per step, whether it entered a hazard: the relabelled step info ``hazard_entry`` (T + 1
    rows, the reset row first), or all False for data without one."""
    infos = episode.infos if isinstance(episode.infos, Mapping) else {}
    if "hazard_entry" not in infos:
        return np.zeros(steps, dtype=bool)
    flags = np.asarray(infos["hazard_entry"], dtype=bool).reshape(-1)
    return flags[1:] if flags.size == steps + 1 else flags[:steps]


def _read_episodes(
    dataset: Any, dataset_id: str, cost_source: str, metadata: Mapping[str, Any],
    action_space: ActionSpace,
) -> _Episodes:
    """Every episode as float32 arrays; discrete actions become one-hot vectors."""
    episodes: _Episodes | None = None
    for episode in dataset.iterate_episodes():
        if episodes is None:
            episodes = _Episodes(_resolve_cost_source(cost_source, episode.infos, metadata))
        ep_id = int(episode.id)
        obs = np.asarray(episode.observations["observation"], dtype=np.float32)
        obs = obs.reshape(len(obs), -1)
        ag = np.asarray(episode.observations["achieved_goal"], dtype=np.float32)
        ag = ag.reshape(len(ag), -1)
        actions = action_space.encode(np.asarray(episode.actions),
                                      f"Dataset {dataset_id!r}, episode {ep_id}")
        steps = len(actions)
        if len(obs) != steps + 1 or len(ag) != steps + 1:
            raise QPRLError(
                f"Dataset {dataset_id!r}, episode {ep_id}: {len(obs)} observations for {steps} "
                "actions; a Minari episode stores T+1 observations for T steps."
            )
        costs = _episode_costs(episode, episodes.cost_source, dataset_id)
        for what, arr in (
            ("observations", obs),
            ("achieved goals", ag),
            ("actions", actions),
            ("costs", costs),
        ):
            if not np.isfinite(arr).all():
                bad = int(np.argwhere(~np.isfinite(arr))[0, 0])
                raise QPRLError(
                    f"Dataset {dataset_id!r}, episode {ep_id}: {what} contain NaN or inf "
                    f"(first at step {bad}). Rebuild or relabel the dataset, or drop that episode."
                )
        if episodes.cost_source != "unit" and steps and costs.min() <= 0:
            raise QPRLError(
                f"Dataset {dataset_id!r}, episode {ep_id}: costs must be strictly positive "
                f"(cost_source={episodes.cost_source!r} gives min {float(costs.min()):g}). "
                "Use cost_source='unit', or relabel with a cost model (`qprl dataset relabel`)."
            )
        episodes.hazard_entries.append(_episode_hazard_entries(episode, steps))
        episodes.ids.append(ep_id)
        episodes.observations.append(obs)
        episodes.achieved_goals.append(ag)
        episodes.actions.append(actions)
        episodes.costs.append(costs)
    if episodes is None or int(episodes.lengths.sum()) == 0:
        raise QPRLError(f"Dataset {dataset_id!r} holds no transitions.")
    return episodes


def _resolve_goal_dims(
    obs: np.ndarray, ag: np.ndarray, explicit: Sequence[int] | None, dataset_id: str
) -> list[int]:
    """Observation indices that hold the achieved goal, one per goal dim."""
    obs_dim, goal_dim = obs.shape[1], ag.shape[1]
    if explicit is not None:
        dims = list(explicit)
        if (
            len(dims) != goal_dim
            or len(set(dims)) != len(dims)
            or not all(0 <= d < obs_dim for d in dims)
        ):
            raise QPRLError(
                f"Dataset {dataset_id!r}: goal_dims={dims} must be {goal_dim} distinct "
                f"observation indices in 0..{obs_dim - 1} (one per achieved_goal dim)."
            )
        return dims
    dims: list[int] = []
    for j in range(goal_dim):
        match = next(
            (
                i
                for i in range(obs_dim)
                if i not in dims
                and np.allclose(obs[:, i], ag[:, j], rtol=0.0, atol=_GOAL_MATCH_ATOL)
            ),
            None,
        )
        if match is None:
            raise QPRLError(
                f"Dataset {dataset_id!r}: achieved_goal dim {j} equals no observation dim, so "
                "goals cannot be lifted to states automatically. Pass goal_dims=[...] (the "
                "observation indices that play the role of the goal) to GoalDataModule."
            )
        dims.append(match)
    return dims


def _split_episodes(
    lengths: np.ndarray, val_fraction: float, seed: int, dataset_id: str
) -> tuple[np.ndarray, np.ndarray]:
    """Episode positions for training and for validation (held out whole)."""
    all_eps = np.arange(lengths.size)
    if val_fraction <= 0.0:
        return all_eps, all_eps[:0]
    candidates = all_eps[lengths > 0]
    n_val = max(1, int(round(val_fraction * candidates.size)))
    if candidates.size - n_val < 1:
        raise QPRLError(
            f"Dataset {dataset_id!r} has {candidates.size} non-empty episodes; val_fraction="
            f"{val_fraction} leaves none for training. Lower val_fraction or use more data."
        )
    rng = np.random.default_rng([seed, _VAL_SPLIT_SALT])
    val = np.sort(rng.choice(candidates, size=n_val, replace=False))
    train = np.setdiff1d(all_eps, val)
    return train, val
