"""Benchmark suites: the YAML files in ``eval/suites/`` that say what is compared, and how.

A suite names its datasets (a recipe, the dataset id it yields and its size), its methods (a
trainer config per maze, ``{maze}`` in the path is filled in), the seeds, one shared budget
(gradient steps and batch size, applied to every method so the comparison is fair), the
evaluation (protocol per dataset, episodes per task) and the tables to build. The runs are
implied by the tables: every (method, dataset) pair a table shows, times every seed.

Keys are strict: an unknown key is an error that names it, where it is, and the allowed keys.
Relative paths resolve against the suite's folder, then the repository root, then the cwd.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qprl_offline.errors import QPRLError, parses_user_document
from qprl_offline.evaluation.shield import ShieldConfig
from qprl_offline.paths import validate_dataset_id
from qprl_offline.plain import to_plain
from qprl_offline.yaml_files import read_yaml

SUITE_KEYS = ("name", "description", "seeds", "dataset_suffix", "budget", "training",
              "evaluation", "datasets", "methods", "tables")
BUDGET_KEYS = ("max_steps", "batch_size", "dataset_steps")
TRAINING_KEYS = ("checkpoint_every", "periodic_eval_every", "periodic_eval_episodes")
EVALUATION_KEYS = ("episodes_per_task", "random_goals", "figures", "reference")
DATASET_KEYS = ("recipe", "dataset_id", "maze", "protocol", "steps", "label")
METHOD_KEYS = ("config", "label", "model", "data", "planner", "oracle_route", "temperature",
               "evaluates", "controller", "shield", "batch_size", "seeds", "policy", "max_steps")
EVAL_ONLY_KEYS = ("label", "planner", "oracle_route", "temperature", "evaluates", "controller",
                  "shield", "seeds")
"""What a method that ``evaluates`` another one's checkpoints may set: it trains nothing."""
PLANNER_KEYS = ("landmarks", "reach", "reach_steps", "sampling", "give_up_after",
                "avoid_hazards", "break_loops", "data_support", "straight_when_clear")
PLANNER_SWITCHES = ("avoid_hazards", "break_loops", "straight_when_clear")
"""Planner keys that are true or false (``qprl eval --avoid-hazards``, ``--break-loops``,
``--straight-when-clear``)."""
SHIELD_KEYS = ("critic", "delta", "candidates", "lookahead")
"""A method's ``shield``: the method whose checkpoint (same dataset, same seed) holds the
constraint-cost critic Q_c, the largest Q_c an executed action may have, how many actions
it scores, and the steps of the braking lookahead beside or instead of the critic (``qprl
eval --shield-critic --shield-delta --shield-candidates --shield-lookahead``)."""
TABLE_KEYS = ("kind", "title", "methods", "datasets", "pairs", "reference", "note")
PAIR_KEYS = ("symmetric", "asymmetric", "label")
TABLE_KINDS = ("main", "gap", "ablation", "paired", "safety", "curve", "planner")
"""main: methods x datasets (success, cost / C*, hazards); gap: symmetric vs asymmetric
success per method; ablation: variants against a reference method on some datasets; paired:
cost / C* against a reference method on the episodes both solved; safety: per dataset, hazard
entries against a reference method, episodes with an entry, shield interventions, success and
cost / C*; curve: per dataset, each method's success at every periodic evaluation (what more
gradient steps buy), beside its final evaluation; planner: per dataset, each planner row's
landmarks, graph build, Dijkstra per goal, and per control step the controller's time beside
the planner's own."""

SPEC_VERSION = 2
"""Part of every run's fingerprint: bumped when the runner changes what a run computes, so
results made the old way count as stale instead of being mixed into new tables. Version 2
added the trainer config's content hash (an edited config reruns its runs)."""

_NAME = re.compile(r"^[a-z0-9][a-z0-9_.]*(?:-[a-z0-9_.]+)*$")
_MAZE_PLACEHOLDER = "{maze}"
_RECIPE_PLACEHOLDER = "{recipe}"
"""Replaced by the dataset's recipe file stem (pointmaze-medium, fetchpush), so one method
entry finds its trainer config on every family's datasets (trainers/qprl-{recipe}.yaml)."""


@dataclass(frozen=True)
class Budget:
    """What every run gets, whatever its method: the fair-comparison part of the suite."""

    max_steps: int
    """Gradient steps per run (``trainer.max_steps``)."""
    batch_size: int
    """Batch size per run (``data.batch_size``)."""
    dataset_steps: int
    """Environment steps per dataset, unless a dataset entry sets its own ``steps``."""


@dataclass(frozen=True)
class TrainingOptions:
    """How runs are trained beyond the budget (none of this changes the learned model)."""

    checkpoint_every: int = 1000
    """Steps between checkpoints (a crashed run resumes from the last one)."""
    periodic_eval_every: int = 0
    """Steps between cheap online evaluations during training (eval/success learning
    curves); 0 turns them off, and the curves fall back to the training losses."""
    periodic_eval_episodes: int = 1
    """Episodes per task of each periodic evaluation."""


