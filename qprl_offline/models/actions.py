"""Continuous and discrete action spaces behind one vector form, so no learner is copied per
action type.

Every learner works on action *vectors* of size ``dim``: a Box action as it is, a Discrete
action as its one-hot vector. Logged integer actions are one-hot encoded once, where the data
module reads them; an actor's output is squashed into the space (tanh into the box, softmax
onto the simplex, so a discrete actor's output is a distribution whose mean successor the
transition model and the critics can take a gradient through); behaviour cloning is the
squared error in the box and the cross-entropy of the logged action on the simplex; and
acting turns a vector back into what the env takes (clipped floats, or the argmax index).

The space is stored in the data spec as ``{"type": "box"}`` or ``{"type": "discrete",
"n": N}`` (with ``action_dim`` N); specs without the key are Box specs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from qprl_offline.errors import QPRLError

BOX = "box"
DISCRETE = "discrete"


@dataclass(frozen=True)
class ActionSpace:
    """The action space a learner acts in: ``kind`` ``"box"`` (in [-1, 1]^dim) or
    ``"discrete"`` (``dim`` actions, vectors on the simplex)."""

    kind: str
    dim: int

    def __post_init__(self) -> None:
        if self.kind not in (BOX, DISCRETE):
            raise QPRLError(f"Unknown action space type {self.kind!r}; it is 'box' or "
                            "'discrete'.")
        if isinstance(self.dim, bool) or not isinstance(self.dim, int) or self.dim < 1:
            raise QPRLError(f"An action space needs at least one dimension, got {self.dim!r}.")
        if self.kind == DISCRETE and self.dim < 2:
            raise QPRLError(f"A discrete action space needs at least 2 actions, got {self.dim}.")

    @property
    def discrete(self) -> bool:
        return self.kind == DISCRETE

    # ----- construction and storage ---------------------------------------------------

    @classmethod
    def from_gym(cls, space: Any, what: str = "the env") -> ActionSpace:
        """A gymnasium Box or Discrete space; anything else is refused with the reason."""
        import gymnasium as gym

        if isinstance(space, gym.spaces.Discrete):
            if int(space.start) != 0:
                raise QPRLError(f"{what} has actions {space} starting at {space.start}; "
                                "qprl-offline reads Discrete spaces that start at 0.")
            return cls(DISCRETE, int(space.n))
        if isinstance(space, gym.spaces.Box):
            return cls(BOX, int(np.prod(space.shape)))
        raise QPRLError(f"{what} has action space {space}; qprl-offline learners act in a Box "
                        "(continuous) or a Discrete space.")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any]) -> ActionSpace:
        """The space a data spec records (``action_space``; a Box of ``action_dim`` without)."""
        stored = spec.get("action_space") or {"type": BOX}
        kind = stored.get("type", BOX)
        dim = int(stored["n"]) if kind == DISCRETE else int(spec["action_dim"])
        if kind == DISCRETE and dim != int(spec["action_dim"]):
            raise QPRLError(f"Invalid data spec: a discrete space of {dim} actions needs "
                            f"action_dim {dim}, got {spec['action_dim']}.")
        return cls(kind, dim)

    def describe(self) -> dict[str, Any]:
        """The spec's ``action_space`` entry."""
        return {"type": DISCRETE, "n": self.dim} if self.discrete else {"type": BOX}

    # ----- numpy: data and env ----------------------------------------------------------

    def encode(self, actions: np.ndarray, what: str = "actions") -> np.ndarray:
        """Logged env actions (T,) or (T, ...) -> float32 vectors (T, dim); a discrete action
        becomes its one-hot vector, after checking it is a whole number in range."""
        arr = np.asarray(actions)
        if not self.discrete:
            return arr.astype(np.float32).reshape(len(arr), -1)
        flat = arr.reshape(len(arr), -1)
        if flat.shape[1] != 1:
            raise QPRLError(f"{what}: a discrete action space needs one action index per step, "
                            f"got rows of {flat.shape[1]} values.")
        index = flat[:, 0]
        whole = np.isfinite(index) & (index == np.round(index)) if index.dtype.kind == "f" \
            else np.ones(len(index), dtype=bool)
        valid = whole & (index >= 0) & (index < self.dim)
        if not valid.all():
            bad = int(np.argwhere(~valid)[0, 0])
            raise QPRLError(f"{what}: step {bad} holds action {index[bad]!r}, which is not one "
                            f"of the {self.dim} discrete actions 0..{self.dim - 1}.")
        out = np.zeros((len(index), self.dim), dtype=np.float32)
        out[np.arange(len(index)), index.astype(np.int64)] = 1.0
        return out

    def to_env(self, vectors: np.ndarray, temperature: float = 0.0,
               rng: np.random.Generator | None = None) -> np.ndarray:
        """Action vectors (..., dim) -> env actions: clipped to [-1, 1] (Box), or for Discrete
        (int64 of shape (...)) the index of the largest entry, or with ``temperature`` > 0 an
        index drawn from the vector as a distribution sharpened to ``p^(1/temperature)``
        (1: the actor's own distribution; towards 0: greedy)."""
        vectors = np.asarray(vectors)
        if not self.discrete:
            return np.clip(vectors, -1.0, 1.0)  # in the caller's precision
        if temperature <= 0.0:
            return vectors.argmax(axis=-1).astype(np.int64)
        if rng is None:
            raise QPRLError("Sampling discrete actions needs a random generator (rng).")
        flat = np.clip(vectors.reshape(-1, self.dim).astype(np.float64), 0.0, None)
        logits = np.log(np.maximum(flat, 1e-300)) / temperature
        p = np.exp(logits - logits.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        draws = (p.cumsum(axis=1) < rng.random((len(p), 1))).sum(axis=1)
        return np.minimum(draws, self.dim - 1).reshape(vectors.shape[:-1]).astype(np.int64)

    def sample(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """Uniformly random action vectors (*shape, dim): uniform in the box, or one-hot
        vectors of uniformly drawn actions."""
        if not self.discrete:
            return rng.uniform(-1.0, 1.0, (*shape, self.dim))
        return np.eye(self.dim, dtype=np.float32)[rng.integers(0, self.dim, shape)]

    def sample_env(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` uniformly random env actions (a random policy's)."""
        return self.to_env(self.sample(rng, (count,)))

    # ----- torch: actors and losses -----------------------------------------------------

    def squash(self, raw: torch.Tensor) -> torch.Tensor:
        """An actor network's raw output (..., dim) -> an action vector: tanh into the box,
        or softmax onto the simplex (the action distribution)."""
        return torch.softmax(raw, dim=-1) if self.discrete else torch.tanh(raw)

    def expected(self, value_of: Callable[[torch.Tensor], torch.Tensor],
                 actions_pi: torch.Tensor) -> torch.Tensor:
        """A value of the policy's action: ``value_of(actions_pi)`` for box actions; for
        discrete ones its expectation under the policy, ``sum_k pi_k value_of(e_k)``, which is
        exact where the value was only trained on one-hot actions (a critic's Q, a distance
        through the transition model) and keeps the gradient to every probability.
        ``value_of`` maps action vectors (B, dim) to values (..., B)."""
        if not self.discrete:
            return value_of(actions_pi)
        eye = torch.eye(self.dim, dtype=actions_pi.dtype, device=actions_pi.device)
        values = torch.stack(
            [value_of(eye[k].expand_as(actions_pi)) for k in range(self.dim)], dim=-1)
        return (values * actions_pi).sum(-1)


BOX_DEFAULT: Mapping[str, Any] = {"type": BOX}
"""The ``action_space`` of a spec written before discrete actions (a Box)."""
