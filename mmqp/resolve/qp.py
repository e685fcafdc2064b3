"""The weighted QP that mirrors eq. (11), with box bounds and an optional task slack.

Decision variable x = v (n,), or x = [v, σ] (n + m,) with the slack on::

    minimise    ½ (v − v0)ᵀ W (v − v0)  (+ ½ ρ ‖σ‖²)
    subject to  J v (+ σ) = b,          lb ≤ v ≤ ub

i.e. P = W (or blkdiag(W, ρ I)), q = −W v0 (or [−W v0, 0]), A = J (or [J, I]).
With W = I, no slack and no active bound the solution is eq. (11),
J⁺ b + (I − J⁺ J) v0; with W = diag(w) it is the weighted pseudo-inverse
W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹(b − J v0) + v0 (see :mod:`mmqp.resolve.pseudoinverse`). Where a
bound is active the QP keeps the task J v = b exactly and moves the redundancy
instead, which the closed form's saturation (one scaling of the whole command)
cannot do.

Backends. :meth:`WeightedQP.build` returns the problem as a
``qpsolvers.Problem`` (inspectable, and what every backend but the native one
solves through ``qpsolvers.solve_problem``): any installed qpsolvers backend is
accepted (``proxsuite`` is an alias of ``proxqp``). The default backend,
``daqp``, has a native path: one ``daqp.Model`` per problem shape, set up on the
first tick and then only ``update``-d (f, A, bounds; H = P never changes since W
is fixed per resolver), into preallocated buffers, warm-started from the
previous tick's working set.

Why daqp, measured with ``mmqp bench`` (paper robot, 10 000 problems from a
100 m run without bounds and 10 000 with bounds active, a 2-vCPU Xeon VM; the
README has the whole table). One solve with the data already built took,
through each backend's native API, daqp 14.7 µs, quadprog 22, clarabel 27, piqp
30, proxqp 45, osqp 71 (warm update) with no bound, and with bounds active daqp
17, quadprog 26, piqp 50, proxqp 55, clarabel 75, osqp 130; through
``qpsolvers.solve_problem`` quadprog 35 µs, daqp 39, piqp 57, proxqp 64,
clarabel 253, osqp 487 (no bound; with bounds active daqp 43, quadprog 62).
daqp is the fastest native solver, with or without active bounds, and exact:
an active-set method solves the KKT system of its final working set, so it is
~1e-15 from eq. (11) (the tests hold it to 1e-8). The whole resolver call
(build into the workspace + solve + Resolution) is about 2× the closed form's.

Backend settings (:data:`BACKEND_SETTINGS`, overridable per key with
``settings=``):

* osqp: ``eps_abs = eps_rel = 1e-10``, ``polishing = True``,
  ``polish_refine_iter = 10``, ``max_iter = 50000``, ``adaptive_rho_interval =
  25``, ``raise_error = False``.
  Measured on the paper robot (200 states with no bound active, 100 with
  some): at OSQP's defaults (eps 1e-3, no polishing) the solution was up to
  3.9e-4 from eq. (11) with no bound active and 2.4e-2 with bounds active;
  polishing alone fixed the first (~1e-15) but not the second (2.7e-3, the
  active set guessed at eps 1e-3 is sometimes wrong). With these settings
  OSQP was within 3e-13 everywhere in the tests (held to 1e-6 there).
  With ``slack=True`` on ticks whose bounds cut the task, OSQP still hit
  ``max_iter`` on 10–25 % of them (also at eps 1e-6 or 1e-8): the ρ = 1e6
  slack scaling is hard on ADMM; use an active-set backend there, or a fallback.
  ``adaptive_rho_interval``: at OSQP's default (0) the number of iterations
  between ρ updates is set from the measured setup time, so the iterates, the
  iteration count and even success depend on the machine's load. On one TIAGo
  state with a bound active (``mmqp bench --quick``) it hit ``max_iter``
  there, and converged in 9 700 iterations at a fixed 25; over 150 such states
  per robot 25 cut the largest count from 15 000 to 4 825 for a median of
  938 instead of 450 (about 10 % more time per solve).
  ``max_iter``: over the 10 000 bound-active problems of ``mmqp bench`` on
  TIAGo (the task velocity ×2) the median solve took 925 iterations, but the
  first ticks of the run, starting from rest, took up to 30 400 (cold) and more
  when warm-started from a distant state: at 20 000 one to five of them failed,
  at 50 000 none. The cap only costs time on such problems.
* proxqp: ``eps_abs = 1e-10, eps_rel = 0`` (its default 1e-5 left up to 5e-5
  with no bound active, 2e-4 with bounds active; these ≤ 8e-9).
* piqp: ``eps_abs``, ``eps_rel`` and the duality-gap tolerances 1e-12;
  clarabel: gap and feasibility tolerances 1e-12, ``tol_ktratio = 1e-10``.
  These interior-point methods approach an active bound from inside: at their
  defaults they stayed up to 2e-6 (piqp) and 9e-6 (clarabel) from the exact
  solution with bounds active, at 1e-10 still 2e-6 and 3e-7; at these
  settings ≤ 1.4e-8 and ≤ 3e-9, for about the same time.
* daqp: ``primal_tol = 1e-9`` (default 1e-6: an inactive bound could be
  violated by up to 1e-6).
* highs: ``time_limit = 1 s`` (the project's backend notes saw one slack
  problem not return within 60 s; HiGHS is not installed here, so untested).

Warm start: native daqp reuses the previous working set (reset after a
failure, or every tick with ``warm_start=False``); through qpsolvers the
previous x is passed as ``initvals`` to osqp and daqp only. proxqp is not
warm-started: the project's backend notes saw proxsuite 0.8.0 return "solved"
at wrong points after warm starts with changed bounds unless eps_abs ≤ 1e-9.
The others ignore initial values.

Failures. Every solution is checked: through qpsolvers, that it is finite and
meets J v (+ σ) = b and lb ≤ v ≤ ub to :data:`FEASIBILITY_TOLERANCE` (relative
to 1 + ‖b‖), and that the data is finite before solving (NaN would cost an
iterative backend its whole iteration budget); on the native daqp path, that it
is finite (daqp's exit flag is reliable, and the full test would cost 2 µs a
tick). A failure (no solution, NaN, a bad answer or a backend exception) raises
:class:`NoSolutionFound` carrying the problem and the backend's status, unless
``fallback`` says otherwise: ``"slack"`` solves the same tick again with the
slack on (status ``"fallback-slack"``), ``"pinv"`` returns the saturated
weighted pseudo-inverse ``PseudoInverse(weights=W)`` (status
``"fallback-pinv"``); each fallback logs a warning. With ``slack=True``
(ρ = :data:`DEFAULT_SLACK_WEIGHT` = 1e6 unless given) the problem is always
feasible (σ is free), so v stays within the bounds and σ reports what the task
lost. Eliminating σ = b − J v shows what ρ does when no bound is active:
v = v0 + W⁻¹Jᵀ(JW⁻¹Jᵀ + I/ρ)⁻¹(b − J v0), damped least squares with λ² = 1/ρ,
so a feasible task is missed by σ ≈ (JW⁻¹Jᵀ)⁻¹(b − J v0)/ρ, ~1e-6 m/s on these
robots away from singularities (the penalty-only form P = W + ρJᵀJ is worse
conditioned for the same effect). The status is ``"slack"`` when
‖σ‖∞ > :data:`SLACK_TOLERANCE` (the bounds cut the task), else ``"ok"``.

A resolver holds preallocated buffers and the daqp model: use one per thread.
"""

