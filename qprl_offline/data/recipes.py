"""Dataset recipes: the YAML files in ``datasets/`` that say how a dataset is built.

A recipe names the dataset, the env (and maze), the scripted expert's controller,
the size, the seed and the number of worker processes, and optionally a list of
cost models to relabel the result with in the same command. Keys are strict: an
unknown key is an error that names it, the allowed keys, and the line.

Each env family has its own recipe class (``Family.recipe_type``) with the shared keys
of :class:`~qprl_offline.families.base.RecipeBase` plus its own. An optional
``family:`` key picks the family; without it the family whose env ids the ``env_id``
belongs to, else the registry's default (PointMaze). So one family's keys are unknown
keys in another family's recipe.

Relative paths in a recipe (the ``cost`` of a ``relabel`` entry) are resolved
against the folder of the recipe file first, then against the repository root
(the folder that holds ``qprl_offline/`` and ``datasets/`` in a source checkout),
then against the current directory. The shipped recipes write paths relative to
their own file (``costs/umaze-asym.yaml``), so they work from anywhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from qprl_offline.errors import QPRLError, parses_user_document
from qprl_offline.families.base import RecipeBase, RelabelEntry
from qprl_offline.families.registry import family_of_document
from qprl_offline.paths import validate_dataset_id
from qprl_offline.yaml_files import loads, read_text

REPO_ROOT = Path(__file__).resolve().parents[2]
"""The source checkout's root (meaningful for editable installs and the test suite)."""

_RELABEL_KEYS = ("cost", "dataset_id")
_INTEGER_KEYS = (("total_steps", 1), ("max_episode_steps", 1), ("eval_max_episode_steps", 0),
                 ("num_workers", 1), ("seed", 0))


def load_recipe(path: str | Path) -> RecipeBase:
    """Parse and validate a recipe file; every mistake names the file (and line)."""
    path = Path(path)
    if not path.is_file():
        raise QPRLError(
            f"Recipe {str(path)!r} does not exist. Shipped recipes: "
            f"{', '.join(str(p) for p in shipped_recipes()) or 'none found'}."
        )
    text = read_text(path, "Recipe")
    data = loads(text, path, "Recipe")
    lines = _key_lines(yaml.compose(text))
    try:
        return parse_recipe(data, base=path.parent, lines=lines, source=path)
    except QPRLError as err:
        raise QPRLError(f"In recipe {str(path)!r}: {err}") from None


@parses_user_document("recipe", "datasets/pointmaze-umaze.yaml")
def parse_recipe(
    data: Any,
    base: Path | None = None,
    lines: Mapping[tuple[str, ...], int] | None = None,
    source: Path | None = None,
) -> RecipeBase:
    """Build a recipe from a mapping (a YAML document); ``base`` resolves relative paths.

    The family (and so the allowed keys) comes from ``family:`` or else from ``env_id``.
    """
    lines = lines or {}
    if not isinstance(data, Mapping):
        raise QPRLError(f"a recipe must be a mapping of keys, got {type(data).__name__}.")
    family, chosen_by = family_of_document(data)
    cls = family.recipe_type
    try:
        _strict(data, cls.keys(), (), lines, "recipe")
    except QPRLError as err:
        raise QPRLError(f"{err} (This is a {cls.family} recipe, {chosen_by}.)") from None
    if "dataset_id" not in data:
        raise QPRLError("the key 'dataset_id' is required (e.g. qprl/pointmaze-umaze-v0).")
    kwargs: dict[str, Any] = {"dataset_id": validate_dataset_id(_string(data, "dataset_id"))}
    kwargs.update(cls.parse_keys(data))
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


def _controller(config_type: type, value: Any, lines: Mapping[tuple[str, ...], int]) -> Any:
    allowed = tuple(f.name for f in dataclasses.fields(config_type))
    if not isinstance(value, Mapping):
        raise QPRLError(f"'controller' must be a mapping of {list(allowed)}.")
    _strict(value, allowed, ("controller",), lines, "controller")
    whole = {f.name for f in dataclasses.fields(config_type) if f.type in ("int", int)}
    return config_type(**{k: _number(value, k, whole=k in whole) for k in value})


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


def _number(data: Mapping[str, Any], key: str, whole: bool = False) -> float | int:
    """A controller setting: a float, or an int where the field counts something."""
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise QPRLError(f"controller {key!r} must be a number, got {value!r}.")
    if whole:
        if float(value) != int(value):
            raise QPRLError(f"controller {key!r} counts steps: give a whole number, got "
                            f"{value!r}.")
        return int(value)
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
