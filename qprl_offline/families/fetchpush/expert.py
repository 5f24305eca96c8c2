"""A scripted pushing expert for gymnasium-robotics FetchPush (v4).

The gripper is blocked closed in Push, so the only way to move the object is to push it
with the closed fingers. The expert does what a person would: it goes to a point just
behind the object on the object -> goal line (above the table first, so that it never
sweeps through the object), lowers itself to table height there, then drives along the
line towards a point slightly past the goal. If the object drifts off the line while it
is pushed (it turns, or slides away), the expert lines up again.

Every decision comes from the geometry of one observation (gripper, object and goal
positions), so the expert is **stateless** and vectorised over a batch: the evaluator can
call it on N envs at any step. It implements the goal policy protocol
``act(observation (N, 25), desired_goal (N, 3)) -> action (N, 4)`` with actions in
``[-1, 1]``; the gripper component is always 0 (it has no effect in Push).

FetchPush-v4 observation layout: grip_pos 0:3, object_pos 3:6, object_rel_pos 6:9,
gripper_state 9:11, object_rot 11:14, object_velp 14:17, object_velr 17:20,
grip_velp 20:23, gripper_vel 23:25. An action (dx, dy, dz, gripper) moves the mocap
target by 0.05 m per unit per step.

Measured with the defaults over 100 seeded episodes (seeds 0..99) of the env's own
50-step horizon: noise free, 100 of 100 end successful (``info["is_success"]`` on the
last step), the first success coming after 15.9 steps on average and 26 at most, so 50
steps leave room; with the default noise (action_noise_std 0.2), 99 of 100 (mean 17.9,
max 32); with 0.3, 90; with 0.5, 59. Measured by

    .venv/bin/python -m qprl_offline.families.fetchpush.expert --episodes 100 [--noise 0.3]
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, replace

import numpy as np

from qprl_offline.errors import QPRLError

STEP_SIZE = 0.05
"""Metres the mocap target moves per unit of action and step (Fetch's ``pos_ctrl *= 0.05``)."""
OBS_DIM = 25
"""Length of a FetchPush observation vector."""
_GRIP, _OBJECT = slice(0, 3), slice(3, 6)


@dataclass(frozen=True)
class FetchPushExpertConfig:
    """Settings of the scripted FetchPush expert (the recipe's ``controller`` block).

    Lengths are in metres; heights are relative to the object's centre.
    """

    gain: float = 20.0
    """Action per metre of position error before clipping to [-1, 1]; 20 = 1 / STEP_SIZE asks
    the mocap to close the whole error in one step."""
    push_gain: float = 6.0
    """The gain while pushing: lower than ``gain``, so that the push slows down as the object
    nears the goal and the object does not slide on past it once the fingers stop."""
    push_speed: float = 0.8
    """Largest action component while pushing (1 = 5 cm per step); a faster push knocks the
    object ahead of the fingers."""
    approach_offset: float = 0.055
    """How far behind the object's centre (on the object -> goal line) the gripper lines up
    before pushing: the object's half width (0.025) plus the fingers' (about 0.015) plus
    a margin."""
    approach_height: float = 0.07
    """Height above the object's centre at which the gripper travels to the line-up point,
    clearing the 5 cm cube and its fingers."""
    push_height: float = -0.005
    """Gripper height while lining up low and pushing; the fingers touch the table at about
    -0.008."""
    push_overshoot: float = 0.03
    """The push aims this far past the goal, so the object does not stop short of it."""
    goal_tolerance: float = 0.02
    """Object this close to the goal (in the table plane): the expert holds still."""
    position_tolerance: float = 0.015
    """Gripper this close (in the table plane) to the line-up point: it lowers itself there."""
    line_tolerance: float = 0.02
    """A low gripper behind the object pushes while its distance from the object -> goal line
    stays under this; further off it lines up again."""
    clearance: float = 0.06
    """A low gripper whose path to the line-up point passes this close to the object's
    centre rises to ``approach_height`` first, instead of sweeping the object away."""
    action_noise_std: float = 0.2
    """Std of the Gaussian noise added to (dx, dy, dz) before clipping (0 = noise free)."""
    random_episode_fraction: float = 0.1
    """Share of a dataset's episodes whose (dx, dy, dz) are uniform random in [-1, 1] instead of
    the expert's (coverage of states the expert never visits). Read by the collector; ``act``
    always acts as the expert."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not number or not np.isfinite(value):
                raise QPRLError(f"FetchPush expert setting {f.name} must be a finite number, got "
                                f"{value!r}.")
        positive = ("gain", "push_gain", "push_speed", "approach_offset", "approach_height",
                    "position_tolerance", "line_tolerance", "clearance")
        for name in positive:
            if getattr(self, name) <= 0:
                raise QPRLError(f"FetchPush expert setting {name} must be > 0, got "
                                f"{getattr(self, name)!r}.")
        for name in ("push_overshoot", "goal_tolerance", "action_noise_std"):
            if getattr(self, name) < 0:
                raise QPRLError(f"FetchPush expert setting {name} must be >= 0, got "
                                f"{getattr(self, name)!r}.")
        if not 0.0 <= self.random_episode_fraction <= 1.0:
            raise QPRLError("FetchPush expert setting random_episode_fraction must lie in "
                            f"[0, 1], got {self.random_episode_fraction!r}.")
        if self.push_height >= self.approach_height:
            raise QPRLError(f"FetchPush expert setting push_height ({self.push_height}) must be "
                            f"below approach_height ({self.approach_height}).")


class FetchPushExpert:
    """Line up behind the object, then push it through the goal; a goal policy for FetchPush."""

    def __init__(
        self, config: FetchPushExpertConfig | None = None, rng: np.random.Generator | None = None
    ) -> None:
        self.config = config or FetchPushExpertConfig()
        self.rng = rng if rng is not None else np.random.default_rng()

    def noise_free(self) -> FetchPushExpert:
        """The same controller without action noise (for evaluation and tests)."""
        return FetchPushExpert(replace(self.config, action_noise_std=0.0), rng=self.rng)

    def plan(
        self, observation: np.ndarray, desired_goal: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) gripper positions to steer to (NaN rows hold still: the object is at its goal)
        and (N,) whether each row is pushing (then ``push_gain`` and ``push_speed`` apply)."""
        cfg = self.config
        grip, obj = observation[:, _GRIP], observation[:, _OBJECT]
        to_goal = desired_goal[:, :2] - obj[:, :2]
        dist = np.sqrt(np.sum(to_goal**2, axis=1))
        # Unit push direction; +x for an object already on its goal (it is not pushed then).
        safe = np.maximum(dist, 1e-9)[:, None]
        u = np.where(dist[:, None] > 1e-9, to_goal / safe, np.array([1.0, 0.0]))
        rel = grip[:, :2] - obj[:, :2]
        along = rel[:, 0] * u[:, 0] + rel[:, 1] * u[:, 1]  # < 0: behind the object
        lateral = np.abs(rel[:, 0] * u[:, 1] - rel[:, 1] * u[:, 0])
        low_z = obj[:, 2] + cfg.push_height
        high_z = obj[:, 2] + cfg.approach_height
        # "Low" = nearer push height than approach height (at the object's level).
        low = grip[:, 2] < low_z + 0.5 * (cfg.approach_height - cfg.push_height)

        pushing = low & (along < 0) & (lateral < cfg.line_tolerance)
        # Push: onto the line at the gripper's own distance behind, moved to just past the goal.
        push_xy = obj[:, :2] + u * (along + dist + cfg.push_overshoot)[:, None]

        lineup_xy = obj[:, :2] - u * cfg.approach_offset
        at_lineup = np.sqrt(np.sum((grip[:, :2] - lineup_xy) ** 2, axis=1)) < (
            cfg.position_tolerance
        )
        blocked = low & (_segment_distance(obj[:, :2], grip[:, :2], lineup_xy) < cfg.clearance)

        target = np.empty_like(grip)
        # Default: travel to the line-up point at approach height.
        target[:, :2], target[:, 2] = lineup_xy, high_z
        # A low gripper with a clear path stays low (it is already behind the object).
        stay_low = low & ~blocked
        target[:, 2] = np.where(stay_low | at_lineup, low_z, target[:, 2])
        # A low gripper with the object in the way rises in place first.
        target[:, :2] = np.where((blocked & ~at_lineup)[:, None], grip[:, :2], target[:, :2])
        target[:, 2] = np.where(blocked & ~at_lineup, high_z, target[:, 2])
        target[:, :2] = np.where(pushing[:, None], push_xy, target[:, :2])
        target[:, 2] = np.where(pushing, low_z, target[:, 2])
        done = dist < cfg.goal_tolerance
        target[done] = np.nan
        return target, pushing & ~done

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Proportional step towards the target, plus Gaussian noise, clipped. Vectorised."""
        obs = np.asarray(observation, dtype=np.float64)
        goal = np.asarray(desired_goal, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM or goal.shape != (obs.shape[0], 3):
            raise QPRLError(
                f"FetchPushExpert.act expects observation (N, {OBS_DIM}) (FetchPush's layout) and "
                f"desired_goal (N, 3); got {obs.shape} and {goal.shape}."
            )
        target, pushing = self.plan(obs, goal)
        cfg = self.config
        error = target - obs[:, _GRIP]
        move = np.where(pushing[:, None], np.clip(cfg.push_gain * error, -cfg.push_speed,
                                                  cfg.push_speed), cfg.gain * error)
        move = np.where(np.isnan(move), 0.0, move)
        if cfg.action_noise_std > 0:
            move = move + self.rng.normal(0.0, cfg.action_noise_std, move.shape)
        action = np.zeros((len(obs), 4))
        action[:, :3] = np.minimum(np.maximum(move, -1.0), 1.0)
        return action


def _segment_distance(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance (N,) from each 2-D point to the segment start -> end."""
    seg = end - start
    length2 = np.sum(seg**2, axis=1)
    t = np.sum((point - start) * seg, axis=1) / np.maximum(length2, 1e-12)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    nearest = start + t[:, None] * seg
    return np.sqrt(np.sum((point - nearest) ** 2, axis=1))


# ----- measuring the expert ------------------------------------------------------------------


def success_rate(
    expert: FetchPushExpert,
    episodes: int,
    horizon: int = 50,
    env_id: str = "FetchPush-v4",
    first_seed: int = 0,
) -> dict[str, float]:
    """Run ``episodes`` seeded episodes (seeds first_seed, first_seed + 1, ...) in the real env.

    Returns the share successful on the last step (``final``), the share successful at any
    step (``any``) and the mean first-success step of the successful ones (``steps``).
    """
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    env = gym.make(env_id, max_episode_steps=horizon, disable_env_checker=True)
    final, ever, first = 0, 0, []
    for ep in range(episodes):
        obs, _ = env.reset(seed=first_seed + ep)
        hit = None
        for t in range(horizon):
            action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            obs, _, _, _, info = env.step(action.astype(np.float32))
            if hit is None and info["is_success"]:
                hit = t + 1
        final += bool(info["is_success"])
        if hit is not None:
            ever += 1
            first.append(hit)
    env.close()
    return {"final": final / episodes, "any": ever / episodes,
            "steps": float(np.mean(first)) if first else float("nan"),
            "max_steps": float(max(first)) if first else float("nan")}


def main(argv: list[str] | None = None) -> int:
    """Print the expert's measured success rates (noise free and noisy)."""
    parser = argparse.ArgumentParser(description="Measure the scripted FetchPush expert.")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--horizon", type=int, default=50)
    parser.add_argument("--noise", type=float, default=FetchPushExpertConfig.action_noise_std)
    args = parser.parse_args(argv)
    noisy = FetchPushExpert(FetchPushExpertConfig(action_noise_std=args.noise),
                            rng=np.random.default_rng(0))
    for name, expert in (("noise free", noisy.noise_free()), (f"noise {args.noise}", noisy)):
        r = success_rate(expert, args.episodes, args.horizon)
        print(f"{name}: final {r['final']:.2f}, any {r['any']:.2f}, first success after "
              f"{r['steps']:.1f} steps (max {r['max_steps']:.0f}) over {args.episodes} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
