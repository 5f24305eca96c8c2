"""Dataset recipes: the YAML files in ``datasets/`` that say how a dataset is built.

A recipe names the dataset, the env (and maze), the scripted expert's controller,
the size, the seed and the number of worker processes, and optionally a list of
cost models to relabel the result with in the same command. Keys are strict: an
unknown key is an error that names it, the allowed keys, and the line.

Each env family has its own recipe class with the shared keys of
:class:`RecipeBase` plus its own: :class:`PointMazeRecipe` (``maze_map``, the D4RL
waypoint expert) and :class:`FetchPushRecipe` (the scripted pushing expert). An
optional ``family:`` key picks the class; without it an ``env_id`` starting with
``Fetch`` means fetchpush and anything else pointmaze. So maze keys are unknown keys
in a Fetch recipe, and Fetch controller keys are unknown keys in a maze recipe.

Relative paths in a recipe (the ``cost`` of a ``relabel`` entry) are resolved
against the folder of the recipe file first, then against the repository root
(the folder that holds ``qprl_offline/`` and ``datasets/`` in a source checkout),
then against the current directory. The shipped recipes write paths relative to
their own file (``costs/umaze-asym.yaml``), so they work from anywhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import yaml

from qprl_offline.data.fetchpush_expert import FetchPushExpertConfig
from qprl_offline.data.pointmaze_expert import ExpertConfig
from qprl_offline.errors import QPRLError
from qprl_offline.maze import STANDARD_ENV_IDS, MazeGeometry
from qprl_offline.paths import validate_dataset_id

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The source checkout's root (meaningful for editable installs and the test suite)."""

EVAL_HORIZONS: dict[str, int] = {"umaze": 300, "medium": 600, "large": 800}
"""Eval env episode lengths of Minari's D4RL PointMaze datasets, per standard map."""
DEFAULT_EVAL_HORIZON = 800
"""Eval episode length for custom maps."""


@dataclass(frozen=True)
class RelabelEntry:
    """One relabelled dataset to make from the built one (``relabel:`` list item)."""

    cost: Path
    """Cost config YAML (resolved to an existing file)."""
    dataset_id: str
    """Output dataset id, e.g. qprl/pointmaze-umaze-asym-v0."""


@dataclass(frozen=True)
class RecipeBase:
    """The keys every recipe family shares; a family adds its env's keys and its expert's
    ``controller`` block (an instance of ``controller_type``)."""

    family: ClassVar[str]
    """Family name (the optional ``family:`` key); it picks the collector and the expert."""
    controller_type: ClassVar[type]
    """The family's expert config class (the ``controller`` block)."""

    dataset_id: str
    """Output dataset id, e.g. qprl/pointmaze-umaze-v0."""
    env_id: str = ""
    """gymnasium-robotics env id the data is collected in."""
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

    def to_dict(self) -> dict[str, Any]:
        """JSON form for dataset metadata (paths as strings, the source file included)."""
        out: dict[str, Any] = {"family": self.family}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "controller":
                value = dataclasses.asdict(value)
            elif f.name == "relabel":
                value = [{"cost": str(e.cost), "dataset_id": e.dataset_id} for e in value]
            elif f.name == "maze_map" and not isinstance(value, str):
                value = [list(r) for r in value]
            elif isinstance(value, Path):
                value = str(value)
            out[f.name] = value
        return out


