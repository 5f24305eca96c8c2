"""MountainCar collection, the D4RL way: one continuing run per worker, one Minari episode
per goal segment.

The worker's first segment is the classic task (the env's own seeded start in [-0.6, -0.4]
at rest, the flag as target), so ``env.reset(seed=episode seed)`` of the wrapped env
replays it. A segment ends with ``terminated=True`` on the step that reaches its target, or
with ``truncated=True`` after ``max_episode_steps``; the next segment starts from the
current state (whatever its velocity) with a new target drawn uniformly on the track
(``tasks.draw_target``), farther than twice the goal radius. Only a segment that leaves the
car bound over the right crest (``track.runs_over_the_crest``: e.g. at the flag moving
right, where gymnasium's env would have ended) is followed by a reset to a random task
(``tasks.draw_task``: a start at rest, a target): past the crest the car sits pressed
against the right wall for a hundred steps or more, which a continuing run should not log. The
expert is the noisy energy pump (``expert``); each segment pumps only on descents with
probability ``descent_only_fraction``, else along all the motion. Step infos: ``success``
(bool, T + 1 rows) and ``descent_only`` (bool, the segment's pumping).
Actions are stored as the env takes them: int64 indices (T,) for MountainCar-v0, float32
forces (T, 1) for MountainCarContinuous-v0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import CollectionJob, Report
from qprl_offline.families.envs import make_env_spec
from qprl_offline.families.mountaincar.expert import MountainCarExpert
from qprl_offline.families.mountaincar.goals import GoalMountainCar
from qprl_offline.families.mountaincar.tasks import draw_target, draw_task
from qprl_offline.families.mountaincar.track import (
    ENTRY_POINTS,
    is_discrete,
    runs_over_the_crest,
)

_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


def make_collection_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int
                        ) -> GoalMountainCar:
    """The goal-conditioned collection env; refuses ids that are not gymnasium's MountainCar."""
    spec = make_env_spec(env_id, env_kwargs, max_episode_steps)
    if spec.entry_point not in ENTRY_POINTS:
        raise QPRLError(f"Env {env_id!r} is not a MountainCar env; the energy-pumping expert "
                        "drives gymnasium's MountainCar-v0 or MountainCarContinuous-v0 only.")
    return GoalMountainCar(gym.make(spec))


def run_mountaincar_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` steps of goal segments in one env; deterministic given
    ``job.seed``."""
    reset_seq, noise_seq, goal_seq, mode_seq = job.seed.spawn(4)
    env = make_collection_env(job.env_id, job.env_kwargs, job.steps + 1)  # never truncates
    along = MountainCarExpert(job.controller, discrete=is_discrete(env),
                              rng=np.random.default_rng(noise_seq))
    experts = (along, along.other_pumping())
    goal_rng, mode_rng = np.random.default_rng(goal_seq), np.random.default_rng(mode_seq)
    fraction = job.controller.descent_only_fraction

    def pick() -> MountainCarExpert:
        return experts[int(mode_rng.random() < fraction)]

    seed: int | None = int(reset_seq.generate_state(1)[0])
    obs, info = env.reset(seed=seed)
    expert = pick()
    segment = _Segment(obs, bool(info["success"]), expert.descent_only)
    episodes: list[EpisodeArrays] = []
    pending = 0
    for t in range(job.steps):
        action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
        obs, reward, terminated, _, info = env.step(action)
        segment.add(action, obs, float(reward), bool(info["success"]))
        pending += 1
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
        last = t == job.steps - 1
        if terminated or len(segment) >= job.max_episode_steps or last:
            episodes.append(segment.episode(terminated, seed))
            seed = None
            if last:
                break
            if runs_over_the_crest(*obs["observation"]):
                start, target = draw_task(goal_rng, 2 * env.goal_radius)
                obs, _ = env.reset(options={"start": [start, 0.0], "target": target})
            else:
                obs = env.set_target(draw_target(goal_rng, env.position, 2 * env.goal_radius))
            expert = pick()
            segment = _Segment(obs, env.success(), expert.descent_only)
    report(pending)
    env.close()
    return episodes


class _Segment:
    """The rows of one goal segment as they come."""

    def __init__(self, obs: Mapping[str, np.ndarray], success: bool, descent_only: bool
                 ) -> None:
        self.rows = {k: [np.asarray(v)] for k, v in obs.items()}
        self.actions: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.success = [success]
        self.descent_only = descent_only

    def __len__(self) -> int:
        return len(self.actions)

    def add(self, action: np.ndarray, obs: Mapping[str, np.ndarray], reward: float,
            success: bool) -> None:
        for k, v in obs.items():
            self.rows[k].append(np.asarray(v))
        self.actions.append(np.asarray(action))
        self.rewards.append(reward)
        self.success.append(success)

    def episode(self, reached: bool, seed: int | None) -> EpisodeArrays:
        steps = len(self.actions)
        terminations = np.zeros(steps, dtype=bool)
        truncations = np.zeros(steps, dtype=bool)
        (terminations if reached else truncations)[-1] = True
        actions = np.stack(self.actions)
        return EpisodeArrays(
            observations={k: np.stack(v).astype(np.float32) for k, v in self.rows.items()},
            actions=actions.astype(np.int64 if actions.dtype.kind in "iu" else np.float32),
            rewards=np.asarray(self.rewards, dtype=np.float64),
            terminations=terminations,
            truncations=truncations,
            infos={"success": np.asarray(self.success, dtype=bool),
                   "descent_only": np.full(steps + 1, self.descent_only)},
            seed=seed,
        )


def mountaincar_statistics(episodes: list[EpisodeArrays]) -> dict[str, Any]:
    """Segments that reached their target, their share, the mean segment length and the
    segments that pumped only on descents."""
    reached = [bool(ep.terminations[-1]) for ep in episodes]
    return {
        "goals_reached": int(sum(reached)),
        "success_rate": float(np.mean(reached)) if reached else 0.0,
        "mean_segment_steps": float(np.mean([len(ep) for ep in episodes])) if episodes else 0.0,
        "descent_only_segments": int(sum(bool(ep.infos["descent_only"][0]) for ep in episodes)),
    }


def description(recipe: Any) -> str:
    """The dataset description of a MountainCar recipe."""
    cfg = recipe.controller
    noise = (f"Gaussian force noise (std {cfg.action_noise_std}) and "
             if recipe.resolved_env_id.startswith("MountainCarContinuous") else "")
    return (
        f"{recipe.resolved_env_id} with goal-dict observations (observation [position, "
        "velocity], achieved_goal [position], desired_goal [target]), collected the D4RL way: "
        "a continuing run per worker with goal resampling, one episode per goal segment "
        "(terminated on reaching the target within 0.05, truncated after "
        f"{recipe.max_episode_steps} steps). Expert: energy pumping (push along the motion, "
        "coast once the energy suffices; in a share "
        f"{cfg.descent_only_fraction:.0%} of the segments push only on descents, step info "
        f"'descent_only') with {noise}a {cfg.random_action_prob:.0%} chance of a uniformly "
        "random action."
    )
