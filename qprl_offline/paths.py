"""Where Minari datasets live, and which dataset ids are safe to use."""

from __future__ import annotations

import os
import re
from pathlib import Path

from qprl_offline.errors import QPRLError

# namespace/name-vN, like Minari's own ids; no path separators beyond the namespace.
_DATASET_ID = re.compile(r"^(?:[A-Za-z0-9][A-Za-z0-9_.-]*/)*[A-Za-z0-9][A-Za-z0-9_.-]*-v\d+$")


def datasets_root() -> Path:
    """The folder Minari reads and writes: ``MINARI_DATASETS_PATH`` or Minari's default."""
    env = os.environ.get("MINARI_DATASETS_PATH")
    root = Path(env) if env else Path.home() / ".minari" / "datasets"
    return root.expanduser().resolve()


def validate_dataset_id(dataset_id: str) -> str:
    """Reject ids that are malformed or would escape ``datasets_root()``."""
    parts = dataset_id.split("/")
    if (
        not _DATASET_ID.match(dataset_id)
        or any(p in ("", ".", "..") for p in parts)
        or ".." in dataset_id
    ):
        raise QPRLError(
            f"Invalid dataset id {dataset_id!r}: use the Minari form 'namespace/name-v0' "
            "(letters, digits, '.', '_', '-', ending in a version like -v0)."
        )
    _check_with_minari(dataset_id)
    resolved = (datasets_root() / dataset_id).resolve()
    if datasets_root() not in resolved.parents:
        raise QPRLError(f"Dataset id {dataset_id!r} points outside {datasets_root()}.")
    return dataset_id


def _check_with_minari(dataset_id: str) -> None:
    """Minari's own id rules (e.g. a namespace of at least two characters), so an id this
    library accepts never fails later inside Minari."""
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.namespace import validate_namespace

    try:
        namespace, _, _ = parse_dataset_id(dataset_id)
        if namespace is not None:
            validate_namespace(namespace)
    except (ValueError, TypeError) as err:
        raise QPRLError(
            f"Invalid dataset id {dataset_id!r}: Minari refuses it ({err}). Use the form "
            "'namespace/name-v0' with a namespace of at least two characters, e.g. "
            "'qprl/pointmaze-umaze-v0'."
        ) from None


def dataset_dir(dataset_id: str) -> Path:
    """The folder that holds one dataset (it may not exist yet)."""
    return datasets_root() / validate_dataset_id(dataset_id)
