"""Evaluation protocols: reading ``eval/*.yaml`` into a :class:`~.base.Protocol`.

A protocol pins everything that decides an evaluation number (tasks, episodes, step limit,
seeds, success radius), so two checkpoints evaluated under one protocol are comparable. The
keys every family shares are checked here; the ``family`` key (or the env id) picks the
family that reads the task ends, adds its own keys and checks the rest.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from qprl_offline.errors import QPRLError, parses_user_document
from qprl_offline.families.base import SHARED_PROTOCOL_KEYS, Family, Protocol, Task
from qprl_offline.families.registry import family_for_env, family_of_document, get_family
from qprl_offline.yaml_files import read_yaml

PROTOCOL_DIR = Path(__file__).resolve().parents[2] / "eval"
"""Where the shipped protocols live: <repo>/eval (an editable install or a source checkout)."""
_TASK_KEYS = {"name", "start", "goal"}


@parses_user_document("evaluation protocol", "eval/pointmaze-umaze.yaml")
def protocol_from_dict(data: Mapping[str, Any], *, source: str | None = None) -> Protocol:
    """Build and check a protocol from a mapping (the parsed YAML)."""
    where = f" in {source}" if source else ""
    if not isinstance(data, Mapping):
        raise QPRLError(f"An evaluation protocol must be a mapping of fields{where}.")
    try:
        family, _ = family_of_document(data)
    except QPRLError as err:
        raise QPRLError(f"Protocol{where}: {err}") from None
    allowed = {*SHARED_PROTOCOL_KEYS, *family.protocol_options}
    unknown = set(data) - allowed
    if unknown:
        raise QPRLError(
            f"Unknown protocol key(s) {sorted(unknown)}{where}. Known keys of a {family.name} "
            f"protocol: {sorted(allowed)}."
        )
    missing = {"name", "env_id"} - set(data)
    if missing:
        raise QPRLError(f"Protocol{where} lacks required key(s) {sorted(missing)}.")
    raw_tasks = data.get("tasks") or []
    if not isinstance(raw_tasks, Sequence) or isinstance(raw_tasks, str):
        raise QPRLError(f"Protocol{where}: 'tasks' must be a list of {{name, start, goal}}.")
    tasks = []
    for k, raw in enumerate(raw_tasks):
        if not isinstance(raw, Mapping):
            raise QPRLError(f"Protocol{where}: task {k} must be a mapping with start and goal.")
        bad = set(raw) - _TASK_KEYS
        if bad:
            raise QPRLError(
                f"Protocol{where}: task {raw.get('name', k)!r} has unknown key(s) {sorted(bad)}; "
                f"a task has {sorted(_TASK_KEYS)}."
            )
        name = str(raw.get("name", f"task{k + 1}"))
        ends = [family.task_end(raw.get(key), f"Protocol{where}: task {name!r} {key}")
                for key in ("start", "goal")]
        tasks.append(Task(name, ends[0], ends[1]))
    defaults = {"success_threshold": family.goal_radius} if family.goal_radius else {}
    shared = {**defaults,
              **{k: v for k, v in data.items() if k in SHARED_PROTOCOL_KEYS and k != "tasks"}}
    shared["family"] = family.name
    if "success_threshold" not in shared:
        raise QPRLError(f"Protocol{where} lacks required key(s) ['success_threshold'] (the "
                        f"{family.name} family has no default goal radius).")
    options = {k: data.get(k, default) for k, default in family.protocol_options.items()}
    proto = Protocol(tasks=tuple(tasks), options=options, source=source, **shared)
    proto.check_shared()
    family.check_protocol(proto, where)
    return proto


def load_protocol(path_or_name: str | Path) -> Protocol:
    """Load a protocol YAML by path, or by name from the shipped ``eval/`` folder."""
    path = Path(path_or_name)
    if not path.exists():
        candidate = PROTOCOL_DIR / f"{path_or_name}.yaml"
        if isinstance(path_or_name, str) and candidate.exists():
            path = candidate
        else:
            shipped = sorted(p.stem for p in PROTOCOL_DIR.glob("*.yaml"))
            raise QPRLError(
                f"Evaluation protocol {str(path_or_name)!r} not found (looked for the file and for "
                f"{candidate}). Shipped protocols: {shipped}."
            )
    data = read_yaml(path, "Protocol file")
    return protocol_from_dict(data or {}, source=str(path))


def load_shipped_protocol(name: str) -> Protocol | None:
    """The shipped protocol ``eval/<name>.yaml``, or None when there is none."""
    path = PROTOCOL_DIR / f"{name}.yaml"
    return load_protocol(path) if path.exists() else None


def default_protocol(env_id: str, env_kwargs: Mapping[str, Any] | None = None, *,
                     family: Family | None = None) -> Protocol:
    """The protocol a dataset from ``env_id`` (with these env kwargs) is evaluated under when
    no protocol is given: its family (``family``, else the env id's) decides."""
    family = family or family_for_env(env_id)
    proto = family.default_protocol(env_id, dict(env_kwargs or {})) if family else None
    if proto is None:
        raise QPRLError(
            f"No shipped evaluation protocol for env {env_id!r} and nothing to draw random "
            "goals from. Pass --protocol FILE."
        )
    return proto


def random_goal_tasks(protocol: Protocol, count: int | None = None) -> list[Task]:
    """The protocol's reproducible random tasks (``random_goals`` of them by default)."""
    n = protocol.random_goals if count is None else int(count)
    return get_family(protocol.family).random_tasks(protocol, n)
