"""Entropic optimal transport plan between two uniform empirical measures.

EgoBridge needs the plan of a *precomputed, shaped* cost matrix C~ (the DTW-discounted
latent distances), which point-cloud OT libraries do not take, so the solver works on
a cost matrix directly. It anneals epsilon in the log domain, then iterates at the final
epsilon in the exp domain on a kernel stabilised by the potentials, so that the small
regularisations of the paper (GeomLoss blur 0.01-0.05) stay finite and converge.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

# Each annealing stage divides epsilon by this factor and runs a few warm-started
# iterations; the potentials carry over, so the last stage starts near its solution.
_ANNEAL_FACTOR = 0.5
_ITERS_PER_STAGE = 5
# Iterations between convergence checks (each costs about one iteration).
_CHECK_EVERY = 10
# |log u| or |log v| past this moves the scalings into the potentials (exp(50) ~ 5e21).
_ABSORB_AT = 50.0


def blur_to_epsilon(blur: float) -> float:
    """Epsilon of :func:`sinkhorn_plan` that reproduces GeomLoss ``blur`` with p=2.

    GeomLoss' p=2 cost is |x - y|^2 / 2 with regularisation blur^2; our cost is
    |x - y|^2 (no 1/2). Scaling a cost by 2 and epsilon by 2 leaves the plan unchanged,
    so epsilon = 2 * blur^2 gives GeomLoss' plan on the same points.
    """
    if blur <= 0:
        raise ValueError(f"blur must be > 0, got {blur}")
    return 2.0 * blur * blur


def _row_update(neg_cost: np.ndarray, beta: np.ndarray, log_a: np.ndarray) -> np.ndarray:
    """Scaled row potential alpha making the plan's rows sum to a (given beta)."""
    return log_a - np.logaddexp.reduce(neg_cost + beta[None, :], axis=1)


def _col_update(neg_cost: np.ndarray, alpha: np.ndarray, log_b: np.ndarray) -> np.ndarray:
    """Scaled column potential beta making the plan's columns sum to b (given alpha)."""
    return log_b - np.logaddexp.reduce(neg_cost + alpha[:, None], axis=0)


