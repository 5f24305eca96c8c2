"""Name -> env family: the one place that maps a recipe, a cost config, an env id or a
protocol to the family that handles it.

The shipped families (PointMaze, FetchPush) load on first use. A user's family plugs in
either by calling :func:`register_family` before using the library, or, for an installed
package, through an entry point in the group ``qprl_offline.families`` that names a
:class:`~qprl_offline.families.base.Family` instance::

    [project.entry-points."qprl_offline.families"]
    gridworld = "my_package.gridworld:FAMILY"
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from qprl_offline.costs import CostModel, load_cost_config
from qprl_offline.errors import QPRLError, parses_user_document
from qprl_offline.families.base import Family

SHIPPED = ("qprl_offline.families.pointmaze", "qprl_offline.families.fetchpush",
           "qprl_offline.families.lunarlander", "qprl_offline.families.gridworld",
           "qprl_offline.families.mountaincar")
"""Modules of the shipped families; each defines ``FAMILY``."""
ENTRY_POINT_GROUP = "qprl_offline.families"
DEFAULT_FAMILY = "pointmaze"
"""The family of recipes and protocols written without a ``family:`` key or an env id that
names another family (every file written before families were plug-ins is a PointMaze one)."""

_families: dict[str, Family] = {}
_loaded = False


def register_family(family: Family, *, replace: bool = False) -> Family:
    """Make ``family`` known by its name; a second family of the same name is refused
    unless ``replace``."""
    if not isinstance(family, Family):
        raise QPRLError(f"register_family needs a Family instance, got {family!r}.")
    _load_shipped()
    name = family.name
    if name in _families and _families[name] is not family and not replace:
        raise QPRLError(f"An env family named {name!r} is already registered; pick another "
                        "name or pass replace=True.")
    for kind in family.cost_model_types:
        owner = next((f for f in _families.values()
                      if kind in f.cost_model_types and f.name != name), None)
        if owner is not None:
            raise QPRLError(f"Cost model type {kind!r} of family {name!r} is already the "
                            f"{owner.name!r} family's; give it another type name.")
    _families[name] = family
    return family


def unregister_family(name: str) -> None:
    """Forget a registered family (tests register toy families and remove them after)."""
    _families.pop(name, None)


def _load_shipped() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in SHIPPED:
        family = importlib.import_module(module).FAMILY
        _families.setdefault(family.name, family)
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            family = entry.load()
        except Exception as err:  # a broken plug-in must not break the shipped families
            raise QPRLError(f"The env family plug-in {entry.name!r} ({entry.value}) failed to "
                            f"load: {type(err).__name__}: {err}") from None
        _families.setdefault(family.name, family)


def families() -> dict[str, Family]:
    """Every known family by name."""
    _load_shipped()
    return dict(_families)


def get_family(name: str) -> Family:
    """The family called ``name``, or a QPRLError listing the known ones."""
    known = families()
    if name not in known:
        raise QPRLError(f"Unknown env family {name!r}; the known families are "
                        f"{', '.join(known)}.")
    return known[name]


def family_for_env(env_id: str | None) -> Family | None:
    """The family whose env ids ``env_id`` belongs to (None if no family claims it)."""
    if not env_id:
        return None
    return next((f for f in families().values() if f.claims_env(env_id)), None)


def family_of_document(data: Mapping[str, Any]) -> tuple[Family, str]:
    """The family of a recipe or protocol document, and a phrase saying how it was chosen:
    its ``family:`` key, else the family of its ``env_id``, else the default."""
    if "family" in data:
        name = data["family"]
        if not isinstance(name, str) or name not in families():
            raise QPRLError(f"'family' must be one of {', '.join(families())}, got family "
                            f"{name!r}.")
        return get_family(name), "as its 'family' key says"
    env_id = data.get("env_id")
    family = family_for_env(env_id) if isinstance(env_id, str) else None
    if family is not None and family.name != DEFAULT_FAMILY:
        return family, f"chosen by env_id {env_id!r}"
    return get_family(DEFAULT_FAMILY), "the default without a 'family' key"


def family_for_cost_type(kind: Any) -> Family:
    """The family whose cost models have config ``type`` ``kind``."""
    for family in families().values():
        if isinstance(kind, str) and kind in family.cost_model_types:
            return family
    kinds = sorted(k for f in families().values() for k in f.cost_model_types)
    examples = ", ".join(f"'type: {k}' for {f.name}" for f in families().values()
                         for k in f.cost_model_types)
    raise QPRLError(f"Cost config 'type' is {kind!r}; it must be one of {kinds} ({examples}).")


def register_envs() -> None:
    """Make every family's env ids known to ``gym.make``."""
    for family in families().values():
        family.register_envs()


@parses_user_document("cost config", "datasets/costs/umaze-asym.yaml")
def build_cost_model(config: Mapping[str, Any] | CostModel) -> CostModel:
    """Build a cost model from a config dict (a YAML file's content or ``describe()``)."""
    if isinstance(config, CostModel):
        return config
    if not isinstance(config, Mapping):
        raise QPRLError(f"A cost config must be a mapping, got {type(config).__name__}.")
    kind = config.get("type")
    return family_for_cost_type(kind).cost_model_types[kind](config)


def load_cost_model(path: str | Path) -> CostModel:
    """``build_cost_model(load_cost_config(path))``, naming the file in errors."""
    try:
        return build_cost_model(load_cost_config(path))
    except QPRLError as exc:
        if str(path) in str(exc):
            raise
        raise QPRLError(f"In cost config {str(path)!r}: {exc}") from None


def resolve_cost_model(cost: str | Path | Mapping[str, Any] | CostModel) -> CostModel:
    """A cost model from a YAML path, a config dict, or a model."""
    if isinstance(cost, CostModel):
        return cost
    if isinstance(cost, Mapping):
        return build_cost_model(cost)
    return load_cost_model(cost)
