"""Sinkhorn plan, OT/MMD losses and diagnostics against plain references."""

from __future__ import annotations

import math
import statistics

import pytest
import torch
from geomloss import SamplesLoss
from scipy.optimize import linear_sum_assignment

from lerobot_egobridge.alignment import (
    blur_to_epsilon,
    joint_ot_loss,
    latent_w2,
    mmd_loss,
    ot_loss,
    pair_agreement,
    pairwise_dtw,
    pairwise_mse,
    sinkhorn_plan,
)


def plain_sinkhorn(cost: torch.Tensor, eps: float, iters: int = 20000) -> torch.Tensor:
    """Textbook Sinkhorn-Knopp on the Gibbs kernel (no logs, no annealing)."""
    n, m = cost.shape
    a, b = torch.full((n,), 1.0 / n, dtype=torch.float64), torch.full((m,), 1.0 / m, dtype=torch.float64)
    kernel = torch.exp(-cost.double() / eps)
    u, v = torch.ones_like(a), torch.ones_like(b)
    for _ in range(iters):
        u = a / (kernel @ v)
        v = b / (kernel.T @ u)
    return u[:, None] * kernel * v[None, :]


def sq_dist(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)


@pytest.mark.parametrize("n,m", [(6, 6), (5, 9), (12, 4)])
@pytest.mark.parametrize("rel_eps", [1.0, 0.1, 1e-2, 1e-3])
def test_sinkhorn_marginals_uniform(n: int, m: int, rel_eps: float) -> None:
    gen = torch.Generator().manual_seed(n * m)
    cost = sq_dist(torch.randn(n, 3, generator=gen), torch.randn(m, 3, generator=gen))
    plan = sinkhorn_plan(cost, rel_eps * float(cost.max()))
    assert plan.shape == (n, m) and plan.dtype == cost.dtype
    assert (plan >= 0).all()
    torch.testing.assert_close(plan.sum(1), torch.full((n,), 1.0 / n), rtol=0, atol=1e-4)
    torch.testing.assert_close(plan.sum(0), torch.full((m,), 1.0 / m), rtol=0, atol=1e-4)


@pytest.mark.parametrize("rel_eps", [0.5, 0.1, 0.03])
def test_sinkhorn_matches_plain_reference(rel_eps: float) -> None:
    gen = torch.Generator().manual_seed(7)
    x = torch.randn(7, 4, generator=gen, dtype=torch.float64)
    cost = sq_dist(x, torch.randn(5, 4, generator=gen, dtype=torch.float64))
    eps = rel_eps * float(cost.max())
    got = sinkhorn_plan(cost, eps, tol=1e-12)
    torch.testing.assert_close(got, plain_sinkhorn(cost, eps), rtol=1e-7, atol=1e-10)


def test_sinkhorn_finite_at_tiny_epsilon_and_large_costs() -> None:
    gen = torch.Generator().manual_seed(8)
    cost = sq_dist(torch.randn(32, 6, generator=gen), torch.randn(32, 6, generator=gen))
    cost = cost / cost.max() * 1e4  # float32 costs up to 1e4
    plan = sinkhorn_plan(cost, 1e-4 * float(cost.max()))
    assert plan.dtype == torch.float32 and torch.isfinite(plan).all()
    torch.testing.assert_close(plan.sum(1), torch.full((32,), 1 / 32), rtol=0, atol=1e-4)
    torch.testing.assert_close(plan.sum(0), torch.full((32,), 1 / 32), rtol=0, atol=1e-4)


def test_sinkhorn_approaches_exact_assignment() -> None:
    gen = torch.Generator().manual_seed(9)
    cost = torch.rand(10, 10, generator=gen, dtype=torch.float64)
    rows, cols = linear_sum_assignment(cost.numpy())
    optimum = float(cost[rows, cols].sum()) / 10
    plan = sinkhorn_plan(cost, 1e-3)
    assert plan.argmax(dim=1).tolist() == cols.tolist()
    assert abs(float((plan * cost).sum()) - optimum) < 1e-3
    # Larger epsilon spreads mass and moves the cost away from the optimum.
    assert float((sinkhorn_plan(cost, 0.3) * cost).sum()) > optimum + 1e-2


def test_sinkhorn_deterministic_without_autograd_and_shift_invariant() -> None:
    cost = torch.rand(6, 8, requires_grad=True)
    first, second = sinkhorn_plan(cost, 0.05), sinkhorn_plan(cost, 0.05)
    assert torch.equal(first, second) and not first.requires_grad
    torch.testing.assert_close(sinkhorn_plan(cost.detach() + 100.0, 0.05), first, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError):
        sinkhorn_plan(torch.tensor([[0.0, float("nan")]]), 0.1)


