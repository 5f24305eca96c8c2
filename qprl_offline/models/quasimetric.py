"""Residual heads ``Psi(z_s -> z_g) >= 0`` that are quasimetrics by construction.

Every head first maps latents through a shared projector MLP and then applies a fixed
quasimetric to the projections, so ``Psi(x, x) = 0`` and the triangle inequality hold for
*every* input, not only after training:

* ``iqe``: Interval Quasimetric Embedding (Wang & Isola, 2022). The projection is split into
  ``components`` groups of ``dim // components`` coordinates; group ``k`` of ``Psi(x -> y)`` is the
  length of the union of the intervals ``[x_i, y_i]`` (empty where ``x_i >= y_i``); groups are
  combined by a learned convex mix of max and mean.
* ``mrn``: Metric Residual Network with the IQE paper's fix: a Euclidean distance on half of the
  projection plus ``max_j relu(x_j - y_j)`` on the other half.
* ``metric``: a plain Euclidean distance, symmetric on purpose (the "metric instead of
  quasimetric" ablation).

``project`` and ``distance`` are separate so that a batch of latents is projected once and
reused for every pair it takes part in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from qprl_offline.models.networks import mlp

HEAD_KINDS = ("iqe", "mrn", "metric")


_LOOP_FROM = 1 << 14
"""Interval endpoints from which a no-grad call sums the union position by position (more,
smaller ops: slower on a handful of pairs, several times faster on a planner's blocks)."""


class _IntervalUnionLength(torch.autograd.Function):
    """Length of the union of intervals ``[x_i, y_i]`` along the last dim, with an exact backward.

    Forward: sort the intervals by start; the part of interval ``i`` not already covered by the
    ones starting before it is ``[max(x_i, M_{i-1}), M_i]`` with ``M`` the running max of ends,
    so the union is ``sum_i (M_i - max(x_i, M_{i-1}))``. Backward: the union length moves with the
    start of every union segment (-1) and with the end of every segment (+1), and with nothing
    else; computing those indicators in the forward avoids autograd through sort and cummax.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:  # type: ignore[override]
        # The order depends on the starts alone: sort them before broadcasting, so that one
        # state against N goals (a planner's distance matrix) sorts once, not N times.
        starts_sorted, order = x.sort(dim=-1)
        shape = x.shape if x.shape == y.shape else torch.broadcast_shapes(x.shape, y.shape)
        # ctx None: called directly, outside autograd, by a caller that needs no gradient.
        grad = ctx is not None and (ctx.needs_input_grad[0] or ctx.needs_input_grad[1])
        if not grad and math.prod(shape) >= _LOOP_FROM:
            return _sorted_union_length(starts_sorted, y, order, shape)
        order = order.expand(shape)
        x, y = x.expand(shape), y.expand(shape)
        starts_sorted = starts_sorted.expand(shape)
        valid = x < y
        ends = torch.where(valid, y, x)  # an empty interval becomes a point
        ends_sorted = ends.gather(-1, order)
        valid_sorted = valid.gather(-1, order)
        run_max, run_arg = ends_sorted.cummax(dim=-1)
        prev = torch.cat([starts_sorted[..., :1], run_max[..., :-1]], dim=-1)
        covered_from = torch.maximum(starts_sorted, prev)
        union = (run_max - covered_from).sum(-1)
        if not grad:
            return union

        # Sorted position i opens a new segment if it starts past everything before it.
        opens = starts_sorted > prev
        opens[..., 0] = True
        grad_start = -(opens & valid_sorted).to(x.dtype)
        # A segment closes before the next opening (or at the end); its end is the interval
        # holding the running max there.
        closes = torch.cat([opens[..., 1:], torch.ones_like(opens[..., :1])], dim=-1)
        closes_valid = closes & valid_sorted.gather(-1, run_arg)
        grad_end = torch.zeros_like(grad_start).scatter_add_(
            -1, run_arg, closes_valid.to(x.dtype)
        )
        ctx.save_for_backward(order, grad_start, grad_end)
        return union

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):  # type: ignore[override]
        order, grad_start, grad_end = ctx.saved_tensors
        g = grad_out.unsqueeze(-1)
        gx = torch.empty_like(grad_start).scatter_(-1, order, grad_start * g)
        gy = torch.empty_like(grad_end).scatter_(-1, order, grad_end * g)
        return gx, gy


def _sorted_union_length(starts: torch.Tensor, y: torch.Tensor, order: torch.Tensor,
                         shape: torch.Size) -> torch.Tensor:
    """The union length without a gradient, from starts already sorted (``order``).

    Between consecutive sorted starts the union covers ``[x_(i), min(M_i, x_(i+1))]`` and
    after the last one ``[x_(m), M_m]`` (``M`` the running max of ends), so the union is
    ``sum_{i<m} min(M_i, x_(i+1)) + M_m - sum_i x_i``: three in-place passes per sorted
    position, each over one strided slice. Several times faster than ``cummax`` over a short
    last dim."""
    if _is_outer(starts, y):
        # B sources (B, 1, c, k) against J goals (1, J, c, k), a planner's block: take each
        # source's order from the goals laid out as (c, k, J), whole rows of J at a time.
        # Gathering through both broadcasts instead was most of a Giant graph's build.
        rows = y[0].permute(1, 2, 0).contiguous()
        component = torch.arange(rows.shape[0], device=y.device)[:, None]
        ends = rows[component, order[:, 0]]  # (B, c, k, J)
        covered = _covered(ends, starts[:, 0, :, :, None], dim=2)  # (B, c, J)
        return covered.sub_(starts[:, 0].sum(-1, keepdim=True)).transpose(1, 2)
    lead = (shape[-1], *shape[:-1])
    ends = y.movedim(-1, 0).expand(lead).gather(0, order.movedim(-1, 0).expand(lead))
    return _covered(ends, starts.movedim(-1, 0).contiguous(), dim=0).sub_(starts.sum(-1))


def _is_outer(starts: torch.Tensor, y: torch.Tensor) -> bool:
    """Sources (B, 1, c, k) against goals (1, J, c, k): every pair, a planner's block."""
    return (starts.dim() == y.dim() == 4 and starts.shape[1] == 1 and y.shape[0] == 1
            and starts.shape[2:] == y.shape[2:])


def _covered(ends: torch.Tensor, sorted_starts: torch.Tensor, dim: int) -> torch.Tensor:
    """``sum_{i<m} min(M_i, x_(i+1)) + M_m`` over the sorted positions along ``dim`` (``ends``
    in sorted order, overwritten)."""
    torch.maximum(ends, sorted_starts, out=ends)  # an empty interval [x, x] adds nothing
    ends_at, starts_at = ends.unbind(dim), sorted_starts.unbind(dim)
    run_max = ends_at[0].clone()
    covered = torch.zeros_like(run_max)
    for start, end in zip(starts_at[1:], ends_at[1:], strict=True):
        covered.add_(torch.minimum(run_max, start))
        torch.maximum(run_max, end, out=run_max)
    return covered.add_(run_max)


def interval_union_length(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``sum`` over the union of ``[x_i, y_i]`` (last dim), a quasimetric in ``(x, y)``."""
    if torch.is_grad_enabled() and (x.requires_grad or y.requires_grad):
        return _IntervalUnionLength.apply(x, y)
    # Without a gradient, skip the autograd.Function's bookkeeping: a planner's control step
    # makes a few calls on a handful of pairs, where that overhead is most of the cost.
    return _IntervalUnionLength.forward(None, x, y)


def interval_union_length_reference(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Slow, obviously correct version (integrate coverage over sorted endpoints), for tests."""
    x, y = torch.broadcast_tensors(x, y)
    points = torch.cat([x, y], dim=-1).sort(dim=-1).values
    mids = (points[..., 1:] + points[..., :-1]) / 2
    covered = (
        (x.unsqueeze(-2) <= mids.unsqueeze(-1)) & (mids.unsqueeze(-1) < y.unsqueeze(-2))
    ).any(-1)
    return ((points[..., 1:] - points[..., :-1]) * covered).sum(-1)


class QuasimetricHead(nn.Module):
    """``Psi(z_x -> z_y)``: a projector MLP followed by a quasimetric of the chosen ``kind``."""

    def __init__(
        self,
        latent_dim: int,
        *,
        kind: str = "iqe",
        dim: int = 128,
        components: int = 16,
        hidden: Sequence[int] = (256,),
        activation: str = "relu",
        layer_norm: bool = False,
        maxmean_init: float = 0.25,
    ):
        super().__init__()
        if kind not in HEAD_KINDS:
            raise ValueError(f"unknown quasimetric head {kind!r}; choose from {HEAD_KINDS}")
        if kind == "iqe" and (components <= 0 or dim % components != 0):
            raise ValueError(f"IQE needs dim ({dim}) divisible by components ({components})")
        if kind == "mrn" and dim % 2 != 0:
            raise ValueError(f"MRN splits the projection in two halves; dim ({dim}) must be even")
        self.kind = kind
        self.dim = dim
        self.components = components
        self.projector = mlp(latent_dim, dim, hidden, activation=activation, layer_norm=layer_norm)
        if kind == "iqe":
            # Weight of max (vs mean) over components, kept in (0, 1) by a sigmoid.
            p = min(max(maxmean_init, 1e-4), 1 - 1e-4)
            self.raw_alpha = nn.Parameter(torch.tensor(math.log(p / (1 - p)), dtype=torch.float32))

    def project(self, z: torch.Tensor) -> torch.Tensor:
        return self.projector(z)

    def distance(self, px: torch.Tensor, py: torch.Tensor) -> torch.Tensor:
        """Quasimetric between projections, broadcasting over leading dims."""
        if self.kind == "iqe":
            shape = (self.components, self.dim // self.components)
            comps = interval_union_length(px.unflatten(-1, shape), py.unflatten(-1, shape))
            alpha = torch.sigmoid(self.raw_alpha)
            return torch.lerp(comps.mean(-1), comps.amax(-1), alpha)
        if self.kind == "mrn":
            half = self.dim // 2
            sym = torch.linalg.vector_norm(px[..., :half] - py[..., :half], dim=-1)
            asym = (px[..., half:] - py[..., half:]).amax(-1).clamp_min(0)
            return sym + asym
        return torch.linalg.vector_norm(px - py, dim=-1)

    def forward(self, zx: torch.Tensor, zy: torch.Tensor) -> torch.Tensor:
        return self.distance(self.project(zx), self.project(zy))


class PotentialHead(nn.Module):
    """``Phi: z -> R``, an MLP, or a linear map of ``z`` for the "linear Phi" ablation."""

    def __init__(
        self,
        latent_dim: int,
        *,
        linear: bool = False,
        hidden: Sequence[int] = (256,),
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.linear = linear
        # Phi only enters as Phi(g) - Phi(s): an output bias would get no gradient.
        self.net = mlp(
            latent_dim,
            1,
            () if linear else hidden,
            activation=activation,
            layer_norm=layer_norm,
            last_bias=False,
        )

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.net(z).squeeze(-1)
