"""Property-based fuzzing of every parser a user feeds by hand: recipes, cost configs,
evaluation protocols, benchmark suites and D4RL files. Whatever the input, the answer is a
valid object or a QPRLError (one clear paragraph), never another exception.

Inputs are the shipped documents with one part replaced by arbitrary YAML-like values, keys
dropped or added, and wholly arbitrary documents."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qprl_offline.bench.suite import parse_suite
from qprl_offline.data.recipes import REPO_ROOT, parse_recipe
from qprl_offline.errors import QPRLError
from qprl_offline.families.protocols import protocol_from_dict
from qprl_offline.families.registry import build_cost_model

SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**9, 10**9),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
)
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)


def shipped(path: str) -> dict[str, Any]:
    return yaml.safe_load((REPO_ROOT / path).read_text())


DOCUMENTS = {
    "recipe": shipped("datasets/pointmaze-umaze.yaml"),
    "fetch-recipe": shipped("datasets/fetchpush.yaml"),
    "cost": shipped("datasets/costs/umaze-asym.yaml"),
    "fetch-cost": shipped("datasets/costs/fetchpush-asym.yaml"),
    "protocol": shipped("eval/pointmaze-umaze.yaml"),
    "suite": shipped("eval/suites/refactor-check.yaml"),
}


def parse(kind: str, data: Any) -> Any:
    if kind.endswith("recipe"):
        return parse_recipe(data, base=REPO_ROOT)
    if kind.endswith("cost"):
        return build_cost_model(data)
    if kind == "protocol":
        return protocol_from_dict(data)
    return parse_suite(data, path=REPO_ROOT / "eval" / "suites" / "fuzz.yaml")


def clear_or_valid(kind: str, data: Any) -> None:
    try:
        parse(kind, data)
    except QPRLError as err:
        assert str(err).strip(), "an empty error message"


def paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into a nested document (mapping keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += paths(v, (*prefix, i))
    return out


def mutated(doc: Any, where: tuple, value: Any, how: str) -> Any:
    out = copy.deepcopy(doc)
    parent = out
    for key in where[:-1]:
        parent = parent[key]
    last = where[-1]
    if how == "replace":
        parent[last] = value
    elif how == "drop" and isinstance(parent, dict):
        parent.pop(last)
    elif how == "add" and isinstance(parent, dict):
        parent[f"extra_{last}"] = value
    return out


FUZZ = settings(max_examples=120, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.mark.parametrize("kind", sorted(DOCUMENTS))
@FUZZ
@given(data=st.data())
def test_one_part_of_a_shipped_document_replaced(kind: str, data: st.DataObject) -> None:
    doc = DOCUMENTS[kind]
    where = data.draw(st.sampled_from(paths(doc)))
    how = data.draw(st.sampled_from(["replace", "drop", "add"]))
    clear_or_valid(kind, mutated(doc, where, data.draw(VALUES), how))


@pytest.mark.parametrize("kind", sorted(DOCUMENTS))
@FUZZ
@given(value=VALUES)
def test_arbitrary_documents(kind: str, value: Any) -> None:
    clear_or_valid(kind, value)


# ---------------------------------------------------------------------- D4RL files


ARRAYS = {
    "observations": (40, 4), "actions": (40, 2), "rewards": (40,), "terminals": (40,),
    "timeouts": (40,), "infos/goal": (40, 2),
}


@pytest.mark.integration
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_d4rl_import_of_damaged_files(data: st.DataObject, tmp_path: Path,
                                      minari_root: Path) -> None:
    import h5py

    from qprl_offline.data.d4rl import import_d4rl

    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    arrays: dict[str, np.ndarray] = {k: rng.normal(size=s) for k, s in ARRAYS.items()}
    arrays["observations"][:, :2] = [0.0, 1.0]  # UMaze's top corridor
    arrays["actions"] = np.clip(arrays["actions"], -1, 1)
    arrays["terminals"] = arrays["terminals"] > 2
    arrays["timeouts"] = arrays["timeouts"] > 2
    key = data.draw(st.sampled_from(sorted(ARRAYS)))
    damage = data.draw(st.sampled_from(["drop", "shape", "nan", "dtype", "huge", "short"]))
    if damage == "drop":
        arrays.pop(key)
    elif damage == "shape":
        arrays[key] = rng.normal(size=(data.draw(st.integers(0, 50)),
                                       data.draw(st.integers(1, 5))))
    elif damage == "nan":
        arrays[key] = np.asarray(arrays[key], dtype=np.float64)
        arrays[key].reshape(-1)[data.draw(st.integers(0, arrays[key].size - 1))] = np.nan
    elif damage == "dtype":
        arrays[key] = np.asarray(arrays[key]).astype("S4")
    elif damage == "huge":
        arrays[key] = np.asarray(arrays[key], dtype=np.float64) * 1e9
    else:
        arrays = {k: v[:1] for k, v in arrays.items()}
    name = f"f{data.draw(st.integers(0, 10**6))}"
    file = tmp_path / f"{name}.hdf5"
    with h5py.File(file, "w") as f:
        for k, v in arrays.items():
            f.create_dataset(k, data=v)
    maze = data.draw(st.sampled_from([None, "umaze", "large"]))
    try:
        import_d4rl(file, f"fuzz/{name}-v0", maze_map=maze, force=True)
    except QPRLError as err:
        assert str(err).strip()
