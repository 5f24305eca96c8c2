"""Psi heads are quasimetrics by construction; d = Phi(g) - Phi(s) + Psi keeps the triangle."""

from __future__ import annotations

import pytest
import torch

from qprl_offline.learners.base import make_spec
from qprl_offline.learners.qprl import QPRL
from qprl_offline.models.quasimetric import (
    _LOOP_FROM,
    HEAD_KINDS,
    QuasimetricHead,
    interval_union_length,
    interval_union_length_reference,
)

TOL = 1e-4


def quasimetric_violations(dist, z: torch.Tensor) -> tuple[float, float, float]:
    """(max |d(x, x)|, max triangle excess d(x, z) - d(x, y) - d(y, z), max -d) on all triples."""
    with torch.no_grad():
        pair = dist(z[:, None], z[None, :])  # (N, N): pair[i, j] = d(z_i -> z_j)
        identity = pair.diagonal().abs().max().item()
        excess = pair[:, None, :] - pair[:, :, None] - pair[None, :, :]
        # excess[i, j, k] = d(i -> k) - d(i -> j) - d(j -> k)
        triangle = excess.max().item()
        negative = (-pair).max().item()
    return identity, triangle, negative


class SquaredEuclideanHead(QuasimetricHead):
    """A deliberately broken head: squared distances break the triangle inequality."""

    def distance(self, px: torch.Tensor, py: torch.Tensor) -> torch.Tensor:
        return (px - py).square().sum(-1)


def _latents(n: int = 40, dim: int = 16, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return 3.0 * torch.randn(n, dim, generator=g)


@pytest.mark.parametrize("kind", HEAD_KINDS)
@pytest.mark.parametrize("seed", [0, 1])
def test_every_head_is_a_quasimetric_on_random_latents(kind: str, seed: int) -> None:
    torch.manual_seed(seed)
    head = QuasimetricHead(16, kind=kind, dim=32, components=4, hidden=(32,))
    identity, triangle, negative = quasimetric_violations(head, _latents(seed=seed))
    assert identity <= TOL
    assert triangle <= TOL
    assert negative <= TOL


def test_the_property_check_catches_a_broken_head() -> None:
    torch.manual_seed(0)
    head = SquaredEuclideanHead(16, kind="metric", dim=32, hidden=(32,))
    identity, triangle, _ = quasimetric_violations(head, _latents())
    assert identity <= TOL  # squared distance is still 0 on the diagonal ...
    assert triangle > 1.0  # ... but the triangle inequality fails by a wide margin


def test_iqe_and_mrn_are_asymmetric_and_metric_is_symmetric() -> None:
    torch.manual_seed(0)
    z = _latents(8)
    for kind in HEAD_KINDS:
        head = QuasimetricHead(16, kind=kind, dim=32, components=4, hidden=(32,))
        with torch.no_grad():
            pair = head(z[:, None], z[None, :])
        gap = (pair - pair.T).abs().max().item()
        if kind == "metric":
            assert gap <= TOL
        else:
            assert gap > 1e-2, kind


def test_interval_union_matches_a_slow_reference_with_ties() -> None:
    g = torch.Generator().manual_seed(0)
    x = torch.randn(50, 6, 8, generator=g, dtype=torch.float64)
    y = torch.randn(50, 6, 8, generator=g, dtype=torch.float64)
    assert torch.allclose(interval_union_length(x, y), interval_union_length_reference(x, y))
    # Integer endpoints: shared starts and ends, empty and nested intervals.
    xi = torch.randint(0, 4, (200, 6), generator=g).double()
    yi = torch.randint(0, 4, (200, 6), generator=g).double()
    assert torch.equal(interval_union_length(xi, yi), interval_union_length_reference(xi, yi))
    # Hand-made: [0, 2] u [1, 3] u [5, 6] = 4; reversed intervals are empty.
    a = torch.tensor([0.0, 1.0, 5.0, 4.0])
    b = torch.tensor([2.0, 3.0, 6.0, 1.0])
    assert interval_union_length(a, b).item() == pytest.approx(4.0)
    assert interval_union_length(b, a).item() == pytest.approx(3.0)  # only [1, 4]


@pytest.mark.parametrize("states, goals", [(5, 7), (40, 90)])
def test_interval_union_broadcasts_states_against_goals_in_every_path(states: int,
                                                                      goals: int) -> None:
    # Without a gradient, few pairs take the cummax path and many (a planner's distance
    # matrix) the position-by-position sum, gathering by rows for states against goals and
    # through the broadcast the other way round; all must agree with the gradient path and
    # the reference under broadcasting, ties included.
    assert (states * goals * 3 * 6 >= _LOOP_FROM) == (states == 40)  # one case per path
    g = torch.Generator().manual_seed(2)
    x = torch.randint(0, 4, (states, 1, 3, 6), generator=g).double()
    y = torch.randint(0, 4, (1, goals, 3, 6), generator=g).double()
    reference = interval_union_length_reference(x, y)
    no_grad = interval_union_length(x, y)
    with_grad = interval_union_length(x.clone().requires_grad_(), y.clone().requires_grad_())
    assert no_grad.shape == (states, goals, 3)
    assert torch.equal(no_grad, reference)
    assert torch.equal(with_grad.detach(), reference)
    # Goals broadcast against one state the other way round too.
    assert torch.equal(interval_union_length(y, x), interval_union_length_reference(y, x))


def test_interval_union_custom_backward_matches_finite_differences() -> None:
    g = torch.Generator().manual_seed(1)
    x = torch.randn(4, 3, 5, generator=g, dtype=torch.float64, requires_grad=True)
    y = torch.randn(4, 3, 5, generator=g, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(interval_union_length, (x, y))


def test_qprl_distance_keeps_identity_and_triangle_for_every_variant() -> None:
    spec = make_spec(4, 2, [0, 1])
    states = _latents(30, 4, seed=3)
    for network in (
        {"head": "iqe"},
        {"head": "mrn"},
        {"head": "metric"},
        {"head": "iqe", "linear_potential": True},
    ):
        small = {
            "latent_dim": 16,
            "encoder_hidden": [32],
            "head_dim": 32,
            "head_components": 4,
            "head_hidden": [32],
            "potential_hidden": [32],
            **network,
        }
        model = QPRL(spec=spec, network=small)

        def d(a: torch.Tensor, b: torch.Tensor, model: QPRL = model) -> torch.Tensor:
            return model.latent_distance(model.encoder(a), model.encoder(b))

        identity, triangle, _ = quasimetric_violations(d, states)
        assert identity <= TOL, network
        assert triangle <= 1e-3, network