def test_sinkhorn_plan_is_unchanged_when_its_scalings_are_absorbed_at_every_check(monkeypatch) -> None:
    """The exp-domain iterations move u, v into the potentials when they drift; doing so at
    every convergence check (the stabilisation at its most eager) must give the same plan."""
    import lerobot_egobridge.alignment.sinkhorn as sinkhorn

    gen = torch.Generator().manual_seed(9)
    cost = sq_dist(torch.randn(16, 5, generator=gen, dtype=torch.float64), torch.randn(12, 5, generator=gen, dtype=torch.float64))
    eps = 1e-3 * float(cost.max())
    usual = sinkhorn_plan(cost, eps, tol=1e-12)
    monkeypatch.setattr(sinkhorn, "_ABSORB_AT", 0.0)
    eager = sinkhorn_plan(cost, eps, tol=1e-12)
    torch.testing.assert_close(eager, usual, rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(eager.sum(1), torch.full((16,), 1 / 16, dtype=torch.float64), rtol=0, atol=1e-12)


def test_envelope_gradient_of_entropic_value_is_plan() -> None:
    """d/dC of min_T <T,C> - eps H(T) is T*: why the loss holds the plan constant."""
    gen = torch.Generator().manual_seed(10)
    cost = torch.rand(4, 5, generator=gen, dtype=torch.float64)
    eps, step = 0.2, 1e-6

    def value(c: torch.Tensor) -> float:
        plan = sinkhorn_plan(c, eps, tol=1e-14)
        return float((plan * c).sum() + eps * torch.special.xlogy(plan, plan).sum())

    plan = sinkhorn_plan(cost, eps, tol=1e-14)
    for i, j in [(0, 0), (2, 3), (3, 1)]:
        bump = torch.zeros_like(cost)
        bump[i, j] = step
        numeric = (value(cost + bump) - value(cost - bump)) / (2 * step)
        assert numeric == pytest.approx(float(plan[i, j]), rel=1e-5)


def test_blur_to_epsilon_reproduces_geomloss_plan() -> None:
    gen = torch.Generator().manual_seed(11)
    x = torch.randn(8, 3, generator=gen, dtype=torch.float64)
    y = torch.randn(10, 3, generator=gen, dtype=torch.float64) + 0.5
    blur = 1.0
    f, g = SamplesLoss("sinkhorn", p=2, blur=blur, potentials=True, debias=False, scaling=0.99)(x, y)
    cost = sq_dist(x, y)
    geomloss_plan = torch.exp((f.reshape(-1, 1) + g.reshape(1, -1) - cost / 2) / blur**2) / (8 * 10)
    assert blur_to_epsilon(0.05) == pytest.approx(0.005)
    ours = sinkhorn_plan(cost, blur_to_epsilon(blur))
    assert (ours - geomloss_plan).abs().max() < 5e-4
    # Forgetting GeomLoss' 1/2 (epsilon = blur^2) gives a visibly different plan.
    assert (sinkhorn_plan(cost, blur**2) - geomloss_plan).abs().max() > 1e-2


def paired_batch(n: int = 6, t: int = 10, d: int = 16, seed: int = 12):
    """Human/robot batches where robot j does what human perm[j] does, time-warped.

    The robot replays the human path slowly at first and faster later (frame index
    (k / (t-1))^2 (t-1)), plus a little noise: DTW should still recover perm.
    """
    gen = torch.Generator().manual_seed(seed)
    a_h = torch.randn(n, t, 3, generator=gen).cumsum(1)
    perm = torch.randperm(n, generator=gen)
    warp = ((torch.arange(t) / (t - 1)) ** 2 * (t - 1)).round().long()
    a_r = a_h[perm][:, warp] + 0.01 * torch.randn(n, t, 3, generator=gen)
    z_h = torch.randn(n, d, generator=gen)
    z_r = torch.randn(n, d, generator=gen)
    return z_h, z_r, a_h, a_r, perm


def test_joint_ot_pairs_by_dtw_and_biases_plan() -> None:
    z_h, z_r, a_h, a_r, perm = paired_batch()
    eps = 0.05 * float(((z_h[:, None] - z_r[None]) ** 2).sum(-1).max())
    joint = joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=eps)
    assert joint.pseudo_pairs.dtype == torch.long
    assert torch.equal(joint.pseudo_pairs, pairwise_dtw(a_h, a_r).argmin(0))
    assert torch.equal(joint.pseudo_pairs, perm)
    marginal = ot_loss(z_h, z_r, epsilon=eps)
    assert marginal.pseudo_pairs is None
    cols = torch.arange(len(perm))
    on_pairs_joint = float(joint.plan[perm, cols].sum())
    on_pairs_marginal = float(marginal.plan[perm, cols].sum())
    assert on_pairs_joint > on_pairs_marginal + 0.1
    assert pair_agreement(joint.plan, joint.pseudo_pairs) > pair_agreement(marginal.plan, joint.pseudo_pairs)
    # discount = 1 is exactly Standard OT.
    plain = joint_ot_loss(z_h, z_r, a_h, a_r, discount=1.0, epsilon=eps)
    torch.testing.assert_close(plain.loss, marginal.loss)