@dataclass(frozen=True)
class EvaluationOptions:
    """The final online evaluation of every run's checkpoint."""

    episodes_per_task: int = 10
    """Episodes per protocol task (each protocol has five tasks)."""
    random_goals: int = 0
    """Extra episodes in the protocol's random-goals mode (0: off)."""
    figures: bool = True
    """Write each run's evaluation figures (trajectories, Phi, d) beside its results."""
    reference: bool = False
    """Also run the scripted expert and a random policy per run (for the normalised return);
    they do not depend on the model, so the suite leaves them off by default."""


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset the suite trains on."""

    name: str
    """Short name used in run names and tables, e.g. medium-asym."""
    recipe: Path
    """The recipe that builds it (datasets/pointmaze-medium.yaml), resolved."""
    recipe_text: str
    """The recipe path as the suite wrote it."""
    dataset_id: str
    """The id trained on (with the suite's dataset_suffix applied)."""
    recipe_id: str
    """The id as the recipe names it (before the suffix)."""
    maze: str
    """Maze name, filled into method config paths ({maze}); '' for non-maze datasets."""
    protocol: Path | None
    """Evaluation protocol file (None: the evaluator's default for the maze)."""
    protocol_text: str
    """The protocol path as the suite wrote it ('' for the default)."""
    steps: int
    """Environment steps of the dataset (the recipe is built with this size)."""
    label: str
    """Column / row label in tables."""


@dataclass(frozen=True)
class MethodSpec:
    """One method (or ablation) the suite trains."""

    name: str
    """Short name used in run names, e.g. qprl, qrl, qprl-no-lyapunov."""
    label: str
    """Row label in tables."""
    config: str
    """Trainer config path; {maze} is replaced by the dataset's maze, {recipe} by its recipe
    file's stem."""
    model: Mapping[str, Any] = field(default_factory=dict)
    """Extra ``model`` overrides (nested), e.g. {actor: {lyapunov: false}} for an ablation."""
    data: Mapping[str, Any] = field(default_factory=dict)
    """Extra ``data`` overrides, e.g. {actor_goals: future_uniform}; the budget's dataset and
    batch size cannot be overridden here."""
    planner: Mapping[str, Any] | None = None
    """Evaluate with the waypoint planner (``qprl eval --planner``), with these options
    (landmarks, reach, sampling); None evaluates the policy alone."""
    oracle_route: float | None = None
    """Evaluate with waypoints along the oracle's optimal path this far apart (``qprl eval
    --oracle-route``): the upper bound of any planner for the same low-level policy."""
    temperature: float = 0.0
    """Discrete actions: evaluate sampling the actor's distribution at this temperature
    (``qprl eval --temperature``); 0 acts greedily."""
    evaluates: str | None = None
    """Train nothing: evaluate the checkpoints of this other method (same dataset, same seed)
    with this method's evaluation options, so planner and route rows cost no training."""
    controller: str | None = None
    """With ``planner``: the method whose checkpoint (same dataset, same seed) follows the
    planned waypoints (``qprl eval --controller``) instead of the planning model's
    own actor."""
    shield: Mapping[str, Any] | None = None
    """Evaluate behind the constraint shield (SHIELD_KEYS); None evaluates the policy as it
    acts."""
    batch_size: int | None = None
    """This method's own batch size instead of the budget's (sensitivity studies; the
    tables print every method's batch size)."""
    seeds: tuple[int, ...] | None = None
    """The suite's seeds this method runs (None: all of them; a method that evaluates
    another one's checkpoints defaults to that method's seeds)."""
    policy: bool = True
    """False: its checkpoints act as no policy (a standalone constraint-cost critic that
    other methods' ``shield`` names): the suite trains it and evaluates nothing, and no
    table lists it."""
    max_steps: int | None = None
    """With ``policy: false`` only: this critic's own step budget instead of the budget's
    (every policy of a suite trains for the same steps)."""

    def config_for(self, maze: str, recipe: str = "") -> str:
        if _MAZE_PLACEHOLDER in self.config and not maze:
            raise QPRLError(
                f"Method {self.name!r}: its config {self.config!r} names {_MAZE_PLACEHOLDER}, but "
                "the dataset has no maze name (a custom maze_map, or not a maze at all). Give "
                "the dataset entry a 'maze', or write the method's config path out."
            )
        return self.config.replace(_MAZE_PLACEHOLDER, maze).replace(_RECIPE_PLACEHOLDER, recipe)


@dataclass(frozen=True)
class GapPair:
    """A symmetric dataset and its asymmetric twin (same maze, same terrain)."""

    symmetric: str
    asymmetric: str
    label: str


@dataclass(frozen=True)
class TableSpec:
    """One table of the results folder (written as <name>.md)."""

    name: str
    kind: str
    """One of TABLE_KINDS."""
    title: str
    methods: tuple[str, ...]
    datasets: tuple[str, ...] = ()
    """main and ablation tables: the dataset columns."""
    pairs: tuple[GapPair, ...] = ()
    """gap tables: the (symmetric, asymmetric) dataset pairs."""
    reference: str | None = None
    """ablation tables: the full method the variants are compared with; paired tables: the
    method every other one is paired with."""
    note: str = ""
    """Free text printed under the table."""

    def dataset_names(self) -> tuple[str, ...]:
        if self.kind == "gap":
            return tuple(n for p in self.pairs for n in (p.symmetric, p.asymmetric))
        return self.datasets


@dataclass(frozen=True)
class RunSpec:
    """One training + evaluation run: a method on a dataset with a seed."""

    suite: str
    method: MethodSpec
    dataset: DatasetSpec
    seed: int
    budget: Budget
    evaluation: EvaluationOptions
    base: Path | None = None
    """Folder relative config paths resolve against first (the suite's)."""
    source: RunSpec | None = None
    """The run whose checkpoint this one evaluates (its method ``evaluates`` another)."""
    controller: RunSpec | None = None
    """The run whose checkpoint follows the waypoints (its method names a ``controller``)."""
    shield_critic: RunSpec | None = None
    """The run whose checkpoint holds the shield's Q_c (its method names a ``shield``)."""

    @property
    def dependencies(self) -> tuple[RunSpec, ...]:
        """The runs whose checkpoints this one needs before it can start."""
        return tuple(r for r in (self.source, self.controller, self.shield_critic)
                     if r is not None)

    @property
    def name(self) -> str:
        return f"{self.method.name}-{self.dataset.name}-s{self.seed}"

    @property
    def batch_size(self) -> int:
        return self.method.batch_size or self.budget.batch_size

    @property
    def trained(self) -> RunSpec:
        """The run that trains the checkpoint this run evaluates (itself, or its source)."""
        return self.source if self.source is not None else self

    @property
    def config_text(self) -> str:
        return self.trained.method.config_for(self.dataset.maze, self.dataset.recipe.stem)

    def config_path(self) -> Path:
        """The trainer config, resolved; a missing file is a QPRLError naming the method."""
        from qprl_offline.data.recipes import resolve_path

        try:
            return resolve_path(self.config_text, self.base)
        except QPRLError:
            raise QPRLError(
                f"Run {self.name}: trainer config {self.config_text!r} of method "
                f"{self.method.name!r} does not exist (looked beside the suite, in the "
                "repository root and in the current folder). Write it, fix the method's "
                "'config' in the suite, or leave the method out with --only."
            ) from None

    def spec(self) -> dict[str, Any]:
        """Everything that decides the run's numbers; its hash marks a result as current."""
        if self.source is not None:
            return {
                "spec_version": SPEC_VERSION,
                "method": self.method.name,
                "evaluates": self.source.fingerprint,
                **self._evaluation_spec(),
            }
        return {
            "spec_version": SPEC_VERSION,
            "method": self.method.name,
            "config": self.config_text,
            "config_sha256": self._config_hash(),
            "model": to_plain(self.method.model),
            **({"data": to_plain(self.method.data)} if self.method.data else {}),
            "dataset": self.dataset.name,
            "dataset_id": self.dataset.dataset_id,
            "dataset_steps": self.dataset.steps,
            "recipe": self.dataset.recipe_text,
            "seed": self.seed,
            "max_steps": self.budget.max_steps,
            "batch_size": self.batch_size,
            **({"policy": False} if not self.method.policy else {}),
            **self._evaluation_spec(),
        }

    def _config_hash(self) -> str | None:
        """The trainer config's content, hashed (None while the file is missing: the runner
        refuses such runs with its own message)."""
        try:
            return hashlib.sha256(self.config_path().read_bytes()).hexdigest()[:16]
        except (QPRLError, OSError):
            return None

    def _evaluation_spec(self) -> dict[str, Any]:
        return {
            **({"planner": to_plain(self.method.planner)}
               if self.method.planner is not None else {}),
            **({"oracle_route": self.method.oracle_route}
               if self.method.oracle_route is not None else {}),
            **({"temperature": self.method.temperature} if self.method.temperature else {}),
            **({"controller": self.controller.fingerprint} if self.controller is not None
               else {}),
            **({"shield": {**to_plain(self.method.shield),
                           **({"critic": self.shield_critic.fingerprint}
                              if self.shield_critic is not None else {})}}
               if self.method.shield is not None else {}),
            "protocol": self.dataset.protocol_text,
            "episodes_per_task": self.evaluation.episodes_per_task,
            "random_goals": self.evaluation.random_goals,
        }

    @property
    def fingerprint(self) -> str:
        blob = json.dumps(self.spec(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


@dataclass(frozen=True)
class Suite:
    """A parsed suite file."""

    name: str
    """Names the run folder (runs/<name>/) and the default results folder."""
    budget: Budget
    datasets: Mapping[str, DatasetSpec]
    methods: Mapping[str, MethodSpec]
    tables: Mapping[str, TableSpec]
    seeds: tuple[int, ...] = (0,)
    description: str = ""
    dataset_suffix: str = ""
    """Appended to every dataset id (stem-suffix-vN) so a small suite never reuses or
    overwrites full-size datasets of the same recipe."""
    training: TrainingOptions = field(default_factory=TrainingOptions)
    evaluation: EvaluationOptions = field(default_factory=EvaluationOptions)
    path: Path | None = None
    """The file this came from."""

    def pairs(self) -> list[tuple[str, str]]:
        """Every (method, dataset) some table shows, in table order, without repeats."""
        out: list[tuple[str, str]] = []
        for table in self.tables.values():
            for dataset in table.dataset_names():
                for method in table.methods:
                    if (method, dataset) not in out:
                        out.append((method, dataset))
        return out

    def seeds_of(self, method: str) -> tuple[int, ...]:
        """The seeds a method's cells expect."""
        m = self.methods[method]
        if m.seeds is not None:
            return m.seeds
        return self.seeds_of(m.evaluates) if m.evaluates else self.seeds

    def runs(self) -> list[RunSpec]:
        """All runs, seed by seed, so partial results cover every cell early. A method that
        evaluates another one's checkpoints brings that method's run along even where no
        table shows it."""
        base = self.path.parent if self.path is not None else None

        def spec(method: str, dataset: str, seed: int) -> RunSpec:
            m = self.methods[method]
            source = spec(m.evaluates, dataset, seed) if m.evaluates else None
            low = spec(m.controller, dataset, seed) if m.controller else None
            critic = (spec(m.shield["critic"], dataset, seed)
                      if m.shield and "critic" in m.shield else None)
            budget = (dataclasses.replace(self.budget, max_steps=m.max_steps)
                      if m.max_steps is not None else self.budget)
            return RunSpec(self.name, m, self.datasets[dataset], seed, budget,
                           self.evaluation, base, source, low, critic)

        out: list[RunSpec] = []
        for seed in self.seeds:
            for m, d in self.pairs():
                if seed not in self.seeds_of(m):
                    continue
                run = spec(m, d, seed)
                for needed in (*run.dependencies, run):
                    if needed is not None and needed.name not in {r.name for r in out}:
                        out.append(needed)
        return out


# ---------------------------------------------------------------------- parsing


def load_suite(path: str | Path) -> Suite:
    """Read and validate a suite file; every mistake names the file and the key."""
    path = Path(path)
    if not path.is_file():
        shipped = sorted(str(p) for p in _shipped())
        raise QPRLError(
            f"Suite file {str(path)!r} does not exist. Shipped suites: "
            f"{', '.join(shipped) or 'none found'}."
        )
    data = read_yaml(path, "Suite")
    try:
        return parse_suite(data, path=path)
    except QPRLError as err:
        raise QPRLError(f"In suite {str(path)!r}: {err}") from None


def _shipped() -> list[Path]:
    from qprl_offline.data.recipes import REPO_ROOT

    return list((REPO_ROOT / "eval" / "suites").glob("*.yaml"))


@parses_user_document("benchmark suite", "eval/suites/refactor-check.yaml")
def parse_suite(data: Any, path: Path | None = None) -> Suite:
    """Build a Suite from a mapping (a YAML document); ``path`` resolves relative paths."""
    base = path.parent if path is not None else None
    top = _mapping(data, "the suite", SUITE_KEYS, required=("name", "budget", "datasets",
                                                            "methods", "tables"))
    name = _name(top["name"], "name")
    seeds = _seeds(top.get("seeds", [0]))
    suffix = _string(top.get("dataset_suffix", ""), "dataset_suffix", allow_empty=True)
    if suffix and not _NAME.match(suffix):
        raise QPRLError(
            f"dataset_suffix {suffix!r} must be lower-case letters, digits, '-', '_' or '.'."
        )
    b = _mapping(top["budget"], "budget", BUDGET_KEYS, required=BUDGET_KEYS)
    budget = Budget(**{k: _int(b[k], f"budget.{k}", 1) for k in BUDGET_KEYS})
    t = _mapping(top.get("training", {}) or {}, "training", TRAINING_KEYS)
    training = TrainingOptions(**{
        k: _int(v, f"training.{k}", 0 if k == "periodic_eval_every" else 1)
        for k, v in t.items()
    })
    e = _mapping(top.get("evaluation", {}) or {}, "evaluation", EVALUATION_KEYS)
    evaluation = EvaluationOptions(**{
        k: (_bool(v, f"evaluation.{k}") if k in ("figures", "reference")
            else _int(v, f"evaluation.{k}", 0 if k == "random_goals" else 1))
        for k, v in e.items()
    })
    if evaluation.episodes_per_task < 1:
        raise QPRLError("evaluation.episodes_per_task must be at least 1.")
    datasets = _datasets(top["datasets"], budget, suffix, base)
    methods = _methods(top["methods"])
    for method in methods.values():
        outside = sorted(set(method.seeds or ()) - set(seeds))
        if outside:
            raise QPRLError(f"methods.{method.name}.seeds has {outside}, which are not among the "
                            f"suite's seeds {list(seeds)}; a method runs a subset of them.")
    tables = _tables(top["tables"], datasets, methods)
    return Suite(
        name=name, budget=budget, datasets=datasets, methods=methods, tables=tables,
        seeds=seeds, description=_string(top.get("description", ""), "description",
                                          allow_empty=True),
        dataset_suffix=suffix, training=training, evaluation=evaluation, path=path,
    )


def _datasets(value: Any, budget: Budget, suffix: str, base: Path | None
              ) -> dict[str, DatasetSpec]:
    from qprl_offline.data.recipes import load_recipe, resolve_path

    entries = _mapping(value, "datasets", None)
    if not entries:
        raise QPRLError("'datasets' must name at least one dataset.")
    out: dict[str, DatasetSpec] = {}
    for key, raw in entries.items():
        name = _name(key, "a datasets key")
        where = f"datasets.{name}"
        entry = _mapping(raw, where, DATASET_KEYS, required=("recipe", "dataset_id"))
        recipe_text = _string(entry["recipe"], f"{where}.recipe")
        recipe = load_recipe(resolve_path(recipe_text, base))
        dataset_id = validate_dataset_id(_string(entry["dataset_id"], f"{where}.dataset_id"))
        ids = [recipe.dataset_id, *(r.dataset_id for r in recipe.relabel)]
        if dataset_id not in ids:
            raise QPRLError(
                f"{where}.dataset_id {dataset_id!r} is not made by recipe {recipe_text!r}, "
                f"which makes {ids}."
            )
        maze_map = getattr(recipe, "maze_map", None)
        maze = entry.get("maze", maze_map if isinstance(maze_map, str) else "")
        protocol_text = _string(entry.get("protocol", ""), f"{where}.protocol", allow_empty=True)
        protocol = resolve_path(protocol_text, base) if protocol_text else None
        steps = _int(entry.get("steps", budget.dataset_steps), f"{where}.steps", 1)
        out[name] = DatasetSpec(
            name=name, recipe=recipe.source or Path(recipe_text), recipe_text=recipe_text,
            dataset_id=with_suffix(dataset_id, suffix), recipe_id=dataset_id,
            maze=_string(maze, f"{where}.maze", allow_empty=True), protocol=protocol,
            protocol_text=protocol_text,
            steps=steps, label=_string(entry.get("label", name), f"{where}.label"),
        )
    return out


def _methods(value: Any) -> dict[str, MethodSpec]:
    entries = _mapping(value, "methods", None)
    if not entries:
        raise QPRLError("'methods' must name at least one method.")
    out: dict[str, MethodSpec] = {}
    for key, raw in entries.items():
        name = _name(key, "a methods key")
        where = f"methods.{name}"
        entry = _mapping(raw, where, METHOD_KEYS)
        model = entry.get("model", {}) or {}
        if not isinstance(model, Mapping):
            raise QPRLError(f"{where}.model must be a mapping of model config overrides.")
        data = entry.get("data", {}) or {}
        if not isinstance(data, Mapping):
            raise QPRLError(f"{where}.data must be a mapping of data module overrides.")
        fixed = sorted(set(data) & {"dataset_id", "batch_size"})
        if fixed:
            raise QPRLError(f"{where}.data sets {fixed}, which the suite's datasets and budget "
                            "fix for every method; drop them (a sensitivity study gives the "
                            "method its own 'batch_size' key instead).")
        planner = entry.get("planner")
        if planner is not None:
            planner = _mapping(planner, f"{where}.planner", PLANNER_KEYS)
            for key in PLANNER_SWITCHES:
                if not isinstance(planner.get(key, False), bool):
                    raise QPRLError(f"{where}.planner.{key} must be true or false (qprl eval "
                                    f"--{key.replace('_', '-')}), got {planner[key]!r}.")
        route = entry.get("oracle_route")
        if route is not None and (isinstance(route, bool) or not isinstance(route, (int, float))
                                  or not route > 0):
            raise QPRLError(f"{where}.oracle_route must be a positive waypoint spacing "
                            f"(e.g. 1.5), got {route!r}.")
        if planner is not None and route is not None:
            raise QPRLError(f"{where} sets both 'planner' and 'oracle_route'; a run follows "
                            "one route. Make them two methods.")
        temperature = entry.get("temperature", 0.0)
        if (isinstance(temperature, bool) or not isinstance(temperature, (int, float))
                or not temperature >= 0 or temperature == float("inf")):
            raise QPRLError(f"{where}.temperature must be a number >= 0 (0: greedy), got "
                            f"{temperature!r}.")
        batch = entry.get("batch_size")
        shield = _shield(entry.get("shield"), f"{where}.shield")
        policy = entry.get("policy", True)
        if not isinstance(policy, bool):
            raise QPRLError(f"{where}.policy must be true or false (false: a critic that "
                            f"only other methods' shields use), got {policy!r}.")
        acting = sorted(set(entry) & (set(EVAL_ONLY_KEYS) - {"label", "seeds"}))
        if not policy and acting:
            raise QPRLError(f"{where} has policy: false, so nothing evaluates it, but it sets "
                            f"{acting}; drop them, or give them to a method that acts.")
        steps = entry.get("max_steps")
        if steps is not None and policy:
            raise QPRLError(f"{where}.max_steps: only a method with policy: false (a critic) "
                            "has its own step budget; every policy trains for the suite's "
                            "budget.max_steps.")
        out[name] = MethodSpec(
            name=name, label=_string(entry.get("label", name), f"{where}.label"),
            config=_string(entry.get("config", ""), f"{where}.config", allow_empty=True),
            model=dict(model), data=dict(data), planner=planner,
            oracle_route=float(route) if route is not None else None,
            temperature=float(temperature),
            evaluates=(_name(entry["evaluates"], f"{where}.evaluates")
                       if entry.get("evaluates") is not None else None),
            controller=(_name(entry["controller"], f"{where}.controller")
                        if entry.get("controller") is not None else None),
            shield=shield,
            batch_size=_int(batch, f"{where}.batch_size", 1) if batch is not None else None,
            seeds=_seeds(entry["seeds"]) if entry.get("seeds") is not None else None,
            policy=policy,
            max_steps=_int(steps, f"{where}.max_steps", 1) if steps is not None else None,
        )
        if out[name].evaluates is not None:
            extra = sorted(set(entry) - set(EVAL_ONLY_KEYS))
            if extra:
                raise QPRLError(f"{where} evaluates another method's checkpoints, so it trains "
                                f"nothing; {extra} belong to the method it evaluates. Drop "
                                f"them, or make {name!r} a method that trains.")
        elif not out[name].config:
            raise QPRLError(f"{where} needs a 'config' (its trainer config), or 'evaluates' "
                            "naming the method whose checkpoints it evaluates.")
    for name, method in out.items():
        low = method.controller
        if low is not None:
            if method.planner is None:
                raise QPRLError(f"methods.{name}.controller follows planned waypoints, but "
                                f"{name!r} has no 'planner' to give it any; add one.")
            if low not in out or out[low].evaluates is not None or not out[low].policy:
                raise QPRLError(f"methods.{name}.controller names {low!r}, which is not a "
                                f"method of this suite that trains a policy "
                                f"({', '.join(out)}).")
        critic = method.shield.get("critic") if method.shield else None
        if critic is not None and (critic not in out or out[critic].evaluates is not None):
            raise QPRLError(f"methods.{name}.shield.critic names {critic!r}, which is not a "
                            f"method of this suite that trains ({', '.join(out)}); name one "
                            "whose checkpoints hold a constraint-cost critic (a "
                            "ConstraintCritic config with policy: false, or QPRL with "
                            "actor.lyapunov_signal: constraint_critic).")
        source = method.evaluates
        if source is None:
            continue
        if source not in out:
            raise QPRLError(f"methods.{name}.evaluates names {source!r}, which is not a method "
                            f"of this suite ({', '.join(out)}).")
        if out[source].evaluates is not None:
            raise QPRLError(f"methods.{name}.evaluates names {source!r}, which itself trains "
                            f"nothing; name the method that trains ({out[source].evaluates!r}).")
        if not out[source].policy:
            raise QPRLError(f"methods.{name}.evaluates names {source!r}, whose checkpoints "
                            "act as no policy (policy: false); name a method that trains one.")
    return out


def _shield(value: Any, where: str) -> dict[str, Any] | None:
    if value is None:
        return None
    entry = _mapping(value, where, SHIELD_KEYS)
    if "critic" not in entry and "lookahead" not in entry:
        raise QPRLError(f"{where} needs a 'critic' (the method whose Q_c scores each action), "
                        "a 'lookahead' (braking steps through a model of the logged dynamics), "
                        "or both.")
    out: dict[str, Any] = {}
    if "critic" in entry:
        out["critic"] = _name(entry["critic"], f"{where}.critic")
    if "lookahead" in entry:
        out["lookahead"] = _int(entry["lookahead"], f"{where}.lookahead", 1)
    delta = entry.get("delta", ShieldConfig.delta)  # what `qprl eval --shield-delta` defaults to
    if isinstance(delta, bool) or not isinstance(delta, (int, float)) or not 0 <= delta <= 1:
        raise QPRLError(f"{where}.delta must be a number in [0, 1] (the largest discounted "
                        f"entry chance an executed action may have), got {delta!r}.")
    out["delta"] = float(delta)
    if entry.get("candidates") is not None:
        out["candidates"] = _int(entry["candidates"], f"{where}.candidates", 1)
    return out


def _tables(value: Any, datasets: Mapping[str, DatasetSpec],
            methods: Mapping[str, MethodSpec]) -> dict[str, TableSpec]:
    entries = _mapping(value, "tables", None)
    if not entries:
        raise QPRLError("'tables' must define at least one table.")
    out: dict[str, TableSpec] = {}
    for key, raw in entries.items():
        name = _name(key, "a tables key")
        where = f"tables.{name}"
        entry = _mapping(raw, where, TABLE_KEYS, required=("kind", "methods"))
        kind = _string(entry["kind"], f"{where}.kind")
        if kind not in TABLE_KINDS:
            raise QPRLError(f"{where}.kind {kind!r} is not one of {list(TABLE_KINDS)}.")
        table_methods = _names_in(entry["methods"], f"{where}.methods", methods, "methods")
        silent = [m for m in table_methods if not methods[m].policy]
        if silent:
            raise QPRLError(f"{where} lists {silent}, which have policy: false and so no "
                            "evaluation to show; leave them out (the rows they shield show "
                            "them).")
        if kind == "planner":
            plain = [m for m in table_methods if methods[m].planner is None]
            if plain:
                raise QPRLError(f"{where} is a planner table, but {plain} plan nothing; list "
                                "only methods with a 'planner'.")
        table_datasets: tuple[str, ...] = ()
        pairs: tuple[GapPair, ...] = ()
        reference = None
        if kind == "gap":
            if "datasets" in entry or "reference" in entry:
                raise QPRLError(f"{where}: a gap table takes 'pairs', not 'datasets'/'reference'.")
            pairs = _pairs(entry.get("pairs"), f"{where}.pairs", datasets)
        else:
            if "pairs" in entry:
                raise QPRLError(f"{where}: only gap tables take 'pairs'.")
            table_datasets = _names_in(entry.get("datasets"), f"{where}.datasets", datasets,
                                       "datasets")
            if kind in ("ablation", "paired", "safety"):
                if "reference" not in entry:
                    raise QPRLError(f"{where}: an {kind} table needs 'reference' (the method "
                                    "the others are compared with).")
                reference = _string(entry["reference"], f"{where}.reference")
                if reference not in table_methods:
                    raise QPRLError(f"{where}.reference {reference!r} must be one of its "
                                    f"methods {list(table_methods)}.")
            elif "reference" in entry:
                raise QPRLError(f"{where}: only ablation, paired and safety tables take "
                                "'reference'.")
        out[name] = TableSpec(
            name=name, kind=kind, title=_string(entry.get("title", name), f"{where}.title"),
            methods=table_methods, datasets=table_datasets, pairs=pairs, reference=reference,
            note=_string(entry.get("note", ""), f"{where}.note", allow_empty=True),
        )
    return out


def _pairs(value: Any, where: str, datasets: Mapping[str, DatasetSpec]) -> tuple[GapPair, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or not value:
        raise QPRLError(f"{where} must be a list of {{symmetric: NAME, asymmetric: NAME}}.")
    out = []
    for i, raw in enumerate(value):
        entry = _mapping(raw, f"{where}[{i}]", PAIR_KEYS, required=("symmetric", "asymmetric"))
        sym, asym = (_string(entry[k], f"{where}[{i}].{k}") for k in ("symmetric", "asymmetric"))
        for n in (sym, asym):
            if n not in datasets:
                raise QPRLError(f"{where}[{i}] names dataset {n!r}, which 'datasets' does not "
                                f"define (it has {list(datasets)}).")
        label = _string(entry.get("label", datasets[asym].label), f"{where}[{i}].label")
        out.append(GapPair(sym, asym, label))
    return tuple(out)


# ---------------------------------------------------------------------- helpers


def with_suffix(dataset_id: str, suffix: str) -> str:
    """``qprl/pointmaze-umaze-asym-v0`` + ``smoke`` -> ``qprl/pointmaze-umaze-asym-smoke-v0``."""
    if not suffix:
        return dataset_id
    stem, sep, version = dataset_id.rpartition("-v")
    if not sep or not version.isdigit():
        return validate_dataset_id(f"{dataset_id}-{suffix}")
    return validate_dataset_id(f"{stem}-{suffix}-v{version}")


def suite_recipe(dataset: DatasetSpec, suffix: str) -> Any:
    """The dataset's recipe with the suite's size and (suffixed) ids, ready to build."""
    from qprl_offline.data.recipes import load_recipe

    recipe = load_recipe(dataset.recipe)
    relabel = tuple(dataclasses.replace(r, dataset_id=with_suffix(r.dataset_id, suffix))
                    for r in recipe.relabel)
    return dataclasses.replace(recipe, dataset_id=with_suffix(recipe.dataset_id, suffix),
                               relabel=relabel, total_steps=dataset.steps)


BUILD_KEYS = ("seed", "num_workers")
"""What a collection's data depends on besides the recipe's size: a dataset built with
other values is another sample of the same recipe."""


def dataset_build(dataset_id: str) -> dict[str, Any] | None:
    """How an existing dataset was collected (its recorded recipe's seed, workers and size),
    or None where it is absent or records no recipe (imported or foreign data)."""
    from qprl_offline.data.storage import read_qprl_metadata
    from qprl_offline.paths import dataset_dir

    if not dataset_dir(dataset_id).exists():
        return None
    recipe = read_qprl_metadata(dataset_id).get("recipe")
    if not isinstance(recipe, Mapping):
        return None
    return {key: recipe.get(key) for key in (*BUILD_KEYS, "total_steps")}


def build_differences(build: Mapping[str, Any] | None, recipe: Any) -> list[str]:
    """How an existing dataset's recorded build (``{"seed", "num_workers", ...}``) differs
    from what ``recipe`` would build, as "num_workers 1 (the recipe: 2)"; empty when it does
    not, or when the dataset records no build (a foreign or imported dataset)."""
    if not build:
        return []
    return [f"{key} {build.get(key)} (the recipe: {getattr(recipe, key)})"
            for key in BUILD_KEYS if build.get(key) != getattr(recipe, key)]


def _mapping(value: Any, where: str, allowed: Sequence[str] | None,
             required: Sequence[str] = ()) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise QPRLError(f"{where} must be a mapping of keys, got {type(value).__name__}.")
    if allowed is not None:
        unknown = [str(k) for k in value if k not in allowed]
        if unknown:
            raise QPRLError(
                f"unknown key {unknown[0]!r} in {where}. Allowed keys there: "
                f"{', '.join(allowed)}. Fix the spelling or remove it."
            )
    for key in required:
        if key not in value:
            raise QPRLError(f"{where} needs the key {key!r}.")
    return {str(k): v for k, v in value.items()}


def _names_in(value: Any, where: str, known: Mapping[str, Any], what: str) -> tuple[str, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or not value:
        raise QPRLError(f"{where} must be a non-empty list of names from '{what}'.")
    names = tuple(_string(v, where) for v in value)
    for n in names:
        if n not in known:
            raise QPRLError(f"{where} names {n!r}, which '{what}' does not define "
                            f"(it has {list(known)}).")
    if len(set(names)) != len(names):
        raise QPRLError(f"{where} lists a name twice: {list(names)}.")
    return names


def _name(value: Any, where: str) -> str:
    text = _string(value, where)
    if not _NAME.match(text):
        raise QPRLError(
            f"{where} {text!r} must be lower-case letters, digits, '_' or '.', joined by single "
            "'-' (it names run folders)."
        )
    return text


def _string(value: Any, where: str, allow_empty: bool = False) -> str:
    if not isinstance(value, str) or (not allow_empty and not value.strip()):
        raise QPRLError(f"{where} must be a{'' if allow_empty else ' non-empty'} string, got "
                        f"{value!r}.")
    return value


def _int(value: Any, where: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise QPRLError(f"{where} must be an integer, got {value!r}.")
    if value < minimum:
        raise QPRLError(f"{where} must be at least {minimum}, got {value}.")
    return value


def _bool(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise QPRLError(f"{where} must be true or false, got {value!r}.")
    return value


def _seeds(value: Any) -> tuple[int, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or not value:
        raise QPRLError(f"seeds must be a non-empty list of integers, got {value!r}.")
    seeds = tuple(_int(v, "seeds", 0) for v in value)
    if len(set(seeds)) != len(seeds):
        raise QPRLError(f"seeds lists a seed twice: {list(seeds)}.")
    return seeds


__all__ = [
    "Budget",
    "DatasetSpec",
    "EvaluationOptions",
    "GapPair",
    "MethodSpec",
    "RunSpec",
    "Suite",
    "TABLE_KINDS",
    "TableSpec",
    "TrainingOptions",
    "load_suite",
    "parse_suite",
    "suite_recipe",
    "with_suffix",
]