from __future__ import annotations

import importlib.metadata
import logging
import math
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import qpsolvers
import scipy.sparse

try:  # the default backend's native path; qpsolvers reports it missing otherwise
    import daqp
except ImportError:  # pragma: no cover - daqp is installed with mmqp[solvers]
    daqp = None

from ..errors import MmqpError, ParameterError
from .base import Bounds, NoSolutionFound, Resolution, Resolver
from .pseudoinverse import PseudoInverse

if TYPE_CHECKING:
    from ..robot import Robot
    from ..scenario import Scenario

__all__ = [
    "BACKEND_SETTINGS",
    "DEFAULT_ACTIVE_TOLERANCE",
    "DEFAULT_BACKEND",
    "DEFAULT_SLACK_WEIGHT",
    "FALLBACKS",
    "FEASIBILITY_TOLERANCE",
    "NATIVE_BACKENDS",
    "SLACK_TOLERANCE",
    "NoSolutionFound",
    "SolverNotFound",
    "WeightedQP",
    "available_backends",
    "from_scenario",
]

logger = logging.getLogger(__name__)

#: Backend used when none is named (see the module docstring for the measurement).
DEFAULT_BACKEND = "daqp"

#: Backends with a native (no qpsolvers) path.
NATIVE_BACKENDS = ("daqp",)

