"""The horizon QP condensed onto its inputs and solved exactly by an active-set method (daqp).

:class:`~mmqp.resolve.mpc_qp.HorizonQP` lays the problem out over
z = [v | δs | σ | ν] (:mod:`mmqp.resolve.mpc_qp`). Most of z is fixed by the
rest: the dynamics rows give every predicted state as an affine map of the
inputs, δs = T_s x + t_s with x = [v | ν], by forward substitution (δs_{k+1} =
A_k δs_k + B_k (v_k − v̄_k)); the later steps' task rows give their slack,
σ = T_σ x + t_σ. Substituting both leaves a dense QP in x alone::

    minimise   ½ xᵀ (P_x + T_σᵀ P_σ T_σ) x + (q_x + T_σᵀ P_σ t_σ)ᵀ x
    subject to J_0 v_0 = b,   lb ≤ x ≤ ub,   lδ − t_s ≤ T_s x ≤ uδ − t_s   (finite rows only)

It is the same problem, not an approximation, and strictly convex: P_x is
positive on v (the weighting and the proximal pull) and the slack term, of
weight ρ, is positive on every ν (each progress speed moves a later step's
task along its tangent). An active-set method solves the KKT system of its
final working set, so the answer is exact to round-off, the same whichever
path the iterations took; each tick starts from an empty working set, so no
tick depends on the history of earlier solves. That is why the ``mpc``
resolver uses it rather than the sparse problem's ADMM solve (OSQP): OSQP
stops at a tolerance and its polish depends on where the iterations stopped,
which moved a compare cell's figures by up to 4e-8 relative between BLAS
kernels of one CPU (docs/reproducibility.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

__all__ = ["DAQP_EQUALITY", "DAQP_INFINITY", "CondensedQP", "condense", "expand", "solve_condensed"]

#: daqp's constraint sense of an equality row.
DAQP_EQUALITY = 5

#: Bounds at or beyond this magnitude are no bound (rows with none are left out).
DAQP_INFINITY = 1e19


class CondensedQP(NamedTuple):
    """The dense problem in x = [v | ν] and the maps back to z.

    Attributes:
        H: (nx, nx) cost matrix (positive definite).
        f: (nx,) cost vector.
        A: (m, nx) general rows: J_0 on v_0 (the first three), then the
            predicted-state rows with a finite bound.
        upper: (nx + m,) daqp's stacked bounds: the box on x, then the rows'.
        lower: (nx + m,) the same, lower.
        sense: (nx + m,) daqp senses (equality on J_0's rows).
        T_s: (N·ns, nx), t_s: (N·ns,) δs_1 … δs_N = T_s x + t_s.
        T_sigma: (3(N − 1), nx), t_sigma: (3(N − 1),) σ_1 … σ_{N−1} = T_σ x + t_σ.
    """

    H: np.ndarray
    f: np.ndarray
    A: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    sense: np.ndarray
    T_s: np.ndarray
    t_s: np.ndarray
    T_sigma: np.ndarray
    t_sigma: np.ndarray


def _columns(lay: Any) -> np.ndarray:
    """Z's columns of x = [v | ν] (the v block, then the progress speeds if any)."""
    v = np.arange(lay.N * lay.n)
    if not lay.speeds:
        return v
    return np.concatenate((v, np.arange(lay.nu(1), lay.size)))


def condense(
    lay: Any, M: np.ndarray, q: np.ndarray, p_diag: np.ndarray, lo: np.ndarray, up: np.ndarray
) -> CondensedQP:
    """Condense the filled sparse-layout problem onto x (module docstring).

    Args:
        lay: The problem's :class:`~mmqp.resolve.mpc_qp.Layout`.
        M: (rows, size) the constraint matrix, dense.
        q: (size,) the cost vector.
        p_diag: (size,) the diagonal cost matrix's diagonal.
        lo: (rows,) lower row bounds.
        up: (rows,) upper row bounds.
    """
    N, n, ns = lay.N, lay.n, lay.ns
    cols = _columns(lay)
    nx = cols.size
    T_s, t_s = np.zeros((N * ns, nx)), np.zeros(N * ns)
    prev_T, prev_t = np.zeros((ns, nx)), np.zeros(ns)
    for k in range(N):  # δs_{k+1} = A_k δs_k + B_k v_k + rhs_k (M holds −A_k, −B_k)
        rows, block = lay.dynamics(k), slice(k * ns, (k + 1) * ns)
        T = np.zeros((ns, nx))
        T[:, k * n : (k + 1) * n] = -M[rows, lay.v(k)]
        t = lo[rows].copy()
        if k > 0:
            A_k = -M[rows, lay.ds(k)]
            T += A_k @ prev_T
            t += A_k @ prev_t
        T_s[block], t_s[block] = T, t
        prev_T, prev_t = T, t
    later = max(N - 1, 0)
    T_sig, t_sig = np.zeros((3 * later, nx)), np.zeros(3 * later)
    for k in range(1, N):  # σ_k = J̄_k v_k + E_k δs_k − Σ C ν − r_k
        rows, block, ds = lay.task(k), slice(3 * (k - 1), 3 * k), slice((k - 1) * ns, k * ns)
        E = M[rows, lay.ds(k)]
        T = E @ T_s[ds]
        T[:, k * n : (k + 1) * n] += M[rows, lay.v(k)]
        if lay.speeds:
            T[:, N * n :] += M[rows, lay.nu(1) :]
        T_sig[block], t_sig[block] = T, E @ t_s[ds] - lo[rows]
    w_sigma = np.concatenate([p_diag[lay.sigma(k)] for k in range(1, N)]) if later else np.zeros(0)
    weighted = T_sig * w_sigma[:, None]
    H = T_sig.T @ weighted
    H[np.arange(nx), np.arange(nx)] += p_diag[cols]
    H = 0.5 * (H + H.T)
    f = q[cols] + weighted.T @ t_sig
    # rows: this tick's task (equality), then the predicted states' finite bounds
    box = lay.box.start
    ds_lo, ds_up = lo[box + N * n : box + N * (n + ns)], up[box + N * n : box + N * (n + ns)]
    bounded = np.flatnonzero((ds_lo > -DAQP_INFINITY) | (ds_up < DAQP_INFINITY))
    task0 = lay.task(0)
    A = np.vstack((np.hstack((M[task0, lay.v(0)], np.zeros((3, nx - n)))), T_s[bounded]))
    x_lo, x_up = lo[box + cols], up[box + cols]
    upper = np.concatenate((x_up, up[task0], ds_up[bounded] - t_s[bounded]))
    lower = np.concatenate((x_lo, lo[task0], ds_lo[bounded] - t_s[bounded]))
    sense = np.zeros(upper.size, dtype=np.intc)
    sense[nx : nx + 3] = DAQP_EQUALITY
    return CondensedQP(H, f, A, upper, lower, sense, T_s, t_s, T_sig, t_sig)


def expand(lay: Any, problem: CondensedQP, x: np.ndarray) -> np.ndarray:
    """Return z (size,) in the sparse layout from the condensed solution x."""
    z = np.empty(lay.size)
    N, n, ns = lay.N, lay.n, lay.ns
    z[: N * n] = x[: N * n]
    z[N * n : N * (n + ns)] = problem.T_s @ x + problem.t_s
    z[N * (n + ns) : N * (n + ns) + problem.t_sigma.size] = problem.T_sigma @ x + problem.t_sigma
    if lay.speeds:
        z[lay.nu(1) :] = x[N * n :]
    return z


def solve_condensed(
    problem: CondensedQP, settings: Mapping[str, Any]
) -> tuple[np.ndarray | None, str, int]:
    """Solve the condensed problem with daqp from an empty working set.

    Returns:
        ``(x, "ok", iterations)``, or ``(None, status, iterations)`` on a failure.
    """
    import daqp

    from .native import DAQP_EXITFLAGS

    model = daqp.Model()
    model.settings = dict(settings)
    upper = np.clip(problem.upper, -DAQP_INFINITY, DAQP_INFINITY)
    lower = np.clip(problem.lower, -DAQP_INFINITY, DAQP_INFINITY)
    flag, _ = model.setup(problem.H, problem.f, problem.A, upper, lower, problem.sense.copy())
    if flag < 0:
        return None, f"daqp setup exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})", 0
    x, _, flag, info = model.solve()
    iterations = int(info.get("iterations", 0)) if isinstance(info, dict) else 0
    if flag <= 0 or not np.all(np.isfinite(x)):
        return None, f"daqp exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})", iterations
    return np.array(x, dtype=float), "ok", iterations
