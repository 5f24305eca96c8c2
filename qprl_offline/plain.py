"""``to_plain``: any config, metadata or result value as plain JSON types, written once.

Datasets' metadata, checkpoints' hyperparameters (which must load with
``torch.load(weights_only=True)``), results files and run fingerprints all store plain
dicts, lists, numbers and strings; this is the one conversion they share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

_NATIVE = (bool, int, float, str, type(None))


def to_plain(value: Any, *, nonfinite_as_none: bool = False) -> Any:
    """Mappings -> dicts with string keys, tuples and lists -> lists, arrays and tensors ->
    nested lists, numpy scalars -> Python numbers, paths -> strings, recursively; any other
    object -> its ``str``. ``nonfinite_as_none`` also turns NaN and inf into None (strict
    JSON, as results files are written)."""
    if isinstance(value, Mapping):
        return {str(k): to_plain(v, nonfinite_as_none=nonfinite_as_none)
                for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v, nonfinite_as_none=nonfinite_as_none) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    elif isinstance(value, Path):
        return str(value)
    elif not isinstance(value, _NATIVE) and hasattr(value, "tolist"):  # arrays, tensors
        return to_plain(value.tolist(), nonfinite_as_none=nonfinite_as_none)
    if isinstance(value, float) and nonfinite_as_none and not math.isfinite(value):
        return None
    return value if isinstance(value, _NATIVE) else str(value)
