"""A scripted energy-pumping MountainCar expert, for both action spaces.

The car's engine is too weak to drive up either hill, so the expert pumps energy: it pushes
in the direction the car moves (each push along the motion adds energy; at rest, the way
gravity will start it), and coasts once the car heads for the target with enough energy to
get there, i.e. when the energy E = v^2 / 2 + V(x) (``track.energy``) exceeds the highest V
between the car and the target by a margin (a target downhill needs only the motion).
Moving away from the target with so much energy that it would nearly run into the wall on
that side, it coasts; above the right crest's level it brakes (past the crest the env keeps
the car pressed against the right wall; the left wall only stops it). Success needs only
passing within the goal radius (``goals``), so no target needs a slow arrival: coasting in
is the settle.

Pumping along all the motion pushes uphill on the climbs. Under the appendix's asymmetric
cost (``costs``: 1 a step uphill, 0.1 downhill) the same energy comes far cheaper from
pushes on the descents alone, where the car is also faster, so each push adds more: the
``descent_only`` expert coasts on the climbs. It is slower (312 steps against 133 from the
valley bottom to MountainCar-v0's flag) and about five times cheaper there (12 against 62),
while under the symmetric cost the two cost about the same (54 and 52).

It is **stateless** and vectorised: ``act(observation (N, 2), desired_goal (N, 1))``
returns Discrete indices (N,) int64 (0 push left, 1 none, 2 push right) for MountainCar-v0,
or forces (N, 1) in [-1, 1] for MountainCarContinuous-v0. Noise is D4RL style: with
probability ``random_action_prob`` an action is replaced by a uniformly random one, and
continuous forces get Gaussian noise of std ``action_noise_std``.

Measured with ``python -m qprl_offline.families.mountaincar.rollout``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.families.mountaincar.track import (
    GRAVITY,
    MIN_POSITION,
    RIGHT_CREST,
    energy,
    highest_between,
    potential_energy,
    slope,
)


@dataclass(frozen=True)
class MountainCarExpertConfig:
    """Settings of the energy-pumping expert (the recipe's ``controller`` block)."""

    energy_margin: float = 0.05
    """Coast once the energy exceeds what the target needs by this much, in units of the
    track's height h = sin(3 x) (the integrator loses a little energy while coasting)."""
    random_action_prob: float = 0.2
    """Probability that an action is replaced by a uniformly random one (D4RL's epsilon)."""
    action_noise_std: float = 0.5
    """Gaussian noise on the continuous force (MountainCarContinuous-v0 only)."""
    descent_only_fraction: float = 0.0
    """Share of the collected goal segments in which the expert pumps only on descents
    (``descent_only``), so that the data shows both ways of pumping."""

    def __post_init__(self) -> None:
        for name in ("energy_margin", "random_action_prob", "action_noise_std",
                     "descent_only_fraction"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise QPRLError(f"MountainCar expert {name} must be a number >= 0, got "
                                f"{value!r}.")
        for name in ("random_action_prob", "descent_only_fraction"):
            if getattr(self, name) > 1:
                raise QPRLError(f"MountainCar expert {name} is a probability, in [0, 1]; got "
                                f"{getattr(self, name)}.")


class MountainCarExpert:
    """Energy pumping towards a target position (rules in the module docstring); with
    ``descent_only`` it pumps only where the push points downhill."""

    def __init__(self, config: MountainCarExpertConfig | None = None, *, discrete: bool,
                 descent_only: bool = False, rng: np.random.Generator | None = None) -> None:
        self.config = config or MountainCarExpertConfig()
        self.discrete = bool(discrete)
        self.descent_only = bool(descent_only)
        self.rng = rng if rng is not None else np.random.default_rng()

    def noise_free(self) -> MountainCarExpert:
        """The same expert without noise (C* references, reference returns)."""
        clean = dataclasses.replace(self.config, random_action_prob=0.0, action_noise_std=0.0)
        return MountainCarExpert(clean, discrete=self.discrete, descent_only=self.descent_only)

    def other_pumping(self) -> MountainCarExpert:
        """The same expert pumping the other way (descents only <-> along all the motion),
        sharing this one's noise generator."""
        return MountainCarExpert(self.config, discrete=self.discrete,
                                 descent_only=not self.descent_only, rng=self.rng)

    def push(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """The noise-free push direction (N,) in {-1, 0, 1}."""
        obs = np.asarray(observation, dtype=np.float64)
        goal = np.asarray(desired_goal, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != 2 or goal.shape != (len(obs), 1):
            raise QPRLError(f"MountainCarExpert.act expects observation (N, 2) [position, "
                            f"velocity] and desired_goal (N, 1); got {obs.shape} and "
                            f"{goal.shape}.")
        x, v, target = obs[:, 0], obs[:, 1], goal[:, 0]
        margin = self.config.energy_margin * GRAVITY / 3.0
        toward = np.sign(target - x)
        # At rest, the car is heading the way gravity will start it (downhill).
        heading = np.where(v != 0, np.sign(v), -np.sign(slope(x)))
        e = energy(x, v)
        need = highest_between(x, target)
        # Nothing ahead is higher than the car (a target downhill): any motion gets there.
        arrive = (heading == toward) & ((e >= need + margin) | (need <= potential_energy(x)))
        # Heading away: pump until the car would nearly reach the wall on that side, then
        # coast; over the right crest's level, brake (the left wall only stops the car).
        away = (heading != 0) & (heading != toward)
        wall = np.where(heading > 0, potential_energy(RIGHT_CREST),
                        potential_energy(MIN_POSITION))
        brake = away & (heading > 0) & (e >= wall - margin)
        hold = away & (e >= wall - 2 * margin)
        u = np.where(heading != 0, heading, toward)
        if self.descent_only:  # coast on the climbs of the valley; a car at rest sets off
            climb = (u * slope(x) > 0) & (v != 0) & (x < RIGHT_CREST)
            u = np.where(climb, 0.0, u)
        u = np.where(hold | arrive, 0.0, u)
        return np.where(brake, -1.0, u)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Actions for a batch: indices (N,) int64, or forces (N, 1) in [-1, 1]."""
        u = self.push(observation, desired_goal)
        cfg = self.config
        if not self.discrete and cfg.action_noise_std > 0:
            u = np.clip(u + self.rng.normal(0.0, cfg.action_noise_std, u.shape), -1.0, 1.0)
        if cfg.random_action_prob > 0:
            swap = self.rng.random(u.shape) < cfg.random_action_prob
            random = (self.rng.integers(-1, 2, u.shape).astype(np.float64) if self.discrete
                      else self.rng.uniform(-1.0, 1.0, u.shape))
            u = np.where(swap, random, u)
        if self.discrete:
            return (np.rint(u) + 1).astype(np.int64)
        return u[:, None]