def test_joint_ot_loss_value_and_gradient_are_plan_weighted_costs() -> None:
    z_h, z_r, a_h, a_r, perm = paired_batch(n=5, seed=13)
    z_h = z_h.double().requires_grad_()
    z_r = z_r.double().requires_grad_()
    out = joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.2, epsilon=2.0)
    weight = torch.ones(5, 5, dtype=torch.float64)
    weight[out.pseudo_pairs, torch.arange(5)] = 0.2
    diff = z_h.detach()[:, None] - z_r.detach()[None]  # (n, m, d)
    shaped = weight * (diff**2).sum(-1)
    torch.testing.assert_close(out.loss, 0.5 * (out.plan * shaped).sum())  # GeomLoss's cost |x - y|^2 / 2
    out.loss.backward()
    coeff = (out.plan * weight)[..., None] * diff
    torch.testing.assert_close(z_h.grad, coeff.sum(1))
    torch.testing.assert_close(z_r.grad, -coeff.sum(0))


def test_joint_ot_loss_falls_as_pairs_move_together() -> None:
    z_h, _, a_h, a_r, perm = paired_batch(seed=14)
    noise = torch.randn_like(z_h)
    losses = []
    for scale in (2.0, 1.0, 0.5, 0.1):
        z_r = z_h[perm] + scale * noise
        losses.append(float(joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=0.5).loss))
    assert all(later < earlier for earlier, later in zip(losses, losses[1:]))


def test_joint_ot_flattens_tokens_and_allows_unequal_batches() -> None:
    gen = torch.Generator().manual_seed(15)
    z_h, z_r = torch.randn(5, 3, 4, generator=gen), torch.randn(7, 3, 4, generator=gen)
    a_h, a_r = torch.randn(5, 6, 2, generator=gen), torch.randn(7, 6, 2, generator=gen)
    tokens = joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=1.0)
    flat = joint_ot_loss(z_h.flatten(1), z_r.flatten(1), a_h, a_r, discount=0.1, epsilon=1.0)
    torch.testing.assert_close(tokens.loss, flat.loss)
    assert tokens.plan.shape == (5, 7) and tokens.pseudo_pairs.shape == (7,)
    torch.testing.assert_close(tokens.plan.sum(0), torch.full((7,), 1 / 7), rtol=0, atol=1e-4)


def test_joint_ot_mse_pairing_uses_mse() -> None:
    gen = torch.Generator().manual_seed(16)
    a_h, a_r = torch.randn(8, 6, 2, generator=gen).cumsum(1), torch.randn(8, 6, 2, generator=gen).cumsum(1)
    z_h, z_r = torch.randn(8, 4, generator=gen), torch.randn(8, 4, generator=gen)
    mse = joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=1.0, pairing="mse")
    dtw = joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=1.0, pairing="dtw")
    assert torch.equal(mse.pseudo_pairs, pairwise_mse(a_h, a_r).argmin(0))
    assert not torch.equal(mse.pseudo_pairs, dtw.pseudo_pairs)
    with pytest.raises(ValueError):
        joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=1.0, pairing="euclid")
    with pytest.raises(ValueError):
        joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.0, epsilon=1.0)


def mmd_reference(x: torch.Tensor, y: torch.Tensor, sigma: float) -> float:
    def k(p: list[float], q: list[float]) -> float:
        return math.exp(-sum((a - b) ** 2 for a, b in zip(p, q)) / (2 * sigma**2))

    xs, ys = x.tolist(), y.tolist()
    xx = sum(k(p, q) for p in xs for q in xs) / len(xs) ** 2
    yy = sum(k(p, q) for p in ys for q in ys) / len(ys) ** 2
    xy = sum(k(p, q) for p in xs for q in ys) / (len(xs) * len(ys))
    return xx + yy - 2 * xy


