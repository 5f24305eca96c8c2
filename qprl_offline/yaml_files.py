"""Reading the library's YAML files (recipes, cost configs, protocols, suites) strictly.

PyYAML takes the last of two equal keys without a word and decodes with whatever it is given;
a config file is a user's intent, so both are mistakes here: a duplicate key and a file that is
not UTF-8 are refused with the file, the line and the fix.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from qprl_offline.errors import QPRLError


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping with the same key twice."""


def _no_duplicates(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None,
                    f"the key {key!r} appears twice (lines {seen[key] + 1} and "
                    f"{key_node.start_mark.line + 1}); YAML would silently keep the last one",
                    key_node.start_mark)
            seen[key] = key_node.start_mark.line
        except TypeError:  # an unhashable key: let PyYAML report it
            break
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicates)


def read_text(path: str | Path, what: str) -> str:
    """The file's text as UTF-8; ``what`` names it in errors ("Recipe", "Cost config")."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise QPRLError(f"{what} {str(path)!r} cannot be read: {err.strerror or err}.") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise QPRLError(
            f"{what} {str(path)!r} is not UTF-8 text (byte {err.start} is {raw[err.start]:#04x}). "
            "Save it as UTF-8 (every shipped file is)."
        ) from None


def loads(text: str, path: str | Path, what: str) -> Any:
    """Parse YAML text strictly (no duplicate keys), naming the file in errors."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise QPRLError(f"{what} {str(path)!r} is not valid YAML: {err}") from None


def read_yaml(path: str | Path, what: str) -> Any:
    """``loads(read_text(path))``: the parsed document of a config file."""
    return loads(read_text(path, what), path, what)
