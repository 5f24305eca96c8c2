"""Evaluation protocols: fixed start/goal tasks per env, kept as YAML under ``eval/``.

A protocol pins everything that decides an evaluation number (tasks, episodes, step limit,
seeds, success radius), so two checkpoints evaluated under one protocol are comparable.
Its ``family`` says how a task is read: ``pointmaze`` tasks are maze cells [row, col],
``fetchpush`` tasks are table positions [x, y] of the object's start and of the goal.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qprl_offline.errors import QPRLError
from qprl_offline.fetch_tasks import check_table_xy, sample_task_xy
from qprl_offline.maze import STANDARD_ENV_IDS, STANDARD_MAPS, MazeGeometry

# Where the shipped protocols live: <repo>/eval (an editable install or a source checkout).
PROTOCOL_DIR = Path(__file__).resolve().parents[2] / "eval"


FAMILIES = ("pointmaze", "fetchpush")
"""Env families a protocol can describe (see the module docstring)."""


@dataclass(frozen=True)
class Task:
    """One start/goal pair: maze cells (row, col), row 0 at the top, for ``pointmaze``; the
    object's start and the goal as table positions (x, y) for ``fetchpush``."""

    name: str
    """Label used in tables and figures."""
    start: tuple[Any, ...]
    """Reset cell (the env adds its uniform ±0.25-cell noise), or the object's start xy."""
    goal: tuple[Any, ...]
    """Goal cell (the env adds the same noise), or the goal xy on the table."""


