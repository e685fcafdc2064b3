"""The QP of the ``mpc`` resolver in its sparse layout, filled in place every tick.

Decision variable (N steps, n inputs, ns states, 3 task rows)::

    z = [v_0 … v_{N−1} | δs_1 … δs_N | σ_1 … σ_{N−1} | ν_1 … ν_{N−1}]

    minimise   Σ_k (dt_k/dt_0) [½ (v_k − v0_k)ᵀ W (v_k − v0_k) + ½ μ (v_k − v̄_k)ᵀ W (v_k − v̄_k)
                                + ½ ρ ‖σ_k‖² − π ν_k]
    subject to δs_{k+1} − A_k δs_k − B_k v_k = −B_k v̄_k        (k = 0 … N−1, δs_0 = 0)
               J_0 v_0 = b                                        (this tick's task, exact)
               J̄_k v_k + E_k δs_k − σ_k − Σ_j C_kj ν_j = r_k      (k = 1 … N−1)
               lb_k ≤ v_k ≤ ub_k,   lδ_k ≤ δs_k ≤ uδ_k,   lν_k ≤ ν_k ≤ uν_k

The progress speeds ν_k and their price π exist only when the resolver chooses
the timing (``mpc_speed`` other than ``law``); C_kj is then non-zero for
1 ≤ j ≤ k (the step's own tangent, and the earlier steps' progress moving the
path point the error term aims at).

(:mod:`mmqp.resolve.mpc` says what E_k, r_k, the nominal inputs v̄_k, the
proximal weight μ and the bounds are). With N = 1 (μ is then 0) it is the QP of
eq. (11)'s mirror, ½ (v − v0)ᵀ W (v − v0) s.t. J v = b and the
tick's box (the δs_1 rows only carry the predicted state, which no cost or
task row reads).

The constraint matrix has a fixed sparsity pattern (the pattern of A_k and B_k,
dense task blocks, identity rows for the box); it is filled block by block,
densely. This layout is the problem's statement (its :meth:`HorizonQP.matrices`
are what a failure report carries, and what the tests check a solution
against); the solve condenses it onto the inputs and solves that exactly with
daqp (:mod:`mmqp.resolve.mpc_condensed`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse

from .mpc_condensed import condense, expand, solve_condensed
from .mpc_model import Prediction

__all__ = ["HORIZON_SETTINGS", "INFINITY", "HorizonQP", "Layout", "TaskRows"]

#: What stands for an infinite bound in the problem's data.
INFINITY = 1e20

#: daqp settings of the horizon QP (primal_tol as for the per-tick QP: an inactive
#: bound could otherwise be crossed by up to daqp's default 1e-6).
HORIZON_SETTINGS: Mapping[str, Any] = {"primal_tol": 1e-9}


class Layout(NamedTuple):
    """Where each block lives in z and in the constraint rows.

    Attributes:
        N: Steps.
        n: Inputs per step.
        ns: States per step.
        size: Length of z.
        rows: Number of constraint rows.
        speeds: Whether z ends with the N − 1 progress speeds ν_k.
    """

    N: int
    n: int
    ns: int
    size: int
    rows: int
    speeds: bool = False

    def v(self, k: int) -> slice:
        """Columns of v_k."""
        return slice(k * self.n, (k + 1) * self.n)

    def ds(self, k: int) -> slice:
        """Columns of δs_k (k = 1 … N)."""
        start = self.N * self.n + (k - 1) * self.ns
        return slice(start, start + self.ns)

    def sigma(self, k: int) -> slice:
        """Columns of σ_k (k = 1 … N − 1)."""
        start = self.N * (self.n + self.ns) + (k - 1) * 3
        return slice(start, start + 3)

    def nu(self, k: int) -> int:
        """Column of ν_k (k = 1 … N − 1; only with ``speeds``)."""
        return self.N * (self.n + self.ns) + 3 * (self.N - 1) + k - 1

    def dynamics(self, k: int) -> slice:
        """Rows of the step k → k + 1."""
        return slice(k * self.ns, (k + 1) * self.ns)

    def task(self, k: int) -> slice:
        """Rows of the task at step k."""
        start = self.N * self.ns + 3 * k
        return slice(start, start + 3)

    @property
    def box(self) -> slice:
        """The identity rows of the bounds on z."""
        start = self.N * (self.ns + 3)
        return slice(start, start + self.size)

    @classmethod
    def of(cls, N: int, n: int, ns: int, speeds: bool = False) -> Layout:
        """The layout of N steps of n inputs and ns states (and N − 1 speeds)."""
        size = N * (n + ns) + 3 * (N - 1) + (N - 1 if speeds else 0)
        return cls(N, n, ns, size, N * (ns + 3) + size, speeds)


class TaskRows(NamedTuple):
    """The task rows and bounds of one tick (what is not in the :class:`Prediction`).

    Attributes:
        E: (N, 3, ns) E_k (row 0 unused).
        r: (N, 3) r_k; r_0 = b [m/s].
        v0: (N, n) secondary velocity at each step.
        lower: (N, n) lower bounds on v_k.
        upper: (N, n) upper bounds on v_k.
        ds_lower: (N, ns) lower bounds on δs_{k+1}.
        ds_upper: (N, ns) upper bounds on δs_{k+1}.
        progress: (N, 3, N − 1) C_kj, the task rows' coefficients on ν_j, or None
            (the speed law's timing: no progress speeds).
        nu_lower: (N − 1,) lower bounds on ν_1 … ν_{N−1} [m/s], or None.
        nu_upper: (N − 1,) upper bounds on ν_1 … ν_{N−1} [m/s], or None.
    """

    E: np.ndarray
    r: np.ndarray
    v0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    ds_lower: np.ndarray
    ds_upper: np.ndarray
    progress: np.ndarray | None = None
    nu_lower: np.ndarray | None = None
    nu_upper: np.ndarray | None = None


def _pattern(lay: Layout) -> np.ndarray:
    """The structural non-zeros (rows, size) of the constraint matrix, as a bool mask."""
    mask = np.zeros((lay.rows, lay.size), dtype=bool)
    ns, n = lay.ns, lay.n
    a_mask = np.eye(ns, dtype=bool)
    a_mask[0, 2] = a_mask[1, 2] = True
    b_mask = np.zeros((ns, n), dtype=bool)
    b_mask[:2, :2] = True
    b_mask[2, 1] = True
    b_mask[3:, 2:] = np.eye(n - 2, dtype=bool)
    for k in range(lay.N):
        rows = lay.dynamics(k)
        mask[rows, lay.ds(k + 1)] |= np.eye(ns, dtype=bool)
        if k > 0:
            mask[rows, lay.ds(k)] |= a_mask
        mask[rows, lay.v(k)] |= b_mask
        mask[lay.task(k), lay.v(k)] = True
        if k > 0:
            mask[lay.task(k), lay.ds(k)] = True
            mask[lay.task(k), lay.sigma(k)] = np.eye(3, dtype=bool)
            if lay.speeds:
                mask[lay.task(k), lay.nu(1) : lay.nu(k) + 1] = True
    mask[lay.box, :] = np.eye(lay.size, dtype=bool)
    return mask


class HorizonQP:
    """The horizon QP of N steps, filled each tick and solved condensed by daqp.

    Args:
        weights: (n,) diagonal of W (> 0).
        dts: (N,) step lengths [s].
        ns: States per step.
        slack_weight: ρ of the later steps' task slack.
        settings: daqp settings, merged over :data:`HORIZON_SETTINGS`.
        proximal_weight: μ ≥ 0 of the pull towards the nominal inputs (N > 1 only).
        speed_price: π, the price of progress [cost per m/s of a one-tick step], or
            None for no progress speeds (the speed law's timing).
    """

    def __init__(
        self,
        weights: np.ndarray,
        dts: np.ndarray,
        ns: int,
        slack_weight: float,
        settings: Mapping[str, Any] | None = None,
        proximal_weight: float = 0.0,
        speed_price: float | None = None,
    ) -> None:
        n, N = weights.size, dts.size
        self.layout = lay = Layout.of(N, n, ns, speed_price is not None and N > 1)
        self.settings = {**HORIZON_SETTINGS, **(dict(settings) if settings else {})}
        pattern = scipy.sparse.csc_matrix(_pattern(lay).astype(float))
        self._rows = pattern.indices
        self._cols = np.repeat(np.arange(lay.size), np.diff(pattern.indptr))
        self._pattern = pattern
        self._dense = np.zeros((lay.rows, lay.size))
        for k in range(N):  # the constant blocks: I on δs_{k+1}, −I on σ_k, the box
            self._dense[lay.dynamics(k), lay.ds(k + 1)] = np.eye(ns)
            if k > 0:
                self._dense[lay.task(k), lay.sigma(k)] = -np.eye(3)
        self._dense[lay.box, :] = np.eye(lay.size)
        scale = dts / dts[0]
        prox = proximal_weight if N > 1 else 0.0  # one step: eq. (11)'s QP mirror, exactly
        diag = np.zeros(lay.size)
        for k in range(N):
            diag[lay.v(k)] = scale[k] * (1.0 + prox) * weights
            if k > 0:
                diag[lay.sigma(k)] = scale[k] * slack_weight
        self._w = [scale[k] * weights for k in range(N)]
        self._w_prox = [prox * w for w in self._w]
        nz = np.flatnonzero(diag)
        self._p_diag = diag
        self._P = scipy.sparse.csc_matrix((diag[nz], (nz, nz)), shape=(lay.size, lay.size))
        self._q = np.zeros(lay.size)
        if lay.speeds:
            for k in range(1, N):
                self._q[lay.nu(k)] = -scale[k] * float(speed_price)  # type: ignore[arg-type]
        self._l, self._u = np.empty(lay.rows), np.empty(lay.rows)
        self.iterations = 0

    def fill(self, pred: Prediction, J0: np.ndarray, task: TaskRows) -> None:
        """Write one tick's data into the dense matrix, q, l and u."""
        lay, M, lo, up = self.layout, self._dense, self._l, self._u
        for k in range(lay.N):
            rows = lay.dynamics(k)
            if k > 0:
                M[rows, lay.ds(k)] = -pred.A[k]
            M[rows, lay.v(k)] = -pred.B[k]
            rhs = -pred.B[k] @ pred.inputs[k]
            lo[rows] = rhs
            up[rows] = rhs
            trow = lay.task(k)
            M[trow, lay.v(k)] = J0 if k == 0 else pred.J[k]
            if k > 0:
                M[trow, lay.ds(k)] = task.E[k]
                if lay.speeds and task.progress is not None:
                    M[trow, lay.nu(1) : lay.nu(k) + 1] = -task.progress[k, :, :k]
            lo[trow] = task.r[k]
            up[trow] = task.r[k]
            self._q[lay.v(k)] = -self._w[k] * task.v0[k] - self._w_prox[k] * pred.inputs[k]
        box = lay.box.start
        N, n, ns = lay.N, lay.n, lay.ns
        lo[box : box + N * n] = task.lower.ravel()
        up[box : box + N * n] = task.upper.ravel()
        lo[box + N * n : box + N * (n + ns)] = task.ds_lower.ravel()
        up[box + N * n : box + N * (n + ns)] = task.ds_upper.ravel()
        lo[box + N * (n + ns) :] = -INFINITY
        up[box + N * (n + ns) :] = INFINITY
        if lay.speeds and task.nu_lower is not None and task.nu_upper is not None:
            lo[box + lay.nu(1) :] = task.nu_lower
            up[box + lay.nu(1) :] = task.nu_upper
        np.clip(lo, -INFINITY, INFINITY, out=lo)
        np.clip(up, -INFINITY, INFINITY, out=up)

    def solve(self) -> tuple[np.ndarray | None, str]:
        """Solve the filled problem: ``(z, "ok")`` or ``(None, daqp's status)``.

        The problem is condensed onto the inputs and solved exactly by daqp
        (:mod:`mmqp.resolve.mpc_condensed`); z is given back in this layout.
        """
        lay = self.layout
        problem = condense(lay, self._dense, self._q, self._p_diag, self._l, self._u)
        x, status, self.iterations = solve_condensed(problem, self.settings)
        if x is None:
            return None, status
        return expand(lay, problem, x), "ok"

    def reset(self) -> None:
        """Nothing to forget: every solve starts from an empty working set."""

    def matrices(self) -> dict[str, Any]:
        """Return the current problem (P, q, A, l, u) as copies, for a failure report."""
        A = scipy.sparse.csc_matrix(self._pattern, copy=True)
        A.data[:] = self._dense[self._rows, self._cols]
        return {"P": self._P.copy(), "q": self._q.copy(), "A": A, "l": self._l.copy(),
                "u": self._u.copy()}  # fmt: skip
