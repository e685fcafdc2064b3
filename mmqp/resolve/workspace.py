"""The preallocated problem data of :class:`~mmqp.resolve.qp.WeightedQP`, one per shape.

Decision variable x = v (n,), or x = [v, σ] (n + m,) with the slack on::

    P = W (or blkdiag(W, ρ I)),  q = −W v0 (or [−W v0, 0]),  A = J (or [J, I]),  A x = b

A :class:`Workspace` holds P, q, A and the stacked bound vectors of daqp,
``upper = [ub, b]`` and ``lower = [lb, b]``; the box and task vectors are views
into them, so filling them once a tick serves both the native daqp path
(:mod:`mmqp.resolve.native`) and the ``qpsolvers.Problem`` of every other
backend (:meth:`Workspace.problem`). P (and so daqp's H) never changes, since W
is fixed per resolver.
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

    Attributes:
        n, m, N: Velocities, task rows and decision variables (n or n + m).
        P: (N, N) cost matrix; q: (N,) cost vector; A: (m, N) task rows.
        upper, lower: (N + m,) stacked bounds [ub, b] and [lb, b] (±inf: none).
        sense: (N + m,) pristine daqp constraint senses (equality for the task rows).
        gap_lower, gap_upper: (n,) scratch arrays (distances to the bounds).
        reset: The next native solve starts from an empty working set.
        bounded: Whether the last tick written had box bounds (a change sets reset).
        x_prev: Last solution, for qpsolvers' ``initvals`` (None: none).
        model: The ``daqp.Model`` once set up (None before).
    """

    def __init__(self, w: np.ndarray, m: int, slack: bool, rho: float) -> None:
        n = w.size
        N = n + (m if slack else 0)
        self.n, self.m, self.N, self.slack = n, m, N, slack
        self.P = np.zeros((N, N))
        self.P[np.arange(n), np.arange(n)] = w
        self.q = np.zeros(N)
        self.A = np.zeros((m, N))
        self.upper = np.full(N + m, math.inf)
        self.lower = np.full(N + m, -math.inf)
        if slack:
            self.P[np.arange(n, N), np.arange(n, N)] = rho
            self.A[:, n:] = np.eye(m)
        self.sense = np.zeros(N + m, dtype=np.intc)  # pristine: copied when resetting
        self.sense[N:] = DAQP_EQUALITY
        # views written every tick
        self.neg_w = -np.asarray(w, dtype=float)
        self.q_v = self.q[:n]
        self.A_v = self.A[:, :n]
        self.ub, self.lb = self.upper[:n], self.lower[:n]
        self.b_upper, self.b_lower = self.upper[N:], self.lower[N:]
        self.gap_lower, self.gap_upper = np.empty(n), np.empty(n)  # scratch: active bounds
        self.P_csc: Any = None  # P as CSC for sparse-only backends, once needed
        self.model: Any = None  # daqp.Model once set up
        self.reset = True  # the next native solve starts from an empty working set
        self.bounded = False  # whether the last tick had bounds (a change resets)
        self.x_prev: np.ndarray | None = None  # last solution, for qpsolvers' initvals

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
        return qpsolvers.Problem(P, self.q.copy(), None, None, A, self.b_upper.copy(), lb, ub)