@dataclass(frozen=True)
class Protocol:
    """What to run and how to score it for one env."""

    name: str
    """Protocol name (file stem), written into results."""
    env_id: str
    """Gymnasium id of the env, e.g. PointMaze_UMaze-v3."""
    maze: str | list[list[int]] | None = None
    """Standard map name (umaze, medium, large) or a maze_map; must match the dataset's map
    (pointmaze only)."""
    tasks: tuple[Task, ...] = ()
    """Fixed tasks, each run ``episodes_per_task`` times."""
    family: str = "pointmaze"
    """How tasks are read and scored: one of FAMILIES."""
    episodes_per_task: int = 10
    """Episodes per fixed task (each with its own seed, hence its own position noise)."""
    max_episode_steps: int = 300
    """Step limit per episode (gymnasium-robotics' own limit for UMaze is 300)."""
    seed: int = 10_000
    """Base of the evaluation seeds; far from training seeds, so eval never replays their noise."""
    success_threshold: float = 0.45
    """Goal radius in world units; the PointMaze env's own (it terminates at 0.45)."""
    random_goals: int = 0
    """Episodes of the random-goals mode (uniform distinct free start/goal cells, or object
    and goal drawn as FetchPush draws them); 0 = off."""
    success_bonus: float = 50.0
    """Reward for reaching the goal, added to -cost to form the return, so that a policy that
    sits still (cheap, never arrives) cannot outscore one that arrives."""
    lyapunov_eps: float = 0.0
    """Slack eps in Phi(s') > Phi(s) + eps, used when the policy does not carry its own."""
    diagnostic_pairs: int = 512
    """Random free-space (state, goal) pairs for the rank-correlation diagnostics."""
    position_noise: float = 0.0
    """fetchpush: uniform +-offset (m) added to a task's object and goal per episode, drawn
    from the episode's seed (PointMaze tasks get the env's own +-0.25-cell noise)."""
    oracle_resolution: int = 9
    """Oracle grid nodes per cell side (odd, so cell centres are nodes); pointmaze only."""
    source: str | None = field(default=None, compare=False)
    """File the protocol came from, if any."""

    def geometry(self) -> MazeGeometry:
        if self.maze is None:
            raise QPRLError(f"Protocol {self.name!r} ({self.family}) has no maze.")
        return MazeGeometry.from_map(self.maze)

    def task_seed(self, task_index: int, episode: int) -> int:
        """Seed of one fixed-task episode: distinct for every (task, episode)."""
        return self.seed + 1_000 * task_index + episode

    def random_goal_tasks(self, count: int | None = None) -> list[Task]:
        """Reproducible random start/goal cells (distinct cells), drawn from the protocol seed."""
        n = self.random_goals if count is None else int(count)
        rng = np.random.default_rng(self.seed + 999_983)
        out = []
        if self.family == "fetchpush":
            for k in range(n):
                obj, goal = sample_task_xy(rng, min_distance=2 * self.success_threshold)
                out.append(Task(f"random-{k:03d}", tuple(map(float, obj)),
                                tuple(map(float, goal))))
            return out
        free = self.geometry().free_cells()
        for k in range(n):
            i, j = rng.choice(len(free), size=2, replace=False)
            out.append(Task(f"random-{k:03d}", tuple(map(int, free[i])), tuple(map(int, free[j]))))
        return out

    def random_seed(self, episode: int) -> int:
        """Seed of one random-goals episode (its own range, away from the fixed tasks)."""
        return self.seed + 500_000 + episode

    def with_overrides(self, **changes: Any) -> Protocol:
        """A copy with some fields replaced (e.g. fewer episodes for a quick run), re-validated."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise QPRLError(f"Unknown protocol field(s) {sorted(unknown)}.")
        return _validated(dataclasses.replace(self, **changes))

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["tasks"] = [
            {"name": t.name, "start": list(t.start), "goal": list(t.goal)} for t in self.tasks
        ]
        d.pop("source")
        return d


_FIELDS = {f.name for f in dataclasses.fields(Protocol)} - {"source"}
_TASK_KEYS = {"name", "start", "goal"}


def protocol_from_dict(data: Mapping[str, Any], *, source: str | None = None) -> Protocol:
    """Build and validate a protocol from a mapping (the parsed YAML)."""
    where = f" in {source}" if source else ""
    if not isinstance(data, Mapping):
        raise QPRLError(f"An evaluation protocol must be a mapping of fields{where}.")
    unknown = set(data) - _FIELDS
    if unknown:
        raise QPRLError(
            f"Unknown protocol key(s) {sorted(unknown)}{where}. Known keys: {sorted(_FIELDS)}."
        )
    family = data.get("family", "pointmaze")
    if family not in FAMILIES:
        raise QPRLError(f"Protocol{where}: family {family!r} is not one of {list(FAMILIES)}.")
    missing = {"name", "env_id", *(["maze"] if family == "pointmaze" else [])} - set(data)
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
        ends = [_task_end(raw.get(key), data.get("family", "pointmaze"),
                          f"Protocol{where}: task {name!r} {key}") for key in ("start", "goal")]
        tasks.append(Task(name, ends[0], ends[1]))
    kwargs = {k: v for k, v in data.items() if k != "tasks"}
    try:
        proto = Protocol(tasks=tuple(tasks), source=source, **kwargs)
    except TypeError as err:  # pragma: no cover - guarded by the key check above
        raise QPRLError(f"Bad protocol{where}: {err}") from err
    return _validated(proto)


def _task_end(value: Any, family: str, what: str) -> tuple[Any, ...]:
    """One end of a task: a maze cell of two integers, or a table position of two numbers."""
    if family == "fetchpush":
        return check_table_xy(value, what)
    if (
        not isinstance(value, Sequence)
        or isinstance(value, str)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise QPRLError(f"{what} must be a cell [row, col] of two integers, got {value!r}.")
    return (int(value[0]), int(value[1]))


def _validated(p: Protocol) -> Protocol:
    where = f" in {p.source}" if p.source else ""
    for name, lo in (
        ("episodes_per_task", 0),
        ("max_episode_steps", 1),
        ("random_goals", 0),
        ("diagnostic_pairs", 0),
        ("oracle_resolution", 1),
    ):
        value = getattr(p, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < lo:
            raise QPRLError(f"Protocol{where}: {name} must be an integer >= {lo}, got {value!r}.")
    if not isinstance(p.seed, int) or p.seed < 0:
        raise QPRLError(f"Protocol{where}: seed must be a non-negative integer, got {p.seed!r}.")
    for name in ("success_threshold", "success_bonus", "lyapunov_eps", "position_noise"):
        value = getattr(p, name)
        if not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
            raise QPRLError(f"Protocol{where}: {name} must be a number >= 0, got {value!r}.")
    if p.success_threshold <= 0:
        raise QPRLError(f"Protocol{where}: success_threshold must be > 0.")
    if not p.tasks and p.random_goals == 0:
        raise QPRLError(f"Protocol{where} has no tasks and random_goals is 0: nothing to run.")
    names = [t.name for t in p.tasks]
    if len(set(names)) != len(names):
        raise QPRLError(f"Protocol{where}: task names must be unique, got {names}.")
    if p.family == "fetchpush":
        return _validated_fetch(p, where)
    geom = p.geometry()  # raises QPRLError for a bad map name or maze_map
    for t in p.tasks:
        for what, cell in (("start", t.start), ("goal", t.goal)):
            if not bool(geom.in_bounds(cell)):
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} {what} cell {list(cell)} lies outside the "
                    f"{geom.rows}x{geom.cols} maze; rows run 0..{geom.rows - 1}, columns "
                    f"0..{geom.cols - 1}."
                )
            if not bool(geom.is_free(cell)):
                free = [list(map(int, c)) for c in geom.free_cells()[:6]]
                raise QPRLError(
                    f"Protocol{where}: task {t.name!r} {what} cell {list(cell)} is a wall. Pick "
                    f"a free cell (value 0 in the maze map), e.g. one of {free}."
                )
        if t.start == t.goal:
            raise QPRLError(
                f"Protocol{where}: task {t.name!r} has the same start and goal cell "
                f"{list(t.start)}; a task must move."
            )
    return p


def _validated_fetch(p: Protocol, where: str) -> Protocol:
    if p.maze is not None:
        raise QPRLError(f"Protocol{where}: a {p.family} protocol has no maze; drop 'maze'.")
    for t in p.tasks:
        check_table_xy(t.start, f"Protocol{where}: task {t.name!r} start")
        check_table_xy(t.goal, f"Protocol{where}: task {t.name!r} goal")
        gap = float(np.linalg.norm(np.subtract(t.start, t.goal)))
        if gap <= p.success_threshold:
            raise QPRLError(
                f"Protocol{where}: task {t.name!r} starts {gap:.3f} m from its goal, within the "
                f"success threshold {p.success_threshold}; a task must move the object."
            )
    return p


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
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise QPRLError(f"Protocol file {path} is not valid YAML: {err}") from err
    return protocol_from_dict(data or {}, source=str(path))


def standard_maze_name(
    maze_map: Sequence[Sequence[object]] | np.ndarray | str | None,
) -> str | None:
    """The standard name (umaze, medium, large) of a map, or None for a custom one."""
    if maze_map is None:
        return None
    geom = MazeGeometry.from_map(maze_map)
    for name in STANDARD_MAPS:
        if geom == MazeGeometry.from_map(name):
            return name
    return None


def default_protocol(env_id: str, maze_map: Any = None, *, random_goals: int = 20) -> Protocol:
    """The shipped protocol for a standard PointMaze map, else a random-goals protocol.

    Used when ``qprl eval`` is given no ``--protocol``: the dataset's own maze decides.
    """
    if env_id.startswith("FetchPush") and (PROTOCOL_DIR / "fetchpush.yaml").exists():
        proto = load_protocol(PROTOCOL_DIR / "fetchpush.yaml")
        return proto.with_overrides(env_id=env_id) if proto.env_id != env_id else proto
    name = standard_maze_name(maze_map)
    if name is None:
        for key, std_id in STANDARD_ENV_IDS.items():
            if maze_map is None and env_id == std_id:
                name = key
    if name is not None and (PROTOCOL_DIR / f"pointmaze-{name}.yaml").exists():
        proto = load_protocol(PROTOCOL_DIR / f"pointmaze-{name}.yaml")
        if env_id and proto.env_id != env_id:
            proto = proto.with_overrides(env_id=env_id)
        return proto
    if maze_map is None:
        raise QPRLError(
            f"No shipped evaluation protocol for env {env_id!r} and no maze map to draw random "
            "goals from. Pass --protocol FILE."
        )
    geom = MazeGeometry.from_map(maze_map)
    return _validated(
        Protocol(
            name="random-goals",
            env_id=env_id or STANDARD_ENV_IDS["umaze"],  # maze_map overrides its map
            maze=geom.describe_map(),
            tasks=(),
            random_goals=random_goals,
            max_episode_steps=max(300, 50 * (geom.rows + geom.cols)),
        )
    )