@dataclass(frozen=True)
class PointMazeRecipe(RecipeBase):
    """How to build one PointMaze dataset with the scripted D4RL Maze2D expert."""

    family: ClassVar[str] = "pointmaze"
    controller_type: ClassVar[type] = ExpertConfig

    maze_map: str | tuple[tuple[int, ...], ...] = "umaze"
    """Standard map name (umaze, medium, large) or rows of 0 (free) / 1 (wall)."""
    env_id: str = ""
    """gymnasium-robotics PointMaze id; empty = the standard id for the map (UMaze for custom)."""
    total_steps: int = 1_000_000
    """Environment steps in total (D4RL Maze2D size); ``--steps`` overrides."""
    max_episode_steps: int = 1000
    """Cap on one goal segment: an episode is truncated there if the goal is not reached."""
    eval_max_episode_steps: int = 0
    """Eval env horizon stored in the dataset; 0 = Minari's D4RL value (300/600/800)."""
    controller: ExpertConfig = field(default_factory=ExpertConfig)
    """PD gains, action noise and waypoint tolerance of the expert."""

    @property
    def geometry(self) -> MazeGeometry:
        return MazeGeometry.from_map(
            self.maze_map if isinstance(self.maze_map, str) else [list(r) for r in self.maze_map]
        )

    @property
    def resolved_env_id(self) -> str:
        if self.env_id:
            return self.env_id
        if isinstance(self.maze_map, str):
            return STANDARD_ENV_IDS[self.maze_map]
        return STANDARD_ENV_IDS["umaze"]

    @property
    def eval_horizon(self) -> int:
        if self.eval_max_episode_steps:
            return self.eval_max_episode_steps
        if isinstance(self.maze_map, str):
            return EVAL_HORIZONS.get(self.maze_map, DEFAULT_EVAL_HORIZON)
        return DEFAULT_EVAL_HORIZON


@dataclass(frozen=True)
class FetchPushRecipe(RecipeBase):
    """How to build one FetchPush dataset with the scripted pushing expert."""

    family: ClassVar[str] = "fetchpush"
    controller_type: ClassVar[type] = FetchPushExpertConfig

    env_id: str = "FetchPush-v4"
    """gymnasium-robotics FetchPush id (FetchPush-v4, or FetchPushDense-v4 for dense rewards)."""
    total_steps: int = 500_000
    """Environment steps in total; ``--steps`` overrides."""
    max_episode_steps: int = 50
    """Length of every episode (one env reset each, truncated at the end; the env id's
    default is 50). Only the last episode of a worker's share may be shorter."""
    eval_max_episode_steps: int = 0
    """Eval env horizon stored in the dataset; 0 = max_episode_steps."""
    controller: FetchPushExpertConfig = field(default_factory=FetchPushExpertConfig)
    """Gains, line-up geometry, action noise and random-episode share of the expert."""


Recipe = PointMazeRecipe | FetchPushRecipe
"""A parsed recipe of any family."""

RECIPE_FAMILIES: dict[str, type[PointMazeRecipe] | type[FetchPushRecipe]] = {
    PointMazeRecipe.family: PointMazeRecipe,
    FetchPushRecipe.family: FetchPushRecipe,
}
"""Recipe classes by family name. Without a ``family:`` key, an env_id starting with 'Fetch'
means fetchpush and anything else pointmaze (the recipes written before Fetch existed)."""

_RELABEL_KEYS = ("cost", "dataset_id")
_INTEGER_KEYS = (("total_steps", 1), ("max_episode_steps", 1), ("eval_max_episode_steps", 0),
                 ("num_workers", 1), ("seed", 0))


def load_recipe(path: str | Path) -> Recipe:
    """Parse and validate a recipe file; every mistake names the file (and line)."""
    path = Path(path)
    if not path.is_file():
        raise QPRLError(
            f"Recipe {str(path)!r} does not exist. Shipped recipes: "
            f"{', '.join(str(p) for p in shipped_recipes()) or 'none found'}."
        )
    text = path.read_text()
    try:
        data = yaml.safe_load(text)
        lines = _key_lines(yaml.compose(text))
    except yaml.YAMLError as err:
        raise QPRLError(f"Recipe {str(path)!r} is not valid YAML: {err}") from None
    try:
        return parse_recipe(data, base=path.parent, lines=lines, source=path)
    except QPRLError as err:
        raise QPRLError(f"In recipe {str(path)!r}: {err}") from None


