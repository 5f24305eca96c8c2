"""Each QPRL loss against a value worked out by hand; dual ascent moves the right way."""

from __future__ import annotations

import math

import pytest
import torch

from qprl_offline.errors import QPRLError
from qprl_offline.learners import losses
from qprl_offline.learners import qprl_losses as L
from qprl_offline.learners.base import DualMultiplier, check_finite


def t(*values: float) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.float32)


def test_dynamics_loss_mse_infonce_and_hinge() -> None:
    z_pred = torch.tensor([[0.0, 0.0], [1.0, 0.0]])
    z_next = torch.tensor([[0.0, 1.0], [1.0, 0.0]])
    loss, m = L.dynamics_loss(z_pred, z_next, contrastive="none")
    assert loss.item() == pytest.approx(0.5)  # squared errors 1 and 0
    assert m["dynamics/mse"].item() == pytest.approx(0.5)

    # Squared distances pred_i -> next_j: [[1, 1], [2, 0]]; logits are their negatives.
    loss, m = L.dynamics_loss(z_pred, z_next, contrastive="infonce", contrastive_weight=0.5)
    nce = (math.log(2.0) + math.log(1.0 + math.exp(-2.0))) / 2
    assert m["dynamics/contrastive"].item() == pytest.approx(nce, rel=1e-5)
    assert loss.item() == pytest.approx(0.5 + 0.5 * nce, rel=1e-5)
    assert m["dynamics/accuracy"].item() == 1.0  # row 1 is right; row 0 ties, argmax takes 0

    # Negatives are the successors rolled by one: squared distances 1 and 2.
    loss, m = L.dynamics_loss(
        z_pred, z_next, contrastive="hinge", contrastive_weight=2.0, margin=1.5
    )
    assert m["dynamics/contrastive"].item() == pytest.approx((0.5**2 + 0.0) / 2)
    assert loss.item() == pytest.approx(0.5 + 2.0 * 0.125)


def test_global_push_is_a_softplus_of_offset_minus_d() -> None:
    loss, m = losses.global_push_loss(t(0.0, 10.0), beta=0.5, offset=4.0)
    expected = (2 * math.log(1 + math.exp(2.0)) + 2 * math.log(1 + math.exp(-3.0))) / 2
    assert loss.item() == pytest.approx(expected, rel=1e-5)
    assert m["critic/d_random_max"].item() == 10.0


def test_local_constraint_penalty_and_violation() -> None:
    lam = torch.tensor(2.0, requires_grad=True)
    d = t(1.0, 3.0).requires_grad_()
    loss, violation, m = losses.local_constraint_loss(d, t(2.0, 1.0), epsilon=0.5,
                                                      multiplier=lam)
    # relu(d - c) = [0, 2] -> mean square 2; times lambda 2.
    assert loss.item() == pytest.approx(4.0)
    assert violation.item() == pytest.approx(2.0 - 0.25)  # what dual ascent is fed
    assert m["lagrange/local_violation"].item() == violation.item()
    assert not violation.requires_grad
    loss.backward()
    assert lam.grad is None  # the multiplier is a constant here; it ascends on its own loss
    assert d.grad.tolist() == pytest.approx([0.0, 2.0 * 2.0 * 2.0 / 2])


@pytest.mark.parametrize(("mode", "expected"), [("one_sided", 0.5), ("two_sided", 1.0)])
def test_trajectory_cost_one_and_two_sided(mode: str, expected: float) -> None:
    d, c = t(3.0, 1.0, 5.0), t(2.0, 2.0, 0.0)
    in_traj = torch.tensor([True, True, False])  # the third pair is not in trajectory: ignored
    loss, m = L.trajectory_cost_loss(d, c, in_traj, mode=mode)
    assert loss.item() == pytest.approx(expected)
    assert m["critic/traj_over_frac"].item() == pytest.approx(0.5)
    off, _ = L.trajectory_cost_loss(d, c, in_traj, mode="off")
    assert off.item() == 0.0
    with pytest.raises(ValueError, match="unknown trajectory mode"):
        L.trajectory_cost_loss(d, c, in_traj, mode="both")


def test_nonnegativity_penalises_only_negative_distances() -> None:
    loss, m = L.nonnegativity_loss(t(-2.0, 1.0, -1.0, 0.0))
    assert loss.item() == pytest.approx(0.75)
    assert m["critic/negative_frac"].item() == pytest.approx(0.5)


