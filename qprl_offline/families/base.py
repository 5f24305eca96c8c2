"""The plug-in contract of an env family: what a family folder gives the rest of the library.

A family (PointMaze, FetchPush, or one of a user's own) is one folder under
``qprl_offline/families/`` that defines a :class:`Family` and registers it
(:mod:`qprl_offline.families.registry`). The shared code asks the family for everything
that depends on the env, and knows nothing else about it:

- **datasets**: the recipe type (its YAML keys and the expert's ``controller`` block), the
  collection env, the worker that collects one :class:`CollectionJob`, how steps are split
  over workers, the collection statistics and the dataset description;
- **costs**: the cost-model types (config ``type`` -> builder) the family's data is
  relabelled with;
- **evaluation**: how a protocol's tasks are read and checked, its random tasks, the
  protocol a dataset gets by default, the eval env's settings, and the :class:`Scenario`
  (reset options per task, the optimal-cost reference C*, the scripted expert, the
  ground-truth diagnostics and figures of a learned model).

The generic halves of these (the :class:`Protocol` and :class:`Task` records, the recipe's
shared keys) live here too, so a family depends only on this module, the cost models and
the models below it, never on the data, learner or evaluation layers above it.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.plain import to_plain
from qprl_offline.version import __version__

# --------------------------------------------------------------------------------------------
# Cost models
# --------------------------------------------------------------------------------------------


def describe_cost_config(type_name: str, config: Any) -> dict[str, Any]:
    """A cost model's ``describe()``: its ``type``, the library version and every field of its
    config dataclass as plain JSON values, which ``build_cost_model`` reads back."""
    out: dict[str, Any] = {"type": type_name, "library_version": __version__}
    for f in dataclasses.fields(config):
        out[f.name] = to_plain(getattr(config, f.name))
    return out


# --------------------------------------------------------------------------------------------
# Recipes and collection
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RelabelEntry:
    """One relabelled dataset to make from the built one (``relabel:`` list item)."""

    cost: Path
    """Cost config YAML (resolved to an existing file)."""
    dataset_id: str
    """Output dataset id, e.g. qprl/pointmaze-umaze-asym-v0."""


@dataclass(frozen=True)
class RecipeBase:
    """The recipe keys every family shares; a family adds its env's keys and its expert's
    ``controller`` block (an instance of ``controller_type``)."""

    family: ClassVar[str]
    """Family name (the optional ``family:`` key); it picks the collector and the expert."""
    controller_type: ClassVar[type]
    """The family's expert config class (the ``controller`` block)."""

    dataset_id: str
    """Output dataset id, e.g. qprl/pointmaze-umaze-v0."""
    env_id: str = ""
    """gymnasium env id the data is collected in."""
    total_steps: int = 1_000_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 1000
    """Longest episode (the env spec's horizon)."""
    eval_max_episode_steps: int = 0
    """Eval env horizon stored in the dataset; 0 = the family's default."""
    seed: int = 0
    """Root seed: the data depends only on (seed, num_workers)."""
    num_workers: int = 2
    """Worker processes collecting in parallel (the steps are split between them)."""
    description: str = ""
    """Free text appended to the dataset's description."""
    relabel: tuple[RelabelEntry, ...] = ()
    """Cost-relabelled datasets to make right after building."""
    source: Path | None = None
    """The recipe file this came from (not a YAML key)."""

    @property
    def resolved_env_id(self) -> str:
        return self.env_id

    @property
    def eval_horizon(self) -> int:
        return self.eval_max_episode_steps or self.max_episode_steps

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The YAML keys this family accepts."""
        return ("family", *(f.name for f in dataclasses.fields(cls) if f.name != "source"))

    @classmethod
    def parse_keys(cls, data: Mapping[str, Any]) -> dict[str, Any]:
        """The family's own keys of a recipe document, parsed (the shared ones are parsed by
        the data layer); none by default."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        """JSON form for dataset metadata (paths as strings, the source file included)."""
        out: dict[str, Any] = {"family": self.family}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "controller":
                value = dataclasses.asdict(value)
            elif f.name == "relabel":
                value = [{"cost": str(e.cost), "dataset_id": e.dataset_id} for e in value]
            elif isinstance(value, tuple):
                value = [list(r) if isinstance(r, tuple) else r for r in value]
            elif isinstance(value, Path):
                value = str(value)
            out[f.name] = value
        return out


@dataclass(frozen=True)
class CollectionJob:
    """Everything one collection worker needs (picklable, so spawned processes can take it)."""

    env_id: str
    env_kwargs: dict[str, Any]
    """Kwargs of the collection env (a PointMaze's maze_map, continuing_task, ...)."""
    controller: Any
    """The family's expert config."""
    steps: int
    max_episode_steps: int
    seed: np.random.SeedSequence
    worker: int


Report = Callable[[int], None]
"""Progress callback: a worker calls it with the number of steps done since its last call."""
Worker = Callable[[CollectionJob, Report], list[EpisodeArrays]]
"""Collects one job's steps in one env; module-level, so spawned processes can import it."""


def split_steps(total_steps: int, num_workers: int) -> list[int]:
    """Steps per worker: as equal as possible, the first ones take the remainder."""
    base, extra = divmod(total_steps, num_workers)
    return [base + (1 if i < extra else 0) for i in range(num_workers) if base or i < extra]


# --------------------------------------------------------------------------------------------
# Evaluation protocols
# --------------------------------------------------------------------------------------------


def grid_cell(value: Any, what: str) -> tuple[int, int]:
    """A protocol task end that names a grid cell: [row, col], two integers (mazes, grids)."""
    if (
        not isinstance(value, Sequence)
        or isinstance(value, str)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise QPRLError(f"{what} must be a cell [row, col] of two integers, got {value!r}.")
    return (int(value[0]), int(value[1]))


@dataclass(frozen=True)
class Task:
    """One start/goal pair, in the family's own terms (maze cells, table positions, ...)."""

    name: str
    """Label used in tables and figures."""
    start: tuple[Any, ...]
    """Where the episode starts (the family's scenario turns it into reset options)."""
    goal: tuple[Any, ...]
    """Where the goal lies."""


@dataclass(frozen=True)
class Protocol:
    """What to run and how to score it for one env (``eval/*.yaml``).

    The keys here are the ones every family shares; a family's own keys (a maze map, a
    position noise, ...) are in ``options``, with the defaults the family declares, and
    appear beside the shared keys in the YAML file and in ``to_dict()``.
    """

    name: str
    """Protocol name (file stem), written into results."""
    env_id: str
    """Gymnasium id of the env."""
    family: str
    """The env family that reads the tasks and scores the episodes."""
    success_threshold: float
    """Goal radius in the goal's own units (the family's default is the env's own)."""
    tasks: tuple[Task, ...] = ()
    """Fixed tasks, each run ``episodes_per_task`` times."""
    episodes_per_task: int = 10
    """Episodes per fixed task (each with its own seed)."""
    max_episode_steps: int = 300
    """Step limit per episode."""
    seed: int = 10_000
    """Base of the evaluation seeds; far from training seeds, so eval never replays their noise."""
    random_goals: int = 0
    """Episodes of the random-goals mode (tasks the family draws); 0 = off."""
    success_bonus: float = 50.0
    """Reward for reaching the goal, added to -cost to form the return, so that a policy that
    sits still (cheap, never arrives) cannot outscore one that arrives."""
    lyapunov_eps: float = 0.0
    """Slack eps in Phi(s') > Phi(s) + eps, used when the policy does not carry its own."""
    diagnostic_pairs: int = 512
    """Random (state, goal) pairs for the rank-correlation diagnostics."""
    options: Mapping[str, Any] = field(default_factory=dict)
    """The family's own keys (see ``Family.protocol_options``)."""
    source: str | None = field(default=None, compare=False)
    """File the protocol came from, if any."""

    def option(self, key: str) -> Any:
        """One of the family's own keys."""
        if key not in self.options:
            raise QPRLError(f"Protocol {self.name!r} ({self.family}) has no option {key!r}.")
        return self.options[key]

    def task_seed(self, task_index: int, episode: int) -> int:
        """Seed of one fixed-task episode: distinct for every (task, episode)."""
        return self.seed + 1_000 * task_index + episode

    def random_seed(self, episode: int) -> int:
        """Seed of one random-goals episode (its own range, away from the fixed tasks)."""
        return self.seed + 500_000 + episode

    def random_rng(self) -> np.random.Generator:
        """The generator random-goal tasks are drawn from (fixed by the protocol seed)."""
        return np.random.default_rng(self.seed + 999_983)

    def with_overrides(self, **changes: Any) -> Protocol:
        """A copy with some shared fields replaced (e.g. fewer episodes for a quick run),
        re-checked. Tasks and the family's options are fixed by the protocol file."""
        unknown = set(changes) - set(SHARED_PROTOCOL_KEYS)
        if unknown:
            raise QPRLError(f"Unknown protocol field(s) {sorted(unknown)}.")
        fixed = set(changes) & {"tasks", "family"}
        if fixed:
            raise QPRLError(f"Protocol field(s) {sorted(fixed)} cannot be overridden; write "
                            "another protocol file.")
        out = dataclasses.replace(self, **changes)
        out.check_shared()
        return out

    def check_shared(self) -> None:
        """Check the keys every family shares, with messages naming the file."""
        where = f" in {self.source}" if self.source else ""
        for name, lo in (("episodes_per_task", 0), ("max_episode_steps", 1),
                         ("random_goals", 0), ("diagnostic_pairs", 0)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < lo:
                raise QPRLError(
                    f"Protocol{where}: {name} must be an integer >= {lo}, got {value!r}.")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise QPRLError(
                f"Protocol{where}: seed must be a non-negative integer, got {self.seed!r}.")
        for name in ("success_threshold", "success_bonus", "lyapunov_eps"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not np.isfinite(value) or value < 0):
                raise QPRLError(f"Protocol{where}: {name} must be a number >= 0, got {value!r}.")
        if self.success_threshold <= 0:
            raise QPRLError(f"Protocol{where}: success_threshold must be > 0.")
        if not self.tasks and self.random_goals == 0:
            raise QPRLError(
                f"Protocol{where} has no tasks and random_goals is 0: nothing to run.")
        names = [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise QPRLError(f"Protocol{where}: task names must be unique, got {names}.")

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self)
            if f.name not in ("options", "source", "tasks")
        }
        d["tasks"] = [
            {"name": t.name, "start": list(t.start), "goal": list(t.goal)} for t in self.tasks
        ]
        d.update(self.options)
        return d


SHARED_PROTOCOL_KEYS = tuple(
    f.name for f in dataclasses.fields(Protocol) if f.name not in ("options", "source")
)
"""The protocol keys every family accepts."""


# --------------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------------


class Scenario(ABC):
    """The family-specific half of an evaluation under one protocol and cost model.

    The evaluator's episode loop, metrics and reports are family-free; a scenario supplies
    the rest. Build it once per evaluation: what it precomputes (an oracle, reference
    rollouts) is then shared by the episodes, the diagnostics and the report's figures.
    """

    def __init__(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> None:
        self.protocol = protocol
        self.cost_model = cost_model
        self.env_id = env_id
        self.dataset_env_kwargs = dict(env_kwargs or {})

    @abstractmethod
    def reset_options(self, task: Task) -> dict[str, Any]:
        """Reset options that put a sub-env on ``task``."""

    @abstractmethod
    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        """C* from an episode's actual start (achieved goal) to within ``radius`` of its goal."""

    def prefetch_optimal_cost(  # noqa: B027 - most C* are cheap: nothing to start early
        self, start: np.ndarray, goal: np.ndarray, *, radius: float, processes: bool
    ) -> None:
        """Called as an episode starts, with the ``optimal_cost`` arguments its end will ask
        for. A scenario whose C* is a rollout may start it now, in a worker process when
        ``processes`` (the evaluation steps its envs in processes too), so that it runs while
        the episodes do. The default does nothing: ``optimal_cost`` computes it when asked."""

    @abstractmethod
    def expert(self) -> Any:
        """The noise-free scripted expert (a goal policy), for normalised returns."""

    def diagnostics(self, policy: Any, obs_dim: int) -> dict[str, float]:
        """Rank correlations of the model's d and Phi with the ground truth, where it has them."""
        return {}

    def route_policy(self, controller: Any, spacing: float, avoid_hazards: bool = False) -> Any:
        """``controller`` following waypoints ``spacing`` apart along the ground truth's optimal
        route (an upper bound for planners), where the family has one; with ``avoid_hazards``,
        the cheapest route that enters no hazard."""
        raise QPRLError(f"The {self.protocol.family} family has no optimal route to follow; "
                        "evaluate without --oracle-route.")

    def figures(self, result: Any, policy: Any | None, out_dir: Path) -> dict[str, Path]:
        """The family's figures of an evaluation (trajectories, learned fields), if any."""
        return {}

    def close(self) -> None:  # noqa: B027 - most scenarios open nothing
        """Release what the scenario opened (an env for reference rollouts)."""


# --------------------------------------------------------------------------------------------
# The family
# --------------------------------------------------------------------------------------------


class Family(ABC):
    """One env family. Subclass it in the family's folder and register an instance."""

    name: ClassVar[str]
    """The family's name: recipes' and protocols' ``family:`` key."""
    recipe_type: ClassVar[type[RecipeBase]]
    """The family's recipe dataclass (shared keys plus its own)."""
    env_prefixes: ClassVar[tuple[str, ...]] = ()
    """Env ids starting with one of these belong to the family (for files without a
    ``family:`` key, and for checkpoints, which record the env id)."""
    cost_model_types: ClassVar[Mapping[str, Callable[[Mapping[str, Any]], CostModel]]] = {}
    """Cost config ``type`` -> builder, for the cost models of this family's data."""
    protocol_options: ClassVar[Mapping[str, Any]] = {}
    """The family's own protocol keys and their defaults (in ``Protocol.options``)."""
    algorithm_name: ClassVar[str] = ""
    """Minari's ``algorithm_name`` of the datasets this family's expert collects."""
    goal_radius: ClassVar[float | None] = None
    """Distance at which the env counts a goal as reached (its own success test), in the
    goal's units: the default success threshold of protocols and of HER relabelling."""
    summary_note: ClassVar[str] = (
        "C* the optimal cost to the goal region; Cost / C* is 1.0 at best")
    """What C* means in this family, for an evaluation summary's footnote."""

    # ----- environments -----------------------------------------------------------------

    def claims_env(self, env_id: str) -> bool:
        """Whether ``env_id`` belongs to this family."""
        return any(env_id.startswith(p) for p in self.env_prefixes)

    def register_envs(self) -> None:  # noqa: B027 - families on gymnasium's own ids need none
        """Make the family's env ids known to ``gym.make`` (called before any env is made)."""

    def wrap_env(self, env: gym.Env) -> gym.Env:
        """The live env with the family's wrappers (e.g. reset options that place a task)."""
        return env

    # ----- datasets ---------------------------------------------------------------------

    @abstractmethod
    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        """The env the expert collects in; refuses env ids it cannot drive, with a QPRLError."""

    @abstractmethod
    def worker(self) -> Worker:
        """The module-level function that collects one job (spawned processes import it)."""

    def env_kwargs(self, recipe: Any) -> dict[str, Any]:
        """Recipe -> kwargs of the collection env (stored in the dataset's env specs)."""
        return {}

    def split(self, total_steps: int, num_workers: int, episode_steps: int) -> list[int]:
        """Steps per worker."""
        return split_steps(total_steps, num_workers)

    def statistics(self, episodes: list[EpisodeArrays]) -> dict[str, Any]:
        """Collection statistics for the metadata; ``goals_reached`` is required."""
        return {"goals_reached": sum(bool(ep.terminations[-1]) for ep in episodes)}

    @abstractmethod
    def description(self, recipe: Any) -> str:
        """Recipe -> the dataset description (before the recipe's own description)."""

    def check_relabel(  # noqa: B027 - most families check nothing
            self, cost_model: CostModel, metadata: Mapping[str, Any], dataset_id: str) -> None:
        """Refuse a cost model made for other data than ``dataset_id`` (e.g. another maze)."""

    # ----- evaluation -------------------------------------------------------------------

    @abstractmethod
    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        """One end of a protocol task, parsed and checked; ``what`` names it in errors."""

    def check_protocol(self, protocol: Protocol, where: str) -> None:  # noqa: B027
        """Checks of a whole protocol beyond its task ends (e.g. no task starts at its goal)."""

    @abstractmethod
    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        """``count`` reproducible random tasks, drawn from ``protocol.random_rng()``."""

    def default_protocol(self, env_id: str, env_kwargs: Mapping[str, Any]) -> Protocol | None:
        """The protocol a dataset from ``env_id`` is evaluated under without ``--protocol``."""
        return None

    def eval_env_kwargs(self, env_kwargs: Mapping[str, Any] | None,
                        protocol: Protocol) -> dict[str, Any]:
        """The dataset's env kwargs with evaluation settings forced (one goal, the horizon)."""
        out = dict(env_kwargs or {})
        out["max_episode_steps"] = protocol.max_episode_steps
        return out

    def env_kwargs_of_cost(self, cost_model: CostModel) -> dict[str, Any]:
        """Env kwargs implied by a cost model alone (a maze's map), for the scripted expert
        and random policies, which have no dataset."""
        return {}

    @abstractmethod
    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        """The evaluation scenario for a protocol and cost model."""

    def __repr__(self) -> str:
        return f"<env family {self.name!r}>"
