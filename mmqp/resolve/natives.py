"""Native paths of the other backends: one solver object per workspace, updated in place.

:func:`native_solver` returns the solver of a backend for a
:class:`~mmqp.resolve.workspace.Workspace`; :meth:`NativeSolver.solve` writes
nothing but the tick's data into it (the workspace's buffers, laid out once)
and returns x (its own array) or the backend's status. The cost matrix P never
changes, so it is factored or handed over once. A solver is set up again when
the pattern of finite bounds changes (quadprog and clarabel take the finite
bounds as inequality rows) or after a failure (the workspace's ``reset``).

* osqp: ``OSQP.setup`` once with A stacked over I (l = [b, lb], u = [b, ub]),
  then ``update(q, l, u, Ax)`` in the fixed sparsity pattern; warm-started
  from the previous solution (OSQP's default) with the project's tight
  tolerances and polishing (:data:`~mmqp.resolve.backends.BACKEND_SETTINGS`).
* proxqp: ``proxqp.dense.QP`` with box constraints, ``update`` + ``solve``,
  each solve from proxsuite's equality-constrained initial guess (cold): warm
  starts from the previous result after a change of the box returned "primal
  infeasible" on feasible ticks here, and the project's backend notes saw them
  return wrong points at looser tolerances.
* piqp: ``DenseSolver`` set up once, ``update`` + ``solve``.
* clarabel: ``DefaultSolver`` with presolve off (data updates need it), the box
  as non-negative cone rows, infinite bounds left out.
* quadprog: one ``solve_qp`` call a tick (no state to reuse), on the constraint
  matrix of the finite-bound pattern built once.

Every native solution except daqp's is checked in full by the resolver (task
and box to :data:`~mmqp.resolve.qp.FEASIBILITY_TOLERANCE`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse

from .workspace import Workspace

__all__ = ["NATIVE_SOLVERS", "NativeSolver", "native_solver", "solve_native"]

#: OSQP's status value of a solved problem ("solved inaccurate" is not accepted).
OSQP_SOLVED = 1


class NativeSolver(ABC):
    """A backend's solver set up for one workspace and one pattern of finite bounds.

    Args:
        ws: The workspace (its P, shape and current bounds fix the setup).
        settings: The backend's settings.
    """

    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        self.settings = dict(settings)
        self.finite_lower = np.isfinite(ws.lower[: ws.N])
        self.finite_upper = np.isfinite(ws.upper[: ws.N])

    def fits(self, ws: Workspace) -> bool:
        """Whether the workspace's finite bounds have the pattern this solver was set up for."""
        return True

    @abstractmethod
    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        """Solve the workspace's current problem: ``(x, "ok")`` or ``(None, status)``."""

    def _same_pattern(self, ws: Workspace) -> bool:
        return np.array_equal(np.isfinite(ws.lower[: ws.N]), self.finite_lower) and (
            np.array_equal(np.isfinite(ws.upper[: ws.N]), self.finite_upper)
        )

    def _inequalities(self, ws: Workspace) -> np.ndarray:
        """(k, N) rows G of G x ≤ h for the finite bounds: +I for upper, −I for lower."""
        eye = np.eye(ws.N)
        return np.vstack([eye[self.finite_upper], -eye[self.finite_lower]])

    def _h(self, ws: Workspace) -> np.ndarray:
        N = ws.N
        return np.concatenate([ws.upper[:N][self.finite_upper], -ws.lower[:N][self.finite_lower]])


class _Osqp(NativeSolver):
    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        import osqp

        super().__init__(ws, settings)
        m, N = ws.m, ws.N
        pattern = scipy.sparse.csc_matrix(np.vstack([np.ones((m, N)), np.eye(N)]))
        self._cols = np.repeat(np.arange(N), np.diff(pattern.indptr))
        self._rows = pattern.indices
        self._stack = np.vstack([ws.A, np.eye(N)])
        self._l, self._u = np.empty(m + N), np.empty(m + N)
        self._fill(ws)
        pattern.data[:] = self._stack[self._rows, self._cols]
        options = {k: v for k, v in self.settings.items() if k != "raise_error"}
        self._solver = osqp.OSQP()
        self._solver.setup(
            P=scipy.sparse.csc_matrix(ws.P), q=ws.q, A=pattern, l=self._l, u=self._u,
            verbose=False, **options,
        )  # fmt: skip

    def _fill(self, ws: Workspace) -> None:
        m, N = ws.m, ws.N
        self._stack[:m] = ws.A
        self._l[:m], self._l[m:] = ws.b_lower, ws.lower[:N]
        self._u[:m], self._u[m:] = ws.b_upper, ws.upper[:N]

    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        self._fill(ws)
        Ax = self._stack[self._rows, self._cols]
        self._solver.update(q=ws.q, l=self._l, u=self._u, Ax=Ax)
        result = self._solver.solve(raise_error=False)
        if result.info.status_val != OSQP_SOLVED:
            return None, f"osqp: {result.info.status}"
        return np.array(result.x, dtype=float), "ok"


class _Proxqp(NativeSolver):
    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        from proxsuite import proxqp

        super().__init__(ws, settings)
        self._proxqp = proxqp
        self._qp = proxqp.dense.QP(ws.N, ws.m, 0, True)
        for key, value in self.settings.items():
            setattr(self._qp.settings, key, value)
        N = ws.N
        self._qp.init(ws.P, ws.q, ws.A, ws.b_upper, None, None, None, ws.lower[:N], ws.upper[:N])
        self._solved_once = False

    def fits(self, ws: Workspace) -> bool:
        return self._same_pattern(ws)

    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        N, qp = ws.N, self._qp
        if self._solved_once:
            qp.update(g=ws.q, A=ws.A, b=ws.b_upper, l_box=ws.lower[:N], u_box=ws.upper[:N])
        self._solved_once = True
        qp.solve()
        status = qp.results.info.status
        if status != self._proxqp.PROXQP_SOLVED:
            return None, f"proxqp: {status}"
        return qp.results.x.copy(), "ok"