def parse_recipe(
    data: Any,
    base: Path | None = None,
    lines: Mapping[tuple[str, ...], int] | None = None,
    source: Path | None = None,
) -> Recipe:
    """Build a recipe from a mapping (a YAML document); ``base`` resolves relative paths.

    The family (and so the allowed keys) comes from ``family:`` or else from ``env_id``.
    """
    lines = lines or {}
    if not isinstance(data, Mapping):
        raise QPRLError(f"a recipe must be a mapping of keys, got {type(data).__name__}.")
    cls, chosen_by = _recipe_class(data)
    try:
        _strict(data, cls.keys(), (), lines, "recipe")
    except QPRLError as err:
        raise QPRLError(f"{err} (This is a {cls.family} recipe, {chosen_by}.)") from None
    if "dataset_id" not in data:
        raise QPRLError("the key 'dataset_id' is required (e.g. qprl/pointmaze-umaze-v0).")
    kwargs: dict[str, Any] = {"dataset_id": validate_dataset_id(_string(data, "dataset_id"))}
    if "maze_map" in data:
        raw = data["maze_map"]
        geometry = MazeGeometry.from_map(raw)  # validates names and lists alike
        kwargs["maze_map"] = geometry.name if isinstance(raw, str) else tuple(
            tuple(r) for r in geometry.to_list()
        )
    if "env_id" in data:
        kwargs["env_id"] = _string(data, "env_id")
    for key, minimum in _INTEGER_KEYS:
        if key in data:
            kwargs[key] = _integer(data, key, minimum)
    if "description" in data:
        kwargs["description"] = _string(data, "description", allow_empty=True)
    if "controller" in data:
        kwargs["controller"] = _controller(cls.controller_type, data["controller"], lines)
    if "relabel" in data:
        kwargs["relabel"] = _relabel_entries(data["relabel"], base, lines)
    ids = [kwargs["dataset_id"], *(e.dataset_id for e in kwargs.get("relabel", ()))]
    if len(set(ids)) != len(ids):
        raise QPRLError(f"dataset ids must all differ (raw and relabelled), got {ids}.")
    return cls(**kwargs, source=source)


def _recipe_class(data: Mapping[str, Any]) -> tuple[type[Recipe], str]:
    """The recipe class for a document, and a phrase saying how it was chosen."""
    if "family" in data:
        family = data["family"]
        if family not in RECIPE_FAMILIES:
            raise QPRLError(
                f"'family' must be one of {', '.join(RECIPE_FAMILIES)}, got {family!r}."
            )
        return RECIPE_FAMILIES[family], "as its 'family' key says"
    env_id = data.get("env_id")
    if isinstance(env_id, str) and env_id.startswith("Fetch"):
        return FetchPushRecipe, f"chosen by env_id {env_id!r}"
    return PointMazeRecipe, "the default without a Fetch env_id or a 'family' key"


def _controller(config_type: type, value: Any, lines: Mapping[tuple[str, ...], int]) -> Any:
    allowed = tuple(f.name for f in dataclasses.fields(config_type))
    if not isinstance(value, Mapping):
        raise QPRLError(f"'controller' must be a mapping of {list(allowed)}.")
    _strict(value, allowed, ("controller",), lines, "controller")
    return config_type(**{k: _number(value, k) for k in value})


def _relabel_entries(
    value: Any, base: Path | None, lines: Mapping[tuple[str, ...], int]
) -> tuple[RelabelEntry, ...]:
    if value is None:
        return ()
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise QPRLError("'relabel' must be a list of {cost: COST.yaml, dataset_id: ID} entries.")
    out = []
    for i, entry in enumerate(value):
        where = f"relabel entry {i}"
        if not isinstance(entry, Mapping):
            raise QPRLError(f"{where} must be a mapping with keys {list(_RELABEL_KEYS)}.")
        _strict(entry, _RELABEL_KEYS, ("relabel", str(i)), lines, where)
        for key in _RELABEL_KEYS:
            if key not in entry:
                raise QPRLError(f"{where} needs the key {key!r}.")
        out.append(
            RelabelEntry(
                cost=resolve_path(_string(entry, "cost"), base),
                dataset_id=validate_dataset_id(_string(entry, "dataset_id")),
            )
        )
    return tuple(out)