def test_tiebreak_moves_phi_towards_the_antisymmetric_part_of_d() -> None:
    phi_s = t(0.0, 1.0).requires_grad_()
    phi_g = t(2.0, 1.0).requires_grad_()
    d_sg = t(3.0, 2.0).requires_grad_()
    d_gs = t(1.0, 2.0).requires_grad_()
    # Antisymmetric part (d_sg - d_gs) / 2 = [1, 0]; Phi differences [2, 0] -> errors [1, 0].
    loss, m = L.potential_tiebreak_loss(phi_s, phi_g, d_sg, d_gs)
    assert loss.item() == pytest.approx(0.5)
    assert m["critic/antisymmetric_abs"].item() == pytest.approx(0.5)
    loss.backward()
    assert d_sg.grad is None and d_gs.grad is None  # stop-gradient on d
    assert phi_g.grad.tolist() == pytest.approx([1.0, 0.0])


def test_actor_loss_distance_bc_and_lyapunov_terms() -> None:
    d_pi = t(2.0, -4.0)
    a_pi = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
    a_data = torch.tensor([[1.0, 0.0], [1.0, -1.0]])
    phi_next, phi_now = t(1.0, 3.0), t(0.0, 0.0)
    excess = L.potential_excess(phi_next, phi_now, 1.5)
    torch.testing.assert_close(excess, t(0.0, 1.5))
    kw = dict(alpha_bc=0.1, lyapunov_tolerance=0.25)
    loss, violation, m = L.actor_loss(
        d_pi, a_pi, a_data, excess, normalize=True, multiplier=torch.tensor(2.0), **kw
    )
    # d term -1 / mean|d| = -1/3; BC mean(1, 4) = 2.5 * 0.1; Lyapunov mean(0, 1.5) * 2.
    assert loss.item() == pytest.approx(-1 / 3 + 0.25 + 1.5, rel=1e-5)
    assert violation.item() == pytest.approx(0.75 - 0.25)
    assert m["actor/lyapunov_break_frac"].item() == pytest.approx(0.5)
    # Unnormalised and without the Lyapunov layer (the ablation).
    loss, _, m = L.actor_loss(
        d_pi, a_pi, a_data, excess, normalize=False, multiplier=None, **kw
    )
    assert loss.item() == pytest.approx(-1.0 + 0.25)
    assert "lagrange/lyapunov" not in m
    # Per pair: 2 / 3 and -4 / 5, averaged, so the near pair weighs as much as the far one;
    # its gradient is 1 / (|d| + 1) / 2 per pair (the scale is detached).
    d_grad = d_pi.clone().requires_grad_(True)
    loss, _, _ = L.actor_loss(
        d_grad, a_pi, a_data, excess, normalize=True, per_sample=True, multiplier=None, **kw
    )
    assert loss.item() == pytest.approx((2 / 3 - 4 / 5) / 2 + 0.25, rel=1e-5)
    loss.backward()
    torch.testing.assert_close(d_grad.grad, t(1 / 6, 1 / 10))
    # The constraint-cost condition: Q_c(s, pi) 0.02 and 0.3 against delta 0.05.
    torch.testing.assert_close(L.constraint_excess(t(0.02, 0.3), 0.05), t(0.0, 0.25))
    # with V_c as the floor: the second state cannot do better than 0.2, so only 0.1 counts
    torch.testing.assert_close(L.constraint_excess(t(0.02, 0.3), 0.05, floor=t(0.01, 0.2)),
                               t(0.0, 0.1))
    loss, violation, m = L.actor_loss(
        d_pi, a_pi, a_data, L.constraint_excess(t(0.02, 0.3), 0.05), normalize=False,
        multiplier=torch.tensor(4.0), alpha_bc=0.1, lyapunov_tolerance=0.1,
    )
    assert loss.item() == pytest.approx(-1.0 + 0.25 + 4.0 * 0.125, rel=1e-5)
    assert violation.item() == pytest.approx(0.125 - 0.1)


@pytest.mark.parametrize("mode", ["softplus", "projected", "log"])
def test_dual_ascent_raises_lambda_when_violated_and_lowers_it_when_not(mode: str) -> None:
    for violation, direction in ((1.0, +1), (-1.0, -1)):
        mult = DualMultiplier(0.5, mode)
        opt = torch.optim.SGD(mult.parameters(), lr=0.1)
        before = mult.value().item()
        for _ in range(3):
            opt.zero_grad()
            mult.ascent_loss(torch.tensor(violation)).backward()
            opt.step()
            mult.project_()
        after = mult.value().item()
        assert (after - before) * direction > 0, (mode, violation)
        assert after >= 0