def test_mmd_matches_loop_reference_and_median_heuristic() -> None:
    gen = torch.Generator().manual_seed(17)
    x = torch.randn(6, 3, generator=gen, dtype=torch.float64)
    y = torch.randn(4, 3, generator=gen, dtype=torch.float64) + 0.7
    assert float(mmd_loss(x, y, sigma=1.3).loss) == pytest.approx(mmd_reference(x, y, 1.3), rel=1e-9)
    pooled = torch.cat([x, y]).tolist()  # 10 points: 45 pairs, an odd count, one middle
    median = statistics.median(math.dist(p, q) for i, p in enumerate(pooled) for q in pooled[i + 1 :])
    assert float(mmd_loss(x, y).loss) == pytest.approx(mmd_reference(x, y, median), rel=1e-9)


def test_mmd_zero_for_identical_positive_for_shift_and_differentiable() -> None:
    gen = torch.Generator().manual_seed(18)
    x = torch.randn(10, 5, generator=gen)
    assert abs(float(mmd_loss(x, x.clone()).loss)) < 1e-6
    near = float(mmd_loss(x, x + 0.5, sigma=2.0).loss)
    far = float(mmd_loss(x, x + 2.0, sigma=2.0).loss)
    assert 0 < near < far
    z = x.clone().requires_grad_()
    mmd_loss(z, x + 1.0).loss.backward()
    assert torch.isfinite(z.grad).all() and z.grad.abs().sum() > 0


def test_latent_w2_of_translated_set_is_shift_length() -> None:
    gen = torch.Generator().manual_seed(19)
    z_h = torch.randn(16, 2, 8, generator=gen)
    shift = torch.randn(1, 2, 8, generator=gen)
    perm = torch.randperm(16, generator=gen)
    z_r = z_h[perm] + shift
    w2 = float(latent_w2(z_h, z_r))
    assert w2 == pytest.approx(float(shift.norm()), rel=0.02)
    assert float(latent_w2(z_h, z_h)) < 0.1 * float(shift.norm())


def test_pair_agreement_counts_matching_argmax() -> None:
    plan = torch.tensor([[0.3, 0.0, 0.1], [0.0, 0.2, 0.0], [0.03, 0.1, 0.27]])
    assert pair_agreement(plan, torch.tensor([0, 1, 2])) == pytest.approx(1.0)
    assert pair_agreement(plan, torch.tensor([0, 2, 0])) == pytest.approx(1 / 3)


def test_scale_free_latent_w2_ignores_a_common_scale_and_still_sees_a_gap():
    from lerobot_egobridge.alignment import latent_w2, scale_free_latent_w2

    g = torch.Generator().manual_seed(0)
    z_h, z_r = torch.randn(64, 1, 2, generator=g), torch.randn(64, 1, 2, generator=g) + 0.3
    base = scale_free_latent_w2(z_h, z_r)
    torch.testing.assert_close(scale_free_latent_w2(0.01 * z_h, 0.01 * z_r), base, rtol=1e-4, atol=1e-6)
    assert latent_w2(0.01 * z_h, 0.01 * z_r) < 0.02 * latent_w2(z_h, z_r)  # raw W2 shrinks with the latents
    assert scale_free_latent_w2(z_h, z_r + 5.0) > 2 * base


@pytest.mark.parametrize("blur", [0.5, 1.0])
def test_standard_ot_loss_is_on_geomloss_scale_in_value_and_gradient(blur) -> None:
    """The paper's alpha was set with GeomLoss: our OT loss must equal SamplesLoss("sinkhorn", p=2)."""
    gen = torch.Generator().manual_seed(21)
    z_h = torch.randn(12, 3, generator=gen, dtype=torch.float64).requires_grad_()
    z_r = (torch.randn(16, 3, generator=gen, dtype=torch.float64) + 0.7).requires_grad_()
    ours = ot_loss(z_h, z_r, epsilon=blur_to_epsilon(blur)).loss
    ours_grad = torch.autograd.grad(ours, (z_h, z_r))
    theirs = SamplesLoss("sinkhorn", p=2, blur=blur, debias=False, scaling=0.99)(z_h, z_r)
    theirs_grad = torch.autograd.grad(theirs, (z_h, z_r))
    # GeomLoss returns the entropic dual value, <T, C> + eps KL(T | a x b); ours is <T, C>.
    plan = ot_loss(z_h.detach(), z_r.detach(), epsilon=blur_to_epsilon(blur)).plan.double()
    kl = (plan * (plan * 12 * 16).log()).sum()
    torch.testing.assert_close(ours + blur**2 * kl, theirs, rtol=2e-3, atol=1e-4)
    for a, b in zip(ours_grad, theirs_grad, strict=True):
        assert float((a - b).norm() / b.norm()) < 0.02  # GeomLoss stops its epsilon-scaling a little early
        assert float((2 * a - b).norm() / b.norm()) > 0.5  # the old, doubled scale is far off