def resolve_path(value: str | Path, base: Path | None) -> Path:
    """Resolve a recipe path: the recipe's folder, then the repo root, then the cwd."""
    path = Path(value).expanduser()
    if path.is_absolute():
        candidates = [path]
    else:
        candidates = [b / path for b in (base, REPO_ROOT, Path.cwd()) if b is not None]
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    tried = ", ".join(str(c) for c in candidates)
    raise QPRLError(
        f"file {str(value)!r} not found (tried {tried}). Paths in a recipe are relative to "
        "the recipe file's folder, then the repository root, then the current directory."
    )


def _strict(
    data: Mapping[str, Any],
    allowed: Sequence[str],
    prefix: tuple[str, ...],
    lines: Mapping[tuple[str, ...], int],
    where: str,
) -> None:
    for key in data:
        if key not in allowed:
            line = lines.get((*prefix, str(key)))
            at = f" (line {line})" if line else ""
            raise QPRLError(
                f"unknown key {key!r} in the {where}{at}. Allowed keys: {', '.join(allowed)}."
            )


def _key_lines(node: yaml.Node | None, prefix: tuple[str, ...] = ()) -> dict[tuple[str, ...], int]:
    """1-based line of every mapping key, by key path (list items by index)."""
    out: dict[tuple[str, ...], int] = {}
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = (*prefix, str(key_node.value))
            out[key] = key_node.start_mark.line + 1
            out.update(_key_lines(value_node, key))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out.update(_key_lines(item, (*prefix, str(i))))
    return out


def _string(data: Mapping[str, Any], key: str, allow_empty: bool = False) -> str:
    value = data[key]
    if not isinstance(value, str) or (not value and not allow_empty):
        raise QPRLError(f"{key!r} must be a non-empty string, got {value!r}.")
    return value


def _integer(data: Mapping[str, Any], key: str, minimum: int) -> int:
    value = data[key]
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise QPRLError(f"{key!r} must be an integer >= {minimum}, got {value!r}.")
    return value


def _number(data: Mapping[str, Any], key: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise QPRLError(f"controller {key!r} must be a number, got {value!r}.")
    return float(value)


# ----- finding recipes (for error hints) -----------------------------------------------------


def shipped_recipes() -> list[Path]:
    """Recipe files in the repository's and the current directory's ``datasets/``."""
    seen: dict[Path, None] = {}
    for folder in (REPO_ROOT / "datasets", Path.cwd() / "datasets"):
        if folder.is_dir():
            for p in sorted(folder.glob("*.yaml")):
                seen.setdefault(p.resolve(), None)
    return list(seen)


def build_hint(dataset_id: str) -> str:
    """Which command makes ``dataset_id``: a shipped recipe that builds or relabels to it."""
    for path in shipped_recipes():
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError):
            continue
        if not isinstance(data, Mapping):
            continue
        relabelled = [e.get("dataset_id") for e in data.get("relabel") or []
                      if isinstance(e, Mapping)]
        if data.get("dataset_id") == dataset_id or dataset_id in relabelled:
            shown = _display(path)
            return f"Build it with `qprl dataset build {shown}`."
    return (
        "Build it with `qprl dataset build RECIPE.yaml` (a recipe whose dataset_id is "
        f"{dataset_id!r}), import a D4RL file with `qprl dataset import-d4rl FILE --out "
        f"{dataset_id}`, or relabel one with `qprl dataset relabel SRC --cost COST.yaml --out "
        f"{dataset_id}`."
    )


def _display(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