def test_projected_multiplier_is_clamped_at_zero() -> None:
    mult = DualMultiplier(0.05, "projected")
    opt = torch.optim.SGD(mult.parameters(), lr=1.0)
    mult.ascent_loss(torch.tensor(-1.0)).backward()
    opt.step()
    assert mult.raw.item() < 0
    mult.project_()
    assert mult.value().item() == 0.0


def test_bad_multiplier_settings_are_user_errors() -> None:
    with pytest.raises(QPRLError, match="multiplier mode"):
        DualMultiplier(1.0, "clip")
    with pytest.raises(QPRLError, match="must be > 0"):
        DualMultiplier(0.0, "softplus")


def test_check_finite_names_the_loss_and_step() -> None:
    check_finite({"push": t(1.0).sum(), "local": t(2.0).sum()}, 5)
    with pytest.raises(QPRLError, match=r"loss 'local' became nan at step 7"):
        check_finite({"push": t(1.0).sum(), "local": torch.tensor(float("nan"))}, 7)
    # a diverging run (learning rate 30: losses of 1e25) stops as well, before the update
    check_finite({"push": torch.tensor(-9.9e9)}, 1)
    with pytest.raises(QPRLError, match=r"loss 'push' became 2e\+25 at step 3 \(diverged"):
        check_finite({"push": torch.tensor(2e25), "local": t(1.0).sum()}, 3)


def test_log_multiplier_moves_by_factors_and_stops_at_its_floor() -> None:
    mult = DualMultiplier(0.5, "log", min_value=0.1, max_value=2.0)
    assert mult.value().item() == pytest.approx(0.5)
    opt = torch.optim.SGD(mult.parameters(), lr=0.1)
    # d(-lambda * v)/d raw = -lambda * v: with v = -1 one SGD step scales lambda by exp(-0.05).
    opt.zero_grad()
    mult.ascent_loss(torch.tensor(-1.0)).backward()
    opt.step()
    mult.project_()
    assert mult.value().item() == pytest.approx(0.5 * math.exp(-0.1 * 0.5), rel=1e-6)
    for _ in range(500):  # the constraint holds for a long time: lambda rests on the floor
        opt.zero_grad()
        mult.ascent_loss(torch.tensor(-1.0)).backward()
        opt.step()
        mult.project_()
    assert mult.value().item() == pytest.approx(0.1, rel=1e-6)
    opt.zero_grad()  # and rises again on the first break
    mult.ascent_loss(torch.tensor(1.0)).backward()
    opt.step()
    mult.project_()
    assert mult.value().item() > 0.1
    with pytest.raises(QPRLError, match="log multiplier needs 0 < min"):
        DualMultiplier(0.01, "log", min_value=0.1)


def test_constraint_value_targets_by_hand() -> None:
    entries = torch.tensor([True, False, False])
    v_next = torch.tensor([0.5, 0.5, 0.0])
    # entry: 1 (the continuation is not counted); else gamma * V(s') = 0.9 * 0.5; then 0
    expected = torch.tensor([1.0, 0.45, 0.0])
    torch.testing.assert_close(losses.constraint_value_targets(entries, v_next, 0.9), expected)


def test_constraint_value_of_an_entry_k_steps_ahead() -> None:
    # One logged path s_0 -> ... -> s_4 with an entry on the step s_3 -> s_4 (k = 3 steps after
    # s_0). Iterating the targets to their fixed point (one action per state, so V = Q) gives
    # gamma^(3 - j) for state j: the discounted chance of the coming violation.
    gamma = 0.8
    entries = torch.tensor([False, False, False, True])
    q = torch.zeros(4)
    for _ in range(10):
        next_v = torch.cat([q[1:], torch.zeros(1)])  # V(s_{j+1}) = Q(s_{j+1}, a_{j+1})
        q = losses.constraint_value_targets(entries, next_v, gamma)
    torch.testing.assert_close(q, torch.tensor([0.512, 0.64, 0.8, 1.0]))


def test_expectile_loss_by_hand() -> None:
    diff = torch.tensor([1.0, -2.0])
    # tau 0.1: positive residual weighs 0.1 * 1, negative 0.9 * 4 -> mean (0.1 + 3.6) / 2
    assert losses.expectile_loss(diff, 0.1).item() == pytest.approx(1.85)
    assert losses.expectile_loss(diff, 0.5).item() == pytest.approx(0.5 * (1 + 4) / 2)
    # the minimiser of a low expectile lies below the mean of the targets
    targets = torch.tensor([0.0, 0.0, 1.0])
    grid = torch.linspace(0, 1, 1001)
    losses_ = torch.stack([losses.expectile_loss(targets - v, 0.1) for v in grid])
    assert grid[losses_.argmin()].item() < targets.mean().item() - 0.2
