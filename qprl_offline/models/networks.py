"""Plain building blocks shared by every learner: MLPs, the state encoder, latent dynamics,
actors and goal critics (an ensemble Q(s, a, g), a tanh-squashed Gaussian actor for SAC).

Kept free of any loss or training logic so the baselines can reuse them as they are.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from qprl_offline.models.actions import BOX, DISCRETE, ActionSpace

ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "gelu": nn.GELU, "silu": nn.SiLU}


def mlp(
    in_dim: int,
    out_dim: int,
    hidden: Sequence[int],
    *,
    activation: str = "relu",
    layer_norm: bool = False,
    last_layer_scale: float = 1.0,
    last_bias: bool = True,
) -> nn.Sequential:
    """Linear layers with an activation (and optional LayerNorm) between them, none after the last.

    Weights use Glorot-uniform init and zero biases, as QRL and OGBench do; a small
    ``last_layer_scale`` makes the output nearly 0 at init, which a residual block wants so that
    it starts close to the identity (not exactly 0: a zero last layer would give the layers below
    it no gradient on the first step). ``last_bias=False`` drops an output bias that the loss
    cannot see (a potential only ever enters as a difference).
    """
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; choose from {sorted(ACTIVATIONS)}")
    layers: list[nn.Module] = []
    width = in_dim
    for size in hidden:
        layers.append(nn.Linear(width, size))
        if layer_norm:
            layers.append(nn.LayerNorm(size))
        layers.append(ACTIVATIONS[activation]())
        width = size
    layers.append(nn.Linear(width, out_dim, bias=last_bias))
    for layer in layers:
        if isinstance(layer, nn.Linear):
            nn.init.xavier_uniform_(layer.weight)
            if layer.bias is not None:
                nn.init.zeros_(layer.bias)
    last = layers[-1]
    assert isinstance(last, nn.Linear)
    with torch.no_grad():
        last.weight.mul_(last_layer_scale)
    return nn.Sequential(*layers)


class Normalizer(nn.Module):
    """Standardises observations with dataset statistics kept as buffers (saved in checkpoints)."""

    def __init__(self, mean: Sequence[float] | torch.Tensor, std: Sequence[float] | torch.Tensor):
        super().__init__()
        mean_t = torch.as_tensor(mean, dtype=torch.float32).flatten()
        std_t = torch.as_tensor(std, dtype=torch.float32).flatten()
        if mean_t.shape != std_t.shape:
            raise ValueError(
                f"obs_mean {tuple(mean_t.shape)} and obs_std {tuple(std_t.shape)} differ"
            )
        # A constant dimension (std 0) must not blow up to inf.
        self.register_buffer("mean", mean_t)
        self.register_buffer("inv_std", 1.0 / std_t.clamp_min(1e-6))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) * self.inv_std


class Encoder(nn.Module):
    """``f: s -> z``: an MLP on standardised observations."""

    def __init__(
        self,
        obs_mean: Sequence[float] | torch.Tensor,
        obs_std: Sequence[float] | torch.Tensor,
        latent_dim: int,
        hidden: Sequence[int],
        *,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.normalizer = Normalizer(obs_mean, obs_std)
        self.obs_dim = int(self.normalizer.mean.numel())
        self.latent_dim = latent_dim
        self.net = mlp(
            self.obs_dim, latent_dim, hidden, activation=activation, layer_norm=layer_norm
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(self.normalizer(obs))


class LatentTransition(nn.Module):
    """``T(z, a) = z + MLP([z, a])``: residual, near zero at init so T starts near the identity."""

    def __init__(
        self,
        latent_dim: int,
        action_dim: int,
        hidden: Sequence[int],
        *,
        activation: str = "relu",
        layer_norm: bool = False,
        residual_init_scale: float = 0.01,
    ):
        super().__init__()
        self.net = mlp(
            latent_dim + action_dim,
            latent_dim,
            hidden,
            activation=activation,
            layer_norm=layer_norm,
            last_layer_scale=residual_init_scale,
        )

    def forward(self, z: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        if z.shape[:-1] != action.shape[:-1]:
            shape = torch.broadcast_shapes(z.shape[:-1], action.shape[:-1])
            z = z.expand(*shape, z.shape[-1])
            action = action.expand(*shape, action.shape[-1])
        return z + self.net(torch.cat([z, action], dim=-1))


class GoalActor(nn.Module):
    """Goal-conditioned policy ``pi(s, g) = squash(MLP([s_norm, g_norm[goal_dims]]))``.

    ``squash`` is tanh for box actions (a deterministic action) and softmax for discrete ones
    (the action distribution, a point on the simplex; see ``models.actions``). Goals are
    lifted goal *states*; only their goal dimensions carry information (the rest is the
    dataset's template), so only those are fed in.
    """

    def __init__(
        self,
        obs_mean: Sequence[float] | torch.Tensor,
        obs_std: Sequence[float] | torch.Tensor,
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        activation: str = "relu",
        layer_norm: bool = False,
        discrete: bool = False,
    ):
        super().__init__()
        self.space = ActionSpace(DISCRETE if discrete else BOX, int(action_dim))
        self.normalizer = Normalizer(obs_mean, obs_std)
        obs_dim = int(self.normalizer.mean.numel())
        self.register_buffer("goal_dims", torch.as_tensor(list(goal_dims), dtype=torch.long))
        self.net = mlp(
            obs_dim + len(goal_dims),
            action_dim,
            hidden,
            activation=activation,
            layer_norm=layer_norm,
        )

    def raw(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        """The network's output before the squash (a discrete actor's logits)."""
        goal = self.normalizer(goal_state).index_select(-1, self.goal_dims)
        return self.net(torch.cat([self.normalizer(obs), goal], dim=-1))

    def forward(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.space.squash(self.raw(obs, goal_state))


class GoalFeatures(nn.Module):
    """``[s_norm, g_norm[goal_dims]]``: the inputs every goal-conditioned MLP takes.

    Goals are lifted goal *states*; only their goal dims carry information (the rest is the
    dataset's template), so only those are fed in.
    """

    def __init__(
        self, obs_mean: Sequence[float], obs_std: Sequence[float], goal_dims: Sequence[int]
    ):
        super().__init__()
        self.normalizer = Normalizer(obs_mean, obs_std)
        self.register_buffer("goal_dims", torch.as_tensor(list(goal_dims), dtype=torch.long))
        self.obs_dim = int(self.normalizer.mean.numel())
        self.out_dim = self.obs_dim + len(goal_dims)

    def goal(self, goal_state: torch.Tensor) -> torch.Tensor:
        return self.normalizer(goal_state).index_select(-1, self.goal_dims)

    def forward(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.normalizer(obs), self.goal(goal_state)], dim=-1)


class GoalCritic(nn.Module):
    """An ensemble of ``Q_e(s, a, g) = MLP_e([s_norm, a, g_norm[goal_dims]])``; returns (E, B)."""

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        ensemble: int = 2,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.features = GoalFeatures(obs_mean, obs_std, goal_dims)
        self.members = nn.ModuleList(
            mlp(
                self.features.out_dim + action_dim,
                1,
                hidden,
                activation=activation,
                layer_norm=layer_norm,
            )
            for _ in range(ensemble)
        )

    def forward(
        self, obs: torch.Tensor, action: torch.Tensor, goal_state: torch.Tensor
    ) -> torch.Tensor:
        x = torch.cat([self.features(obs, goal_state), action], dim=-1)
        return torch.stack([m(x).squeeze(-1) for m in self.members])


class SquashedGaussianGoalActor(nn.Module):
    """``a = tanh(mu + sigma * eps)`` with ``mu, log sigma = MLP([s_norm, g_norm[goal_dims]])``.

    ``forward`` gives the mode ``tanh(mu)`` (what ``act`` uses); ``sample`` takes the standard
    normal noise as an argument, so sampling stays a pure function of its inputs.
    """

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.features = GoalFeatures(obs_mean, obs_std, goal_dims)
        self.action_dim = int(action_dim)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)
        self.net = mlp(
            self.features.out_dim,
            2 * action_dim,
            hidden,
            activation=activation,
            layer_norm=layer_norm,
        )

    def distribution(
        self, obs: torch.Tensor, goal_state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        mu, raw = self.net(self.features(obs, goal_state)).chunk(2, dim=-1)
        # A smooth squash of log sigma into [min, max] keeps the gradient alive at the bounds.
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (
            torch.tanh(raw) + 1.0
        )
        return mu, log_std

    def forward(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.distribution(obs, goal_state)[0])

    def sample(
        self, obs: torch.Tensor, goal_state: torch.Tensor, noise: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(action, log_prob, mode) for standard normal ``noise`` of shape (B, action_dim)."""
        mu, log_std = self.distribution(obs, goal_state)
        u = mu + log_std.exp() * noise
        # log N(u; mu, sigma) - log(1 - tanh(u)^2), the latter as 2 (log 2 - u - softplus(-2u)).
        log_prob = (
            -0.5 * noise.square()
            - log_std
            - 0.5 * np.log(2 * np.pi)
            - 2.0 * (np.log(2.0) - u - F.softplus(-2.0 * u))
        ).sum(-1)
        return torch.tanh(u), log_prob, torch.tanh(mu)


class CategoricalGoalActor(GoalActor):
    """A discrete goal-conditioned policy for SAC: ``pi(. | s, g) = softmax(MLP(...))``.

    ``sample`` has the signature of ``SquashedGaussianGoalActor.sample`` but returns
    expectations instead of a draw: (the distribution, ``E_pi[log pi]`` = minus its entropy,
    the distribution). With the critic's value taken in expectation over the distribution
    (``ActionSpace.expected``), SAC's soft value ``E[Q] - alpha E[log pi]`` and its actor and
    temperature losses are then the exact discrete-SAC ones (Christodoulou 2019), with no
    sampling noise; ``noise`` is accepted and ignored.
    """

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__(obs_mean, obs_std, goal_dims, action_dim, hidden,
                         activation=activation, layer_norm=layer_norm, discrete=True)

    def sample(
        self, obs: torch.Tensor, goal_state: torch.Tensor, noise: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        log_p = torch.log_softmax(self.raw(obs, goal_state), dim=-1)
        probs = log_p.exp()
        return probs, (probs * log_p).sum(-1), probs
