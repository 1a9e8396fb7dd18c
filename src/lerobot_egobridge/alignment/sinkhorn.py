"""Entropic optimal transport plan between two uniform empirical measures.

EgoBridge needs the plan of a *precomputed, shaped* cost matrix C~ (the DTW-discounted
latent distances), which point-cloud OT libraries do not take, so the solver works on
a cost matrix directly. It runs in the log domain with epsilon-scaling so that the
small regularisations of the paper (GeomLoss blur 0.01-0.05) stay finite and converge.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

# Each annealing stage divides epsilon by this factor and runs a few warm-started
# iterations; the potentials carry over, so the last stage starts near its solution.
_ANNEAL_FACTOR = 0.5
_ITERS_PER_STAGE = 5
# Convergence checks move a scalar to the host; on a GPU every check is a sync.
_CHECK_EVERY = 10


def blur_to_epsilon(blur: float) -> float:
    """Epsilon of :func:`sinkhorn_plan` that reproduces GeomLoss ``blur`` with p=2.

    GeomLoss' p=2 cost is |x - y|^2 / 2 with regularisation blur^2; our cost is
    |x - y|^2 (no 1/2). Scaling a cost by 2 and epsilon by 2 leaves the plan unchanged,
    so epsilon = 2 * blur^2 gives GeomLoss' plan on the same points.
    """
    if blur <= 0:
        raise ValueError(f"blur must be > 0, got {blur}")
    return 2.0 * blur * blur


def _row_update(neg_cost: Tensor, beta: Tensor, log_a: Tensor) -> Tensor:
    """Scaled row potential alpha making the plan's rows sum to a (given beta)."""
    return log_a - torch.logsumexp(neg_cost + beta.unsqueeze(0), dim=1)


def _col_update(neg_cost: Tensor, alpha: Tensor, log_b: Tensor) -> Tensor:
    """Scaled column potential beta making the plan's columns sum to b (given alpha)."""
    return log_b - torch.logsumexp(neg_cost + alpha.unsqueeze(1), dim=0)


def _round_to_marginals(plan: Tensor, a: Tensor, b: Tensor) -> Tensor:
    """Nearest-feasible correction of an almost-converged plan (Altschuler et al. 2017).

    Rows then columns are scaled down to at most their target mass, and the missing
    mass is added back as a rank-one term, so the result has the marginals a, b
    exactly (to rounding) and differs from the input by at most twice its L1 marginal
    error. It only matters when ``max_iter`` stops Sinkhorn before ``tol``.
    """
    plan = plan * (a / plan.sum(1)).clamp(max=1.0).unsqueeze(1)
    plan = plan * (b / plan.sum(0)).clamp(max=1.0).unsqueeze(0)
    row_gap = a - plan.sum(1)
    col_gap = b - plan.sum(0)
    missing = row_gap.sum()
    if float(missing) <= 0.0:
        return plan
    return plan + row_gap.unsqueeze(1) * col_gap.unsqueeze(0) / missing


@torch.no_grad()
def sinkhorn_plan(cost: Tensor, epsilon: float, *, max_iter: int = 1000, tol: float = 1e-5) -> Tensor:
    """Plan T minimising <T, C> - epsilon * H(T) with uniform marginals 1/n, 1/m.

    ``epsilon`` is absolute, in the units of ``cost``. The solver anneals epsilon
    geometrically from the cost's range down to ``epsilon`` (a few warm-started
    iterations per stage), then iterates at ``epsilon`` until the row marginals are
    within ``tol`` in L1 of uniform (checked every ``_CHECK_EVERY`` iterations, each
    check is a device sync), or ``max_iter`` iterations pass; in the latter case the
    plan is rounded onto the marginals (:func:`_round_to_marginals`). Near-tied costs
    at epsilon below ~1e-4 of their range can need more than 1000 iterations.

    The n x m problem is solved in float64 whatever the cost's dtype: at
    epsilon = 1e-4 max(C) the potentials need more than float32's 7 digits to reach
    1e-4 marginals. The plan comes back in the cost's dtype and device. Computed
    under ``no_grad``: callers hold the plan constant (see ``joint_ot_loss``).
    """
    if cost.dim() != 2 or cost.shape[0] == 0 or cost.shape[1] == 0:
        raise ValueError(f"cost must be a non-empty (n, m) matrix, got shape {tuple(cost.shape)}")
    if epsilon <= 0:
        raise ValueError(f"epsilon must be > 0, got {epsilon}")
    work = cost.detach().to(torch.float64)
    if not bool(torch.isfinite(work).all()):
        raise ValueError("cost contains NaN or inf")
    # A constant shift of C does not change the plan; starting at 0 keeps logs small.
    work = work - work.min()
    n, m = work.shape
    log_a = torch.full((n,), -math.log(n), dtype=work.dtype, device=work.device)
    log_b = torch.full((m,), -math.log(m), dtype=work.dtype, device=work.device)
    # Potentials f, g (cost units) carry across epsilon stages; inside a stage the
    # solver uses the scaled forms alpha = f/eps + log a, beta = g/eps + log b, so
    # that the plan is exp(alpha_i + beta_j - C_ij/eps) and an update is one add and
    # one logsumexp.
    f = torch.zeros(n, dtype=work.dtype, device=work.device)
    g = torch.zeros(m, dtype=work.dtype, device=work.device)
    stage_eps = float(work.max())
    while stage_eps > epsilon:
        neg_cost = work / -stage_eps
        beta = g / stage_eps + log_b
        for _ in range(_ITERS_PER_STAGE):
            alpha = _row_update(neg_cost, beta, log_a)
            beta = _col_update(neg_cost, alpha, log_b)
        f, g = (alpha - log_a) * stage_eps, (beta - log_b) * stage_eps
        stage_eps *= _ANNEAL_FACTOR

    neg_cost = work / -epsilon
    alpha = f / epsilon + log_a
    beta = _col_update(neg_cost, alpha, log_b)
    a = log_a.exp()
    converged = False
    for it in range(1, max_iter + 1):
        alpha_new = _row_update(neg_cost, beta, log_a)
        if it % _CHECK_EVERY == 0:
            # Row i of plan(alpha, beta) sums to a_i exp(alpha_i - alpha_new_i).
            err = (a * torch.expm1(alpha - alpha_new).abs()).sum()
            if float(err) < tol:
                converged = True
                break
        alpha = alpha_new
        beta = _col_update(neg_cost, alpha, log_b)
    plan = (neg_cost + alpha.unsqueeze(1) + beta.unsqueeze(0)).exp()
    if not converged:
        plan = _round_to_marginals(plan, a, log_b.exp())
    return plan.to(cost.dtype)
