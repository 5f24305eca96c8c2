"""Env families are plug-ins: a family defined in this file alone goes through the whole
pipeline (recipe -> build -> relabel -> fit -> eval) by the command line, and the registry
answers every "which family is this" question for the shipped ones."""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest
import yaml

from qprl_offline.cli import main as qprl
from qprl_offline.costs import CostModel, parse_number, strict_fields
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import load_checkpoint
from qprl_offline.families.base import (
    CollectionJob,
    Family,
    Protocol,
    RecipeBase,
    Report,
    Scenario,
    Task,
    Worker,
)
from qprl_offline.families.registry import (
    build_cost_model,
    families,
    family_for_cost_type,
    family_for_env,
    family_of_document,
    get_family,
    register_family,
    unregister_family,
)

# ---------------------------------------------------------------------- a toy family
# A point on a line, x in [0, 10]: moving right costs 2 per unit, left 0.5, plus time.

ENV_ID = "QPRLToyLine-v0"
SPEED = 0.5


class ToyLineEnv(gym.Env):
    """x' = clip(x + SPEED * a); the goal is reached within 0.25."""

    def __init__(self, max_episode_steps: int = 60) -> None:
        box = gym.spaces.Box(0.0, 10.0, (1,), np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box})
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x = self.goal = np.zeros(1)

    def _obs(self) -> dict[str, np.ndarray]:
        return {"observation": self.x.copy(), "achieved_goal": self.x.copy(),
                "desired_goal": self.goal.copy()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        self.x = np.array([float(options.get("start", self.np_random.uniform(0, 10)))])
        self.goal = np.array([float(options.get("goal", self.np_random.uniform(0, 10)))])
        return self._obs(), {"success": False}

    def step(self, action: Any):
        self.x = np.clip(self.x + SPEED * np.clip(np.asarray(action, np.float64), -1, 1), 0, 10)
        success = bool(abs(self.x[0] - self.goal[0]) <= 0.25)
        return self._obs(), float(success), success, False, {"success": success}


class ToyLineCost(CostModel):
    """time + 2 |dx| rightwards, 0.5 |dx| leftwards; x in [4, 5) is a hazard."""

    type_name: ClassVar[str] = "toy-line"

    def __init__(self, time_cost: float = 0.01) -> None:
        self.position_dims, self.time_cost = (0,), float(time_cost)

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        dx = (np.asarray(p_next) - np.asarray(p))[..., 0]
        return self.time_cost + np.where(dx > 0, 2.0, 0.5) * np.abs(dx)

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        return np.asarray(positions, dtype=np.float64)[..., 0]

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        x = np.asarray(positions, dtype=np.float64)[..., 0]
        return (x >= 4.0) & (x < 5.0)

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        return 0.75 * self.elevation_at(positions)

    def describe(self) -> dict[str, Any]:
        return {"type": self.type_name, "time_cost": self.time_cost}


def build_toy_cost(config: Mapping[str, Any]) -> ToyLineCost:
    kwargs = strict_fields(ToyCostConfig, config, "the toy cost config", extra=("type",))
    return ToyLineCost(parse_number(kwargs.get("time_cost", 0.01), "time_cost"))


@dataclass(frozen=True)
class ToyCostConfig:
    time_cost: float = 0.01


@dataclass(frozen=True)
class ToyExpertConfig:
    noise: float = 0.3


class ToyExpert:
    def __init__(self, config: ToyExpertConfig, rng: np.random.Generator | None = None) -> None:
        self.config, self.rng = config, rng

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        action = np.clip((desired_goal - observation[:, :1]) / SPEED, -1, 1)
        if self.rng is not None:
            action = action + self.rng.normal(0, self.config.noise, action.shape)
        return np.clip(action, -1, 1).astype(np.float32)


@dataclass(frozen=True)
class ToyRecipe(RecipeBase):
    family: ClassVar[str] = "toyline"
    controller_type: ClassVar[type] = ToyExpertConfig
    env_id: str = ENV_ID
    max_episode_steps: int = 40
    controller: ToyExpertConfig = field(default_factory=ToyExpertConfig)


def run_toy_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """One env reset per episode, the noisy expert until the goal or the step limit."""
    env = gym.make(job.env_id)
    expert = ToyExpert(job.controller, np.random.default_rng(job.seed.spawn(1)[0]))
    seeds = np.random.default_rng(job.seed).integers(2**31, size=job.steps)
    episodes, done = [], 0
    for seed in seeds:
        if done >= job.steps:
            break
        obs, info = env.reset(seed=int(seed))
        rows, actions, rewards = [obs], [], []
        flags = [info["success"]]
        for _ in range(min(job.max_episode_steps, job.steps - done)):
            action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            obs, reward, terminated, _, info = env.step(action)
            rows.append(obs)
            actions.append(action)
            rewards.append(reward)
            flags.append(info["success"])
            if terminated:
                break
        steps = len(actions)
        done += steps
        ends = np.zeros(steps, dtype=bool)
        ends[-1] = True
        episodes.append(EpisodeArrays(
            observations={k: np.stack([r[k] for r in rows]) for k in rows[0]},
            actions=np.stack(actions), rewards=np.asarray(rewards, dtype=np.float64),
            terminations=ends & bool(flags[-1]), truncations=ends & (not flags[-1]),
            infos={"success": np.asarray(flags)}, seed=int(seed)))
    report(done)
    env.close()
    return episodes


class ToyScenario(Scenario):
    def reset_options(self, task: Task) -> dict[str, Any]:
        return {"start": task.start[0], "goal": task.goal[0]}

    def optimal_cost(self, start: np.ndarray, goal: np.ndarray, *, radius: float) -> float:
        gap = max(abs(float(goal[0]) - float(start[0])) - radius, 0.0)
        return gap * (2.0 if goal[0] > start[0] else 0.5)

    def expert(self) -> Any:
        return ToyExpert(ToyExpertConfig())


class ToyFamily(Family):
    name = "toyline"
    recipe_type = ToyRecipe
    env_prefixes = ("QPRLToyLine",)
    cost_model_types = {ToyLineCost.type_name: build_toy_cost}
    goal_radius = 0.25

    def register_envs(self) -> None:
        if ENV_ID not in gym.registry:
            gym.register(ENV_ID, entry_point=f"{__name__}:ToyLineEnv", max_episode_steps=60)

    def collection_env(self, env_id: str, env_kwargs: Mapping[str, Any],
                       max_episode_steps: int) -> gym.Env:
        return gym.make(env_id)

    def worker(self) -> Worker:
        return run_toy_job

    def description(self, recipe: Any) -> str:
        return "A toy line with a noisy go-to-goal expert."

    def task_end(self, value: Any, what: str) -> tuple[Any, ...]:
        if not isinstance(value, (int, float)) or not 0 <= value <= 10:
            raise QPRLError(f"{what} must be a position in [0, 10], got {value!r}.")
        return (float(value),)

    def random_tasks(self, protocol: Protocol, count: int) -> list[Task]:
        rng = protocol.random_rng()
        return [Task(f"random-{k:03d}", (float(a),), (float(b),))
                for k, (a, b) in enumerate(rng.uniform(0, 10, (count, 2)))]

    def scenario(self, protocol: Protocol, cost_model: CostModel, env_id: str,
                 env_kwargs: Mapping[str, Any] | None) -> Scenario:
        return ToyScenario(protocol, cost_model, env_id, env_kwargs)


@pytest.fixture
def toy_family():
    family = register_family(ToyFamily())
    yield family
    unregister_family(family.name)


# ---------------------------------------------------------------------- the plug-in proof


@pytest.mark.integration
def test_a_family_from_one_file_runs_build_relabel_fit_eval_through_the_cli(
    toy_family: Family, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cost.yaml").write_text("type: toy-line\ntime_cost: 0.01\n")
    (tmp_path / "recipe.yaml").write_text(yaml.safe_dump({
        "family": "toyline", "dataset_id": "toy/line-v0", "total_steps": 3000, "num_workers": 1,
        "controller": {"noise": 0.3},
        "relabel": [{"cost": "cost.yaml", "dataset_id": "toy/line-cost-v0"}],
    }))
    (tmp_path / "protocol.yaml").write_text(yaml.safe_dump({
        "name": "toy", "family": "toyline", "env_id": ENV_ID, "max_episode_steps": 60,
        "episodes_per_task": 2, "tasks": [{"name": "right", "start": 1.0, "goal": 8.0},
                                          {"name": "left", "start": 8.0, "goal": 1.0}],
    }))
    (tmp_path / "fit.yaml").write_text(yaml.safe_dump({
        "seed_everything": 0,
        "trainer": {"accelerator": "cpu", "devices": 1, "max_steps": 300,
                    "enable_progress_bar": False, "logger": False,
                    "callbacks": [{"class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
                                   "init_args": {"dirpath": "ckpt", "save_last": True}}]},
        "model": {"class_path": "qprl_offline.learners.gcbc.GCBC",
                  "init_args": {"network": {"actor_hidden": [64, 64]}}},
        "data": {"dataset_id": "toy/line-cost-v0", "batch_size": 64, "steps_per_epoch": 100,
                 "p_current": 0.0, "p_future": 1.0, "p_random": 0.0},
    }))
    assert qprl(["dataset", "build", "recipe.yaml"]) == 0
    assert qprl(["fit", "--config", "fit.yaml"]) == 0
    shutil.rmtree(tmp_path / "minari")  # a checkpoint carries its env and cost model
    loaded = load_checkpoint(tmp_path / "ckpt" / "last.ckpt")
    assert loaded.env_id == ENV_ID and isinstance(loaded.cost_model, ToyLineCost)
    assert qprl(["eval", "ckpt/last.ckpt", "--protocol", "protocol.yaml", "--out", "eval",
                 "--quiet"]) == 0
    data = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert data["protocol"]["family"] == "toyline" and data["cost_model"]["type"] == "toy-line"
    by_task = data["tasks"]
    assert by_task["right"]["episodes"] == by_task["left"]["episodes"] == 2
    # Behaviour cloning of the go-to-goal expert reaches both goals, and going right (up the
    # line) costs four times as much as coming back.
    assert data["overall"]["success_rate"] == 1.0
    assert by_task["right"]["cost"] == pytest.approx(4 * by_task["left"]["cost"], rel=0.3)
    assert data["overall"]["cost_efficiency"] == pytest.approx(1.0, abs=0.1)  # C* is exact
    assert data["overall"]["hazard_entries"] == 1.0  # both ways cross [4, 5) once
    reference = data["reference"]
    assert reference["expert_success"]["tasks"] == 1.0 > reference["random_success"]["tasks"]


# ---------------------------------------------------------------------- the registry


def test_the_registry_maps_documents_ids_and_cost_types_to_their_family() -> None:
    assert list(families()) == ["pointmaze", "fetchpush", "lunarlander", "gridworld",
                                "mountaincar"]
    assert family_for_env("PointMaze_Large-v3").name == "pointmaze"
    assert family_for_env("FetchPush-v4").name == "fetchpush"
    assert family_for_env("qprl/AsymGridWorld-v0").name == "gridworld"
    assert family_for_env("MountainCarContinuous-v0").name == "mountaincar"
    assert family_for_env("LunarLander-v3").name == "lunarlander"
    assert family_for_env("CartPole-v1") is None
    assert family_for_cost_type("terrain").name == "pointmaze"
    assert family_for_cost_type("incline").name == "fetchpush"
    assert family_for_cost_type("grid_terrain").name == "gridworld"
    assert family_of_document({"env_id": "FetchPush-v4"})[0].name == "fetchpush"
    assert family_of_document({"family": "fetchpush"})[0].name == "fetchpush"
    assert family_of_document({"maze_map": "umaze"})[0].name == "pointmaze"  # the default
    with pytest.raises(QPRLError, match="Unknown env family 'cartpole'.*pointmaze, fetchpush"):
        get_family("cartpole")
    with pytest.raises(QPRLError, match="'type' is 'lava'.*terrain.*incline"):
        build_cost_model({"type": "lava"})


def test_registering_checks_names_and_cost_types(toy_family: Family) -> None:
    assert get_family("toyline") is toy_family
    assert family_for_env(ENV_ID) is toy_family
    assert isinstance(build_cost_model({"type": "toy-line"}), ToyLineCost)
    with pytest.raises(QPRLError, match="already registered"):
        register_family(ToyFamily())
    clash = type("Clash", (ToyFamily,), {"name": "clash"})()
    with pytest.raises(QPRLError, match="'toy-line' of family 'clash'.*'toyline'"):
        register_family(clash)
    with pytest.raises(QPRLError, match="needs a Family instance"):
        register_family("toyline")  # type: ignore[arg-type]