#: Slack weight ρ of ½ ρ ‖σ‖² [1/(m/s)² relative to W].
DEFAULT_SLACK_WEIGHT = 1e6

#: A component within this distance of a bound is reported active [m/s or rad/s].
DEFAULT_ACTIVE_TOLERANCE = 1e-7

#: ‖σ‖∞ above which a slack solution is reported as ``"slack"`` (task cut) [m/s].
SLACK_TOLERANCE = 1e-4

#: Largest accepted residual of J v (+ σ) = b and of the bounds, relative to 1 + data size.
FEASIBILITY_TOLERANCE = 1e-6

#: What to do when the backend fails.
FALLBACKS = ("raise", "slack", "pinv")

#: Settings given to each backend unless overridden (module docstring).
BACKEND_SETTINGS: Mapping[str, Mapping[str, Any]] = {
    "clarabel": {
        "tol_gap_abs": 1e-12,
        "tol_gap_rel": 1e-12,
        "tol_feas": 1e-12,
        "tol_ktratio": 1e-10,
    },
    "daqp": {"primal_tol": 1e-9},
    "highs": {"time_limit": 1.0},
    "osqp": {
        "eps_abs": 1e-10,
        "eps_rel": 1e-10,
        "polishing": True,
        "polish_refine_iter": 10,
        "max_iter": 50000,
        "adaptive_rho_interval": 25,  # fixed: OSQP's default (0) times its own setup
        "raise_error": False,  # report failures by status (and silence osqp 1.x's notice)
    },
    "piqp": {
        "eps_abs": 1e-12,
        "eps_rel": 1e-12,
        "eps_duality_gap_abs": 1e-12,
        "eps_duality_gap_rel": 1e-12,
    },
    "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
}

#: Other names accepted for a backend.
BACKEND_ALIASES = {"proxsuite": "proxqp"}

#: The pip package behind each qpsolvers backend name, where it differs or helps.
PIP_PACKAGES = {
    "clarabel": "clarabel",
    "copt": "coptpy",
    "cvxopt": "cvxopt",
    "daqp": "daqp",
    "ecos": "ecos",
    "gurobi": "gurobipy",
    "highs": "highspy",
    "kvxopt": "kvxopt",
    "mosek": "mosek",
    "osqp": "osqp",
    "piqp": "piqp",
    "proxqp": "proxsuite",
    "qpalm": "qpalm",
    "quadprog": "quadprog",
    "scs": "scs",
}

#: Backends that use qpsolvers' ``initvals`` (proxqp is left out on purpose).
WARM_START_BACKENDS = ("daqp", "osqp")

#: daqp exit flags (daqp's api constants).
DAQP_EXITFLAGS = {
    2: "soft-optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration-limit",
    -5: "nonconvex",
    -6: "overdetermined-initial-working-set",
    -7: "time-limit",
}

#: daqp constraint sense of an equality row.
_DAQP_EQUALITY = 5


class SolverNotFound(MmqpError):
    """A QP backend is not installed (or is not a backend qpsolvers knows).

    Attributes:
        backend: The name asked for.
        installed: The installed backends (``qpsolvers.available_solvers``).
    """

    def __init__(self, message: str, backend: str, installed: tuple[str, ...]) -> None:
        super().__init__(message)
        self.backend = backend
        self.installed = installed


def available_backends() -> tuple[str, ...]:
    """Return the installed qpsolvers backends (``qpsolvers.available_solvers``)."""
    return tuple(qpsolvers.available_solvers)


def _install_hint(name: str) -> str | None:
    try:
        extras = importlib.metadata.metadata("qpsolvers").get_all("Provides-Extra") or []
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        extras = []
    package = PIP_PACKAGES.get(name)
    if name in extras:
        also = f" (or `pip install {package}`)" if package else ""
        return f"`pip install qpsolvers[{name}]`{also}"
    return f"`pip install {package}`" if package else None