def _round_to_marginals(plan: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Nearest-feasible correction of an almost-converged plan (Altschuler et al. 2017).

    Rows then columns are scaled down to at most their target mass, and the missing
    mass is added back as a rank-one term, so the result has the marginals a, b
    exactly (to rounding) and differs from the input by at most twice its L1 marginal
    error. It only matters when ``max_iter`` stops Sinkhorn before ``tol``.
    """
    plan = plan * np.minimum(a / plan.sum(1), 1.0)[:, None]
    plan = plan * np.minimum(b / plan.sum(0), 1.0)[None, :]
    row_gap = np.maximum(a - plan.sum(1), 0.0)  # >= 0 up to rounding, which must not make entries negative
    col_gap = np.maximum(b - plan.sum(0), 0.0)
    missing = row_gap.sum()
    if missing <= 0.0:
        return plan
    return plan + row_gap[:, None] * col_gap[None, :] / missing


@torch.no_grad()
def sinkhorn_plan(cost: Tensor, epsilon: float, *, max_iter: int = 1000, tol: float = 1e-5) -> Tensor:
    """Plan T minimising <T, C> - epsilon * H(T) with uniform marginals 1/n, 1/m.

    ``epsilon`` is absolute, in the units of ``cost``. The solver anneals epsilon
    geometrically from the cost's range down to ``epsilon`` (a few warm-started
    iterations per stage), then iterates at ``epsilon`` until the row marginals are
    within ``tol`` in L1 of uniform (checked every ``_CHECK_EVERY`` iterations), or
    ``max_iter`` iterations pass; in the latter case the
    plan is rounded onto the marginals (:func:`_round_to_marginals`). Near-tied costs
    at epsilon below ~1e-4 of their range can need more than 1000 iterations.

    The n x m problem is solved in float64 whatever the cost's dtype: at
    epsilon = 1e-4 max(C) the potentials need more than float32's 7 digits to reach
    1e-4 marginals. It is solved in NumPy on the host: a batch-sized matrix makes every
    iteration a handful of tiny operations, where torch's per-operation overhead (or a
    GPU's launch and sync per check) outweighs the arithmetic (timings:
    ``benchmarks/sinkhorn_before_after.py``). The plan comes back in the cost's dtype and device. Computed
    under ``no_grad``: callers hold the plan constant (see ``joint_ot_loss``).
    """
    if cost.dim() != 2 or cost.shape[0] == 0 or cost.shape[1] == 0:
        raise ValueError(f"cost must be a non-empty (n, m) matrix, got shape {tuple(cost.shape)}")
    if epsilon <= 0:
        raise ValueError(f"epsilon must be > 0, got {epsilon}")
    work = cost.detach().to(device="cpu", dtype=torch.float64).numpy()
    if not np.isfinite(work).all():
        raise ValueError("cost contains NaN or inf")
    # A constant shift of C does not change the plan; starting at 0 keeps logs small.
    work = work - work.min()
    n, m = work.shape
    log_a = np.full(n, -math.log(n))
    log_b = np.full(m, -math.log(m))
    # Potentials f, g (cost units) carry across epsilon stages; inside a stage the
    # solver uses the scaled forms alpha = f/eps + log a, beta = g/eps + log b, so
    # that the plan is exp(alpha_i + beta_j - C_ij/eps) and an update is one add and
    # one logsumexp.
    f = np.zeros(n)
    g = np.zeros(m)
    stage_eps = float(work.max())
    while stage_eps > epsilon:
        neg_cost = work / -stage_eps
        beta = g / stage_eps + log_b
        for _ in range(_ITERS_PER_STAGE):
            alpha = _row_update(neg_cost, beta, log_a)
            beta = _col_update(neg_cost, alpha, log_b)
        f, g = (alpha - log_a) * stage_eps, (beta - log_b) * stage_eps
        stage_eps *= _ANNEAL_FACTOR

    # At epsilon the iterations run in the exp domain on the kernel of the reduced cost
    # C_ij - f_i - g_j (Schmitzer's log-stabilisation): the scalings u, v stay moderate while
    # the potentials are near their solution, and are absorbed into f, g when a convergence
    # check finds them large, so nothing over- or underflows that carries mass. An iteration
    # is two mat-vecs.
    a, b = np.exp(log_a), np.exp(log_b)
    g = epsilon * _col_update(-work / epsilon, f / epsilon + log_a, log_b)
    kernel = np.exp((f[:, None] + g[None, :] - work) / epsilon)
    u, v = np.ones(n), np.ones(m)
    converged = False
    for it in range(1, max_iter + 1):
        kv = kernel @ v
        if it % _CHECK_EVERY == 0:
            if (np.abs(u * kv - a)).sum() < tol:  # row marginals of the current plan
                converged = True
                break
            if max(np.abs(np.log(u)).max(), np.abs(np.log(v)).max()) > _ABSORB_AT:
                f, g = f + epsilon * np.log(u), g + epsilon * np.log(v)
                kernel = np.exp((f[:, None] + g[None, :] - work) / epsilon)
                u, v = np.ones(n), np.ones(m)
                kv = kernel @ v
        u = a / kv
        v = b / (kernel.T @ u)
    plan = u[:, None] * kernel * v[None, :]
    if not np.isfinite(plan).all():  # a whole row or column of the kernel underflowed: never seen, but say so
        raise FloatingPointError(f"Sinkhorn at epsilon={epsilon:g} lost a row or column of its {n}x{m} plan")
    if not converged:
        plan = _round_to_marginals(plan, a, b)
    return torch.from_numpy(plan).to(device=cost.device, dtype=cost.dtype)
