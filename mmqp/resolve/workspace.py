"""The preallocated problem data of :class:`~mmqp.resolve.qp.WeightedQP`, one per shape.

Decision variable x = v (n,), or x = [v, σ] (n + m,) with the slack on::

    P = W (or blkdiag(W, ρ I)),  q = −W v0 (or [−W v0, 0]),  A = J (or [J, I]),  A x = b
    g_lower ≤ G x ≤ g_upper   (k general rows on v: the wheels' rim speeds, if any)

A :class:`Workspace` holds P, q, A, G and the stacked bound vectors of daqp,
``upper = [ub, b, g_upper]`` and ``lower = [lb, b, g_lower]``, with A and G the
leading and trailing rows of one matrix ``rows = [A; G]`` (daqp's general rows:
sense 5, equality, on A's, 0, two-sided inequality, on G's); the box, task and
row vectors are views into them, so filling them once a tick serves both the
native daqp path (:mod:`mmqp.resolve.native`) and the ``qpsolvers.Problem`` of
every other backend (:meth:`Workspace.problem`, G x ≤ h with G stacked over −G).
P (and so daqp's H) and G never change, since W and the rows are fixed per
resolver.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse

__all__ = ["DAQP_EQUALITY", "Workspace"]

#: daqp constraint sense of an equality row.
DAQP_EQUALITY = 5


class Workspace:
    """Preallocated problem data of one shape (n velocities, m task rows, slack on/off).

    Args:
        w: (n,) positive diagonal of W.
        m: Number of task rows.
        slack: Whether x holds the task slack σ (m,) after v.
        rho: Slack weight ρ (used only with ``slack``).
        G: (k, n) general rows on v (constant), or None for none.
        g_limit: ((k,), (k,)) their lower and upper bounds (with G).

    Attributes:
        n, m, N: Velocities, task rows and decision variables (n or n + m).
        P: (N, N) cost matrix; q: (N,) cost vector; A: (m, N) task rows.
        k: Number of general rows; G: (k, N) those rows (zero on σ and beyond v).
        rows: (m + k, N) A stacked over G (daqp's general rows; A and G are views).
        upper, lower: (N + m + k,) stacked bounds [ub, b, g_upper] and
            [lb, b, g_lower] (±inf: none).
        g_upper, g_lower: (k,) views of the general rows' bounds.
        sense: (N + m + k,) pristine daqp constraint senses (equality for the task rows).
        gap_lower, gap_upper: (n,) scratch arrays (distances to the bounds).
        reset: The next native solve starts from an empty working set.
        bounded: Whether the last tick written had box bounds (a change sets reset).
        x_prev: Last solution, for qpsolvers' ``initvals`` (None: none).
        model: The ``daqp.Model`` once set up (None before).
    """

    def __init__(
        self,
        w: np.ndarray,
        m: int,
        slack: bool,
        rho: float,
        G: np.ndarray | None = None,
        g_limit: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        n = w.size
        N = n + (m if slack else 0)
        k = 0 if G is None else int(G.shape[0])
        self.n, self.m, self.N, self.k, self.slack = n, m, N, k, slack
        self.P = np.zeros((N, N))
        self.P[np.arange(n), np.arange(n)] = w
        self.q = np.zeros(N)
        self.rows = np.zeros((m + k, N))
        self.A = self.rows[:m]
        self.G = self.rows[m:]
        self.upper = np.full(N + m + k, math.inf)
        self.lower = np.full(N + m + k, -math.inf)
        if slack:
            self.P[np.arange(n, N), np.arange(n, N)] = rho
            self.A[:, n:] = np.eye(m)
        self.sense = np.zeros(N + m + k, dtype=np.intc)  # pristine: copied when resetting
        self.sense[N : N + m] = DAQP_EQUALITY
        self.g_upper, self.g_lower = self.upper[N + m :], self.lower[N + m :]
        if G is not None:
            self.set_rows(G, g_limit)
        # views written every tick
        self.neg_w = -np.asarray(w, dtype=float)
        self.q_v = self.q[:n]
        self.A_v = self.A[:, :n]
        self.ub, self.lb = self.upper[:n], self.lower[:n]
        self.b_upper, self.b_lower = self.upper[N : N + m], self.lower[N : N + m]
        self.gap_lower, self.gap_upper = np.empty(n), np.empty(n)  # scratch: active bounds
        self.P_csc: Any = None  # P as CSC for sparse-only backends, once needed
        self.model: Any = None  # daqp.Model once set up
        self.reset = True  # the next native solve starts from an empty working set
        self.bounded = False  # whether the last tick had bounds (a change resets)
        self.x_prev: np.ndarray | None = None  # last solution, for qpsolvers' initvals

    def set_rows(self, G: np.ndarray, g_limit: tuple[np.ndarray, np.ndarray] | None) -> None:
        """Write the k general rows G (k, n') on the first n' ≤ N variables and their bounds."""
        if g_limit is None:
            raise ValueError("general rows need their bounds (lower, upper)")
        self.G[:, : G.shape[1]] = G
        self.g_lower[...] = g_limit[0]
        self.g_upper[...] = g_limit[1]

    def inequalities(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Return the general rows as G' x ≤ h' (G stacked over −G, finite sides), or None."""
        if not self.k:
            return None
        up, lo = np.isfinite(self.g_upper), np.isfinite(self.g_lower)
        G = np.vstack([self.G[up], -self.G[lo]])
        h = np.concatenate([self.g_upper[up], -self.g_lower[lo]])
        return G, h

    def problem(self, bounded: bool, *, copy: bool, sparse: bool = False) -> qpsolvers.Problem:
        """Return the problem: dense copies (``copy``), or for solving.

        Backends that only take sparse matrices (osqp, clarabel, …, ``sparse``) get
        P and A as CSC (P converted once per workspace), which qpsolvers would do
        every call.

        Args:
            bounded: Include the box bounds lb ≤ x ≤ ub (N,) (else None).
            copy: Give the problem its own dense copies (safe to keep).
            sparse: Without ``copy``, give P and A as CSC.
        """
        N = self.N
        lb = ub = None
        if bounded:
            lb, ub = self.lower[:N], self.upper[:N]
            if copy:
                lb, ub = lb.copy(), ub.copy()
        if copy:
            P, A = self.P.copy(), self.A.copy()
        elif sparse:
            if self.P_csc is None:
                self.P_csc = scipy.sparse.csc_matrix(self.P)
            P, A = self.P_csc, scipy.sparse.csc_matrix(self.A)
        else:
            P, A = self.P, self.A
        G = h = None
        rows = self.inequalities()
        if rows is not None:
            G, h = rows
            if sparse and not copy:
                G = scipy.sparse.csc_matrix(G)
        return qpsolvers.Problem(P, self.q.copy(), G, h, A, self.b_upper.copy(), lb, ub)