def _resolve_backend(backend: str) -> str:
    if not isinstance(backend, str):
        raise ParameterError(f"backend = {backend!r} is not accepted; give a backend name")
    name = BACKEND_ALIASES.get(backend.lower(), backend.lower())
    installed = available_backends()
    if name in installed:
        return name
    hint = _install_hint(name)
    listed = ", ".join(installed) or "none"
    if hint is None:
        raise SolverNotFound(
            f"QP backend {backend!r} is not a backend qpsolvers knows; installed backends: "
            f"{listed} (aliases: {', '.join(f'{k} = {v}' for k, v in BACKEND_ALIASES.items())})",
            backend,
            installed,
        )
    raise SolverNotFound(
        f"QP backend {backend!r} is not installed; installed backends: {listed}; "
        f"install it with {hint}",
        backend,
        installed,
    )


class _Workspace:
    """Preallocated problem data of one shape (n velocities, m task rows, slack on/off).

    The box and task vectors are views into daqp's stacked bound vectors
    ``upper = [ub, b]``, ``lower = [lb, b]``, so filling them once serves both the
    native path and the qpsolvers Problem. P (and so H for daqp) never changes.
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
        self.sense[N:] = _DAQP_EQUALITY
        # views written every tick
        self.neg_w = -np.asarray(w, dtype=float)
        self.q_v = self.q[:n]
        self.A_v = self.A[:, :n]
        self.ub, self.lb = self.upper[:n], self.lower[:n]
        self.b_upper, self.b_lower = self.upper[N:], self.lower[N:]
        self.P_csc: Any = None  # P as CSC for sparse-only backends, once needed
        self.model: Any = None  # daqp.Model once set up
        self.reset = True  # the next native solve starts from an empty working set
        self.x_prev: np.ndarray | None = None  # last solution, for qpsolvers' initvals


class WeightedQP(Resolver):
    """The QP mirror of eq. (11): weighted, bounded, optionally slack (module docstring).

    Args:
        weights: (n,) positive diagonal of W, or None for W = I (eq. 11 exactly).
        backend: A qpsolvers backend name (see :func:`available_backends`);
            default :data:`DEFAULT_BACKEND`.
        slack: Add the task slack σ (J v + σ = b, cost ½ ρ ‖σ‖²): always feasible.
        slack_weight: ρ > 0 (default :data:`DEFAULT_SLACK_WEIGHT`).
        fallback: ``"raise"`` (default), ``"slack"`` or ``"pinv"``: what a backend
            failure does (module docstring).
        native: Use the native path (None: where there is one, i.e. daqp; False:
            always through qpsolvers; True: require it).
        warm_start: Start each solve from the previous tick's solution or working set.
        active_tolerance: Distance to a bound within which it is reported active
            (≥ 0) [m/s or rad/s].
        settings: Backend settings, merged over :data:`BACKEND_SETTINGS`.

    Raises:
        SolverNotFound: The backend is not installed (the message names the
            installed ones and the pip command).
        ParameterError: A weight is not a finite number > 0, ρ or the tolerance is
            out of range, ``fallback`` is not in :data:`FALLBACKS`, or ``native=True``
            for a backend without a native path.
    """

    name = "qp"

    def __init__(
        self,
        weights: np.ndarray | None = None,
        backend: str = DEFAULT_BACKEND,
        *,
        slack: bool = False,
        slack_weight: float = DEFAULT_SLACK_WEIGHT,
        fallback: str = "raise",
        native: bool | None = None,
        warm_start: bool = True,
        active_tolerance: float = DEFAULT_ACTIVE_TOLERANCE,
        settings: Mapping[str, Any] | None = None,
    ) -> None:
        if weights is not None:
            weights = np.array(weights, dtype=float)
            if (
                weights.ndim != 1
                or weights.size == 0
                or not np.all(np.isfinite(weights) & (weights > 0))
            ):
                raise ParameterError(
                    f"weights = {weights.tolist()} are not accepted; give a (n,) array of "
                    "finite numbers > 0"
                )
            weights.flags.writeable = False
        for key, value, low in (
            ("slack_weight", slack_weight, "> 0"),
            ("active_tolerance", active_tolerance, ">= 0"),
        ):
            ok = (
                not isinstance(value, bool)
                and isinstance(value, (int, float))
                and math.isfinite(value)
                and (value > 0 if low == "> 0" else value >= 0)
            )
            if not ok:
                raise ParameterError(
                    f"{key} = {value!r} is not accepted; it must be a finite number {low}"
                )
        if fallback not in FALLBACKS:
            raise ParameterError(
                f"fallback = {fallback!r} is not accepted; choose one of {', '.join(FALLBACKS)}"
            )
        for key, value in (("slack", slack), ("warm_start", warm_start)):
            if not isinstance(value, bool):
                raise ParameterError(f"{key} = {value!r} is not accepted; use True or False")
        self.backend = _resolve_backend(backend)
        if native is None:
            native = self.backend in NATIVE_BACKENDS
        elif native and self.backend not in NATIVE_BACKENDS:
            raise ParameterError(
                f"native = True is not accepted for backend {self.backend!r}; backends with a "
                f"native path: {', '.join(NATIVE_BACKENDS)}"
            )
        self.native = bool(native)
        self._sparse = self.backend not in qpsolvers.dense_solvers
        self.weights = weights
        self.slack = slack
        self.slack_weight = float(slack_weight)
        self.fallback = fallback
        self.warm_start = warm_start
        self.active_tolerance = float(active_tolerance)
        self.settings: dict[str, Any] = {
            **BACKEND_SETTINGS.get(self.backend, {}),
            **(dict(settings) if settings else {}),
        }
        self._pinv = PseudoInverse(weights=weights)
        self._spaces: dict[tuple[int, int, bool], _Workspace] = {}

    def __repr__(self) -> str:
        w = "I" if self.weights is None else np.round(self.weights, 4).tolist()
        return (
            f"WeightedQP(backend={self.backend!r}, native={self.native}, W={w}, "
            f"slack={self.slack}, fallback={self.fallback!r})"
        )

    # ------------------------------------------------------------------ building
    def _workspace(
        self,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        slack: bool,
    ) -> _Workspace:
        """Validate the tick's data and write it into the workspace of its shape."""
        if not (isinstance(J, np.ndarray) and J.ndim == 2):
            J = np.asarray(J, dtype=float)
            if J.ndim != 2:
                raise ParameterError(f"J has shape {J.shape}; accepted: a (m, n) task Jacobian")
        m, n = J.shape
        b = np.asarray(b, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        if b.shape != (m,) or v0.shape != (n,):
            raise ParameterError(
                f"b has shape {b.shape} and v0 {v0.shape}; for J of shape {J.shape} accepted: "
                f"b ({m},) and v0 ({n},)"
            )
        if bounds is not None and bounds.lower.shape != (n,):
            raise ParameterError(
                f"bounds have shape {bounds.lower.shape}; accepted: ({n},) for J of shape {J.shape}"
            )
        ws = self._spaces.get((n, m, slack))
        if ws is None:
            if self.weights is not None and self.weights.size != n:
                raise ParameterError(
                    f"J has n = {n} columns but the resolver's weights have "
                    f"{self.weights.size} entries; build the resolver with one weight per "
                    "controlled velocity"
                )
            w = self.weights if self.weights is not None else np.ones(n)
            ws = _Workspace(w, m, slack, self.slack_weight)
            self._spaces[(n, m, slack)] = ws
        np.multiply(ws.neg_w, v0, out=ws.q_v)
        ws.A_v[...] = J  # slice assignment: cheaper than np.copyto at this size
        ws.b_upper[...] = b
        ws.b_lower[...] = b
        if bounds is None:
            ws.ub[...] = math.inf
            ws.lb[...] = -math.inf
        else:
            ws.ub[...] = bounds.upper
            ws.lb[...] = bounds.lower
        return ws

    def _problem(self, ws: _Workspace, bounded: bool, copy: bool) -> qpsolvers.Problem:
        """Return the workspace's problem: dense copies (``copy``), or for solving.

        Backends that only take sparse matrices (osqp, clarabel, …) get P and A as
        CSC (P converted once per workspace), which qpsolvers would do every call.
        """
        N = ws.N
        lb = ub = None
        if bounded:
            lb, ub = ws.lower[:N], ws.upper[:N]
            if copy:
                lb, ub = lb.copy(), ub.copy()
        if copy:
            P, A = ws.P.copy(), ws.A.copy()
        elif self._sparse:
            if ws.P_csc is None:
                ws.P_csc = scipy.sparse.csc_matrix(ws.P)
            P, A = ws.P_csc, scipy.sparse.csc_matrix(ws.A)
        else:
            P, A = ws.P, ws.A
        return qpsolvers.Problem(P, ws.q.copy(), None, None, A, ws.b_upper.copy(), lb, ub)

    def build(
        self,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None = None,
        *,
        slack: bool | None = None,
    ) -> qpsolvers.Problem:
        """Return the QP of one tick as a ``qpsolvers.Problem`` (its own copies).

        Args:
            J: (m, n) task Jacobian.
            b: (m,) task velocity reference [m/s].
            v0: (n,) secondary velocity.
            bounds: Box bounds on v, or None.
            slack: Add σ (None: the resolver's setting). Then x = [v, σ] (n + m,).

        Returns:
            P (N, N), q (N,), A (m, N), b (m,), lb/ub (N,) (None when there are no
            bounds and no slack: the slack itself is unbounded, ±inf).
        """
        slack = self.slack if slack is None else bool(slack)
        ws = self._workspace(J, b, v0, bounds, slack)
        return self._problem(ws, bounds is not None, copy=True)

    # ------------------------------------------------------------------ solving
    def solve(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None = None
    ) -> Resolution:
        """Resolve one tick (see the module docstring for the QP, failures and fallbacks).

        Args:
            J: (m, n) task Jacobian.
            b: (m,) task velocity reference [m/s].
            v0: (n,) secondary velocity.
            bounds: Box bounds on v, or None.

        Returns:
            v, the active bounds, σ (None without slack), build + solve wall time and
            the status (``"ok"``, ``"slack"``, ``"fallback-slack"``, ``"fallback-pinv"``).

        Raises:
            NoSolutionFound: The backend failed and ``fallback`` is ``"raise"`` (or the
                slack retry failed too).
            ParameterError: The shapes of J, b, v0, bounds or weights disagree.
        """
        t0 = time.perf_counter()
        try:
            x, ws, status = self._solve(J, b, v0, bounds, self.slack)
        except NoSolutionFound as failure:
            return self._fall_back(failure, J, b, v0, bounds, t0)
        return self._resolution(x, ws, bounds, status, t0)

    def _solve(
        self,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        slack: bool,
    ) -> tuple[np.ndarray, _Workspace, str]:
        ws = self._workspace(J, b, v0, bounds, slack)
        if self.native:
            x, status = self._solve_daqp(ws)
        else:
            x, status = self._solve_qpsolvers(ws, bounds is not None)
        defect = None if x is None else self._defect(x, ws)
        if x is None or defect is not None:
            if defect is not None:
                status = f"{self.backend}: {defect}"
            ws.reset = True
            ws.x_prev = None
            problem = self._problem(ws, bounds is not None, copy=True)
            raise NoSolutionFound(
                f"QP backend {self.backend!r} found no usable solution ({status}); the "
                "problem is attached as .problem",
                problem,
                status,
                self.backend,
            )
        ws.reset = not self.warm_start
        if not self.native:
            ws.x_prev = x.copy() if self.warm_start else None  # x becomes Resolution.v
        return x, ws, status

    def _solve_daqp(self, ws: _Workspace) -> tuple[np.ndarray | None, str]:
        sense = ws.sense.copy() if ws.reset else None
        if ws.model is None:
            ws.model = daqp.Model()
            ws.model.settings = {**self.settings}
            flag, _ = ws.model.setup(ws.P, ws.q, ws.A, ws.upper, ws.lower, sense)
            if flag < 0:
                ws.model = None
                return None, f"daqp setup exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})"
        elif sense is None:
            ws.model.update(f=ws.q, A=ws.A, bupper=ws.upper, blower=ws.lower)
        else:
            ws.model.update(f=ws.q, A=ws.A, bupper=ws.upper, blower=ws.lower, sense=sense)
        x, _, flag, _ = ws.model.solve()
        if flag <= 0:
            return None, f"daqp exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})"
        return x, "ok"

    def _solve_qpsolvers(self, ws: _Workspace, bounded: bool) -> tuple[np.ndarray | None, str]:
        # NaN data would cost an iterative backend its whole iteration budget (proxqp:
        # ~50 s at eps 1e-10); daqp's native path fails at once, so only check here.
        if not math.isfinite(float(ws.q.sum() + ws.A.sum() + ws.b_upper.sum())):
            return None, f"{self.backend}: non-finite problem data (NaN or inf in J, b or v0)"
        problem = self._problem(ws, bounded, copy=False)
        initvals = ws.x_prev if self.backend in WARM_START_BACKENDS else None
        try:
            solution = qpsolvers.solve_problem(
                problem, solver=self.backend, initvals=initvals, **self.settings
            )
        except (qpsolvers.QPError, ValueError, ArithmeticError) as exc:
            return None, f"{self.backend}: {type(exc).__name__}: {exc}"
        if not solution.found or solution.x is None:
            return None, f"{self.backend}: {_backend_status(solution)}"
        return np.array(solution.x, dtype=float), "ok"

    def _defect(self, x: np.ndarray, ws: _Workspace) -> str | None:
        """Return why x (N,) is not usable (non-finite, task or box missed), or None.

        The native daqp path only checks that x is finite: daqp's exit flag is
        reliable (an active-set method solves the KKT system of its working set, so
        a flag of 1 means J v = b and the bounds hold to ``primal_tol``; dependent
        or inconsistent rows give flag −6 or −1). The others are checked in full,
        to :data:`FEASIBILITY_TOLERANCE` relative to 1 + ‖b‖.
        """
        if not math.isfinite(np.dot(x, x)):
            return "non-finite solution (NaN or inf)"
        if self.native:
            return None
        b = ws.b_upper
        residual = ws.A @ x
        residual -= b
        scale = 1.0 + float(np.dot(b, b))
        error = math.sqrt(float(np.dot(residual, residual)))
        if not error <= FEASIBILITY_TOLERANCE * math.sqrt(scale):
            return f"inaccurate: task residual {error:.3g}"
        v = x[: ws.n]
        box = max(float((ws.lb - v).max()), float((v - ws.ub).max()))
        if not box <= FEASIBILITY_TOLERANCE * math.sqrt(scale):
            return f"inaccurate: bound violated by {box:.3g}"
        return None

    def _resolution(
        self,
        x: np.ndarray,
        ws: _Workspace,
        bounds: Bounds | None,
        status: str,
        t0: float,
    ) -> Resolution:
        n = ws.n
        if ws.slack:
            v, sigma = x[:n].copy(), x[n:].copy()
        else:
            v, sigma = x, None  # daqp and _solve_qpsolvers return arrays of their own
        if bounds is None:
            active = np.zeros(n, dtype=bool)
        else:
            tol = self.active_tolerance
            active = (v - bounds.lower <= tol) | (bounds.upper - v <= tol)
        if sigma is not None and status == "ok" and np.abs(sigma).max() > SLACK_TOLERANCE:
            status = "slack"
        return Resolution(v, active, sigma, time.perf_counter() - t0, status)

    def _fall_back(
        self,
        failure: NoSolutionFound,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        t0: float,
    ) -> Resolution:
        if self.fallback == "raise" or (self.fallback == "slack" and self.slack):
            raise failure
        if self.fallback == "slack":
            logger.warning(
                "QP backend %r failed (%s); solving this tick again with the task slack (rho = %g)",
                self.backend,
                failure.status,
                self.slack_weight,
            )
            x, ws, _ = self._solve(J, b, v0, bounds, slack=True)
            return self._resolution(x, ws, bounds, "fallback-slack", t0)
        result = self._pinv.solve(J, b, v0, bounds)
        if not math.isfinite(np.dot(result.v, result.v)):
            raise failure  # e.g. NaN in J or b: the closed form cannot help either
        logger.warning(
            "QP backend %r failed (%s); using the saturated pseudo-inverse for this tick (%s)",
            self.backend,
            failure.status,
            result.status,
        )
        return Resolution(result.v, result.active, None, time.perf_counter() - t0, "fallback-pinv")


def _backend_status(solution: qpsolvers.Solution) -> str:
    """Return the backend's own status word from a qpsolvers Solution, if it has one."""
    extras = solution.extras or {}
    if "status" in extras:
        return str(extras["status"])
    info = extras.get("info")
    status = getattr(info, "status", None)
    if status is not None:
        return str(status)
    return "no solution found"


def from_scenario(scenario: Scenario, robot: Robot) -> WeightedQP:
    """The weighted QP mirror of eq. (11) with the scenario's backend, slack and fallback.

    Registered as the resolver ``qp``.
    """
    from ..weights import scenario_weights

    return WeightedQP(
        weights=scenario_weights(scenario, robot),
        backend=scenario.solver,
        slack=scenario.slack,
        fallback=scenario.fallback,
    )