class _Piqp(NativeSolver):
    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        import piqp

        super().__init__(ws, settings)
        self._piqp = piqp
        self._solver = piqp.DenseSolver()
        for key, value in self.settings.items():
            setattr(self._solver.settings, key, value)
        N = ws.N
        self._A = np.asfortranarray(ws.A)
        self._solver.setup(
            np.asfortranarray(ws.P), ws.q, self._A, ws.b_upper,
            x_l=ws.lower[:N], x_u=ws.upper[:N],
        )  # fmt: skip
        self._fresh = True

    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        N = ws.N
        if not self._fresh:
            self._A[...] = ws.A
            self._solver.update(c=ws.q, A=self._A, b=ws.b_upper, x_l=ws.lower[:N], x_u=ws.upper[:N])
        self._fresh = False
        status = self._solver.solve()
        if status != self._piqp.PIQP_SOLVED:
            return None, f"piqp: {status}"
        return self._solver.result.x.copy(), "ok"


class _Clarabel(NativeSolver):
    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        import clarabel

        super().__init__(ws, settings)
        self._clarabel = clarabel
        m, N = ws.m, ws.N
        G = self._inequalities(ws)
        pattern = scipy.sparse.csc_matrix(np.vstack([np.ones((m, N)), G]))
        self._cols = np.repeat(np.arange(N), np.diff(pattern.indptr))
        self._rows = pattern.indices
        self._stack = np.vstack([ws.A, G])
        pattern.data[:] = self._stack[self._rows, self._cols]
        options = clarabel.DefaultSettings()
        options.verbose = False
        options.presolve_enable = False
        for key, value in self.settings.items():
            setattr(options, key, value)
        cones = [clarabel.ZeroConeT(m)]
        if G.shape[0]:
            cones.append(clarabel.NonnegativeConeT(G.shape[0]))
        status = clarabel.SolverStatus
        self._accepted = (status.Solved, status.AlmostSolved)
        self._solver = clarabel.DefaultSolver(
            scipy.sparse.csc_matrix(ws.P), ws.q, pattern, self._rhs(ws), cones, options
        )
        self._fresh = True

    def _rhs(self, ws: Workspace) -> np.ndarray:
        return np.concatenate([ws.b_upper, self._h(ws)])

    def fits(self, ws: Workspace) -> bool:
        return self._same_pattern(ws)

    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        if not self._fresh:
            self._stack[: ws.m] = ws.A
            Ax = self._stack[self._rows, self._cols]
            self._solver.update(q=ws.q, A=Ax, b=self._rhs(ws))
        self._fresh = False
        solution = self._solver.solve()
        if solution.status not in self._accepted:  # an almost-solved x is checked in full
            return None, f"clarabel: {solution.status}"
        return np.array(solution.x, dtype=float), "ok"


class _Quadprog(NativeSolver):
    def __init__(self, ws: Workspace, settings: Mapping[str, Any]) -> None:
        super().__init__(ws, settings)
        G = self._inequalities(ws)
        self._C = np.hstack([ws.A.T, -G.T])  # quadprog: Cᵀ x ≥ c, the first m equalities
        self._c = np.empty(self._C.shape[1])

    def fits(self, ws: Workspace) -> bool:
        return self._same_pattern(ws)

    def solve(self, ws: Workspace) -> tuple[np.ndarray | None, str]:
        import quadprog

        m = ws.m
        self._C[:, :m] = ws.A.T
        self._c[:m] = ws.b_upper
        self._c[m:] = -self._h(ws)
        try:
            x = quadprog.solve_qp(ws.P, -ws.q, self._C, self._c, m)[0]
        except ValueError as exc:  # "constraints are inconsistent", "matrix G is not positive"
            return None, f"quadprog: {exc}"
        return x, "ok"


#: Backends with a native solver here (daqp's is :mod:`mmqp.resolve.native`).
NATIVE_SOLVERS: Mapping[str, type[NativeSolver]] = {
    "clarabel": _Clarabel,
    "osqp": _Osqp,
    "piqp": _Piqp,
    "proxqp": _Proxqp,
    "quadprog": _Quadprog,
}


def native_solver(backend: str, ws: Workspace, settings: Mapping[str, Any]) -> NativeSolver:
    """Return the workspace's native solver of ``backend``, set up (again) where needed.

    Args:
        backend: A key of :data:`NATIVE_SOLVERS`.
        ws: The tick's problem data, already written; after a failure (its
            ``reset``) or a change in the pattern of finite bounds the solver is
            set up anew from it.
        settings: The backend's settings.
    """
    solver = ws.model
    if solver is None or ws.reset or not solver.fits(ws):
        solver = ws.model = NATIVE_SOLVERS[backend](ws, settings)
    return solver


def solve_native(
    backend: str, ws: Workspace, settings: Mapping[str, Any]
) -> tuple[np.ndarray | None, str]:
    """Solve the workspace's problem with the native solver of ``backend``.

    Non-finite data (NaN or inf in J, b or v0) is refused before the solver sees
    it: an iterative backend would spend its whole iteration budget on it.

    Returns:
        ``(x, "ok")`` with x (N,) its own array, or ``(None, status)``.
    """
    if not math.isfinite(float(ws.q.sum() + ws.A.sum() + ws.b_upper.sum())):
        return None, f"{backend}: non-finite problem data (NaN or inf in J, b or v0)"
    return native_solver(backend, ws, settings).solve(ws)
