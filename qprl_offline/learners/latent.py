"""What QRL and QPRL share: a latent critic ``d`` over encoded states, read out in cost units.

Both encode states once (``z = f(s)``), predict successors with a latent transition
``T(z, a)``, measure distances with a quasimetric head and train a deterministic actor
through ``T``. Their network configs share these parts (:class:`LatentNetworkConfig`), and
:class:`LatentGoalLearner` gives both the numpy ``distance`` the evaluator's diagnostics use.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import GoalLearner
from qprl_offline.models.actions import ActionSpace
from qprl_offline.models.networks import Encoder, GoalActor, LatentTransition
from qprl_offline.models.quasimetric import QuasimetricHead


@dataclass(frozen=True)
class LatentNetworkConfig:
    """Sizes and kinds of the networks of a latent quasimetric learner."""

    latent_dim: int = 128
    """Width of the encoder output z = f(s), shared by T and the distance heads."""
    encoder_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the encoder MLP."""
    transition_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the residual latent transition T(z, a)."""
    head: str = "iqe"
    """Distance head: 'iqe' or 'mrn' (quasimetrics; QPRL also takes 'metric', its ablation)."""
    head_dim: int = 128
    """Width of the head's projection (the quasimetric's input)."""
    head_components: int = 16
    """IQE components; each takes head_dim / head_components coordinates."""
    head_hidden: tuple[int, ...] = (256,)
    """Hidden widths of the head's projector MLP."""
    head_maxmean: float = 0.25
    """Initial weight of max (vs mean) in IQE's learned max-mean reduction."""
    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the actor MLP."""
    activation: str = "relu"
    """Activation of every MLP: relu, gelu or silu."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer (OGBench uses it; costs ~15% speed on CPU)."""

    def mlp_kwargs(self) -> dict[str, Any]:
        return {"activation": self.activation, "layer_norm": self.layer_norm}

    def encoder(self, spec: Mapping[str, Any]) -> Encoder:
        return Encoder(spec["obs_mean"], spec["obs_std"], self.latent_dim, self.encoder_hidden,
                       **self.mlp_kwargs())

    def transition(self, spec: Mapping[str, Any]) -> LatentTransition:
        return LatentTransition(self.latent_dim, spec["action_dim"], self.transition_hidden,
                                **self.mlp_kwargs())

    def distance_head(self) -> QuasimetricHead:
        return QuasimetricHead(self.latent_dim, kind=self.head, dim=self.head_dim,
                               components=self.head_components, hidden=self.head_hidden,
                               maxmean_init=self.head_maxmean, **self.mlp_kwargs())

    def actor(self, spec: Mapping[str, Any]) -> GoalActor:
        return GoalActor(spec["obs_mean"], spec["obs_std"], spec["goal_dims"],
                         spec["action_dim"], self.actor_hidden, **self.mlp_kwargs(),
                         discrete=ActionSpace.from_spec(spec).discrete)


class LatentGoalLearner(GoalLearner):
    """A GoalLearner with an ``encoder`` and a latent distance (QRL, QPRL)."""

    encoder: nn.Module

    def critic_modules(self) -> list[nn.Module]:
        """The modules the critic loss trains (frozen on the actor's path)."""
        raise NotImplementedError

    def latent_distance(self, z_s: torch.Tensor, z_g: torch.Tensor) -> torch.Tensor:
        """d in latent space (scaled cost units), broadcasting."""
        raise NotImplementedError

    def goal_code(self, z: torch.Tensor) -> torch.Tensor:
        """What ``code_distance`` needs of an encoded state, at either end of ``d`` (planners
        cache them)."""
        raise NotImplementedError

    def code_distance(self, sources: torch.Tensor, codes: torch.Tensor) -> torch.Tensor:
        """d from coded states to coded goals, broadcasting (scaled cost units)."""
        raise NotImplementedError

    def policy_actions(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        """The actor's actions, or with ``actor.act_by: model`` the one-hot vectors of
        argmin_a d(T(f(s), a) -> f(g)) over a discrete space's actions."""
        if self.config.actor.act_by == "actor":  # type: ignore[attr-defined]
            return self.actor(obs, goal_state)  # type: ignore[attr-defined]
        n, k = obs.shape[0], self.action_space.dim
        every = torch.eye(k, dtype=obs.dtype, device=obs.device)
        z_hat = self.transition(  # type: ignore[attr-defined]
            self.encoder(obs).unsqueeze(1).expand(n, k, -1), every.expand(n, k, k))
        d = self.latent_distance(z_hat, self.encoder(goal_state).unsqueeze(1))
        return every[d.argmin(1)]

    def check_act_by(self) -> None:
        """``actor.act_by`` is 'actor' or, on a discrete space, 'model'."""
        act_by = self.config.actor.act_by  # type: ignore[attr-defined]
        if act_by not in ("actor", "model"):
            raise QPRLError(f"Invalid {self.display_name} config: actor.act_by must be 'actor' "
                            f"or 'model', got {act_by!r}.")
        if act_by == "model" and not self.action_space.discrete:
            raise QPRLError(f"Invalid {self.display_name} config: actor.act_by 'model' picks "
                            "among a discrete space's actions, but this data's actions are "
                            "continuous; use 'actor'.")

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(array, dtype=np.float32), device=self.device)

    @torch.no_grad()
    def distance(self, observations: np.ndarray, goal_states: np.ndarray) -> np.ndarray:
        """d(s, g) in cost units for (N, obs_dim) states and (N, obs_dim) goal states."""
        d = self.latent_distance(self.encoder(self._tensor(observations)),
                                 self.encoder(self._tensor(goal_states)))
        return (d / self.cost_scale).cpu().numpy()

    @torch.no_grad()
    def goal_codes(self, states: np.ndarray) -> torch.Tensor:
        """Codes of (N, obs_dim) states, goals or not, for ``distances_between_codes``: a
        state's code serves at either end of ``d``, so a planner encodes each state once."""
        return self.goal_code(self.encoder(self._tensor(states)))

    @torch.no_grad()
    def distances_between_codes(self, sources: torch.Tensor, codes: torch.Tensor,
                                paired: bool = False) -> np.ndarray:
        """(B, N) d(s_b, g_n) in cost units from B coded states to N coded goals, or with
        ``paired`` the (N,) d(s_n, g_n) of N aligned pairs: no encoder pass, only the
        distance head."""
        d = (self.code_distance(sources, codes) if paired else
             self.code_distance(sources.unsqueeze(1), codes.unsqueeze(0)))
        return (d / self.cost_scale).cpu().numpy()
