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
``qpsolvers.Problem`` (inspectable, and what a backend solves through
``qpsolvers.solve_problem`` with ``native=False``). Every backend in
:data:`NATIVE_BACKENDS` (daqp, clarabel, osqp, piqp, proxqp, quadprog) has a
native path, chosen by default when the backend is installed: its own solver
object per workspace, updated in place (daqp: :mod:`mmqp.resolve.native`; the
others: :mod:`mmqp.resolve.natives`); qpsolvers stays the fallback for any other
backend and is selectable for comparison. The backends' names, the settings
each is given (:data:`BACKEND_SETTINGS`, overridable per key with
``settings=``), why the default is daqp and how each is warm-started are in
:mod:`mmqp.resolve.backends`; the problem data lives in preallocated buffers
(:mod:`mmqp.resolve.workspace`), which the default backend's native path
(:mod:`mmqp.resolve.native`) only ``update``-s into its ``daqp.Model``.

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

import logging
import math
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import qpsolvers

from ..checks import check_choice, check_flag, check_number, reject
from ..errors import ParameterError
from ..limits.box import Bounds
from .backends import (
    BACKEND_ALIASES,
    BACKEND_SETTINGS,
    DEFAULT_BACKEND,
    NATIVE_BACKENDS,
    PIP_PACKAGES,
    WARM_START_BACKENDS,
    SolverNotFound,
    available_backends,
    resolve_backend,
    solve_with_qpsolvers,
)
from .base import FALLBACKS, NoSolutionFound, Resolution, Resolver, Status
from .native import DAQP_EXITFLAGS, solve_daqp
from .natives import solve_native
from .pseudoinverse import PseudoInverse
from .workspace import Workspace

if TYPE_CHECKING:
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = [
    "BACKEND_ALIASES",
    "BACKEND_SETTINGS",
    "DAQP_EXITFLAGS",
    "DEFAULT_ACTIVE_TOLERANCE",
    "DEFAULT_BACKEND",
    "DEFAULT_SLACK_WEIGHT",
    "FALLBACKS",
    "FEASIBILITY_TOLERANCE",
    "NATIVE_BACKENDS",
    "PIP_PACKAGES",
    "SLACK_TOLERANCE",
    "WARM_START_BACKENDS",
    "NoSolutionFound",
    "SolverNotFound",
    "WeightedQP",
    "available_backends",
    "from_scenario",
    "tick_arrays",
]

logger = logging.getLogger(__name__)

#: Slack weight ρ of ½ ρ ‖σ‖² [1/(m/s)² relative to W].
DEFAULT_SLACK_WEIGHT = 1e6

#: A component within this distance of a bound is reported active [m/s or rad/s].
DEFAULT_ACTIVE_TOLERANCE = 1e-7

#: ‖σ‖∞ above which a slack solution is reported as ``"slack"`` (task cut) [m/s].
SLACK_TOLERANCE = 1e-4

#: Largest accepted residual of J v (+ σ) = b and of the bounds, relative to 1 + data size.
FEASIBILITY_TOLERANCE = 1e-6


def tick_arrays(
    J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return J (m, n), b (m,), v0 (n,) as float arrays, checked against each other and the bounds.

    Raises:
        ParameterError: A shape disagrees (one line naming the shapes).
    """
    if not (isinstance(J, np.ndarray) and J.ndim == 2):
        J = np.asarray(J, dtype=float)
        if J.ndim != 2:
            raise ParameterError(f"J has shape {J.shape}; accepted: a (m, n) task Jacobian")
    m, n = J.shape
    if type(b) is not np.ndarray:
        b = np.asarray(b, dtype=float)
    if type(v0) is not np.ndarray:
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
    return J, b, v0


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
        native: Use the native path (None: where there is one, see
            :data:`NATIVE_BACKENDS`; False: always through qpsolvers; True: require it).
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
        weights = self._checked_weights(weights)
        slack_weight = check_number("slack_weight", slack_weight, 0.0, low_open=True)
        active_tolerance = check_number("active_tolerance", active_tolerance, 0.0)
        check_choice("fallback", fallback, FALLBACKS)
        check_flag("slack", slack)
        check_flag("warm_start", warm_start)
        self.backend = resolve_backend(backend)
        if native is None:
            native = self.backend in NATIVE_BACKENDS
        elif native and self.backend not in NATIVE_BACKENDS:
            raise reject(
                "native",
                native,
                f"None or False for backend {self.backend!r}; backends with a native path: "
                f"{', '.join(NATIVE_BACKENDS)}",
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
        self._spaces: dict[tuple[int, int, bool], Workspace] = {}

    @staticmethod
    def _checked_weights(weights: np.ndarray | None) -> np.ndarray | None:
        """Return the weights as a read-only (n,) float copy, or None for W = I."""
        if weights is None:
            return None
        weights = np.array(weights, dtype=float)
        if (
            weights.ndim != 1
            or weights.size == 0
            or not np.all(np.isfinite(weights) & (weights > 0))
        ):
            raise reject("weights", weights.tolist(), "a (n,) array of finite numbers > 0")
        weights.flags.writeable = False
        return weights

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
    ) -> Workspace:
        """Validate the tick's data and write it into the workspace of its shape."""
        J, b, v0 = tick_arrays(J, b, v0, bounds)
        m, n = J.shape
        ws = self._spaces.get((n, m, slack)) or self._space(n, m, slack)
        np.multiply(ws.neg_w, v0, out=ws.q_v)
        ws.A_v[...] = J  # slice assignment: cheaper than np.copyto at this size
        ws.b_upper[...] = b
        ws.b_lower[...] = b
        if (bounds is not None) is not ws.bounded:  # a working set of bounds that are gone
            ws.bounded = bounds is not None  # (or new) is no start: daqp returned NaN from it
            ws.reset = True
        if bounds is None:
            ws.ub[...] = math.inf
            ws.lb[...] = -math.inf
        elif bounds.lower is not ws.lb:  # else filled in place (bound_buffers)
            ws.ub[...] = bounds.upper
            ws.lb[...] = bounds.lower
        return ws

    def _space(self, n: int, m: int, slack: bool) -> Workspace:
        """Create the workspace of one shape (checking the weights against n)."""
        if self.weights is not None and self.weights.size != n:
            raise ParameterError(
                f"J has n = {n} columns but the resolver's weights have "
                f"{self.weights.size} entries; build the resolver with one weight per "
                "controlled velocity"
            )
        w = self.weights if self.weights is not None else np.ones(n)
        ws = Workspace(w, m, slack, self.slack_weight)
        self._spaces[(n, m, slack)] = ws
        return ws

    def bound_buffers(self, n: int, m: int) -> Bounds:
        """Return the box of the workspace of (n, m) as a Bounds to fill in place.

        See :meth:`Resolver.bound_buffers`. A tick solved with these skips the copy
        of the bounds into the QP data (the slack retry copies them into its own).
        """
        ws = self._spaces.get((n, m, self.slack)) or self._space(n, m, self.slack)
        return Bounds.trusted(ws.lb, ws.ub)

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
        return ws.problem(bounds is not None, copy=True)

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
            x, ws = self._solve(J, b, v0, bounds, self.slack)
        except NoSolutionFound as failure:
            return self._fall_back(failure, J, b, v0, bounds, t0)
        return self._resolution(x, ws, bounds, Status.OK, t0)

    def _solve(
        self,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        slack: bool,
    ) -> tuple[np.ndarray, Workspace]:
        """Solve once; return the solution and its workspace, or raise NoSolutionFound."""
        ws = self._workspace(J, b, v0, bounds, slack)
        if self.native:
            if self.backend == "daqp":
                x, status = solve_daqp(ws, self.settings)
            else:
                x, status = solve_native(self.backend, ws, self.settings)
        else:
            x, status = solve_with_qpsolvers(
                ws, self.backend, self.settings, bounds is not None, self._sparse
            )
        defect = None if x is None else self._defect(x, ws)
        if x is None or defect is not None:
            if defect is not None:
                status = f"{self.backend}: {defect}"
            ws.reset = True
            ws.x_prev = None
            problem = ws.problem(bounds is not None, copy=True)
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
        return x, ws

    def _defect(self, x: np.ndarray, ws: Workspace) -> str | None:
        """Return why x (N,) is not usable (non-finite, task or box missed), or None.

        The native daqp path only checks that x is finite: daqp's exit flag is
        reliable (an active-set method solves the KKT system of its working set, so
        a flag of 1 means J v = b and the bounds hold to ``primal_tol``; dependent
        or inconsistent rows give flag −6 or −1). The others are checked in full,
        to :data:`FEASIBILITY_TOLERANCE` relative to 1 + ‖b‖.
        """
        if not math.isfinite(np.dot(x, x)):
            return "non-finite solution (NaN or inf)"
        if self.native and self.backend == "daqp":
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
        ws: Workspace,
        bounds: Bounds | None,
        status: Status,
        t0: float,
    ) -> Resolution:
        n = ws.n
        if ws.slack:
            v, sigma = x[:n].copy(), x[n:].copy()
        else:
            v, sigma = x, None  # solve_daqp and solve_with_qpsolvers return arrays of their own
        if bounds is None:
            active = np.zeros(n, dtype=bool)
        else:  # min(v − lower, upper − v) ≤ tol, in the workspace's scratch arrays
            gap, other = ws.gap_lower, ws.gap_upper
            np.subtract(v, bounds.lower, out=gap)
            np.subtract(bounds.upper, v, out=other)
            np.minimum(gap, other, out=gap)
            active = gap <= self.active_tolerance
        if sigma is not None and status is Status.OK and np.abs(sigma).max() > SLACK_TOLERANCE:
            status = Status.SLACK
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
            x, ws = self._solve(J, b, v0, bounds, slack=True)
            return self._resolution(x, ws, bounds, Status.FALLBACK_SLACK, t0)
        result = self._pinv.solve(J, b, v0, bounds)
        if not math.isfinite(np.dot(result.v, result.v)):
            raise failure  # e.g. NaN in J or b: the closed form cannot help either
        logger.warning(
            "QP backend %r failed (%s); using the saturated pseudo-inverse for this tick (%s)",
            self.backend,
            failure.status,
            result.status,
        )
        elapsed = time.perf_counter() - t0
        return Resolution(result.v, result.active, None, elapsed, Status.FALLBACK_PINV)


def from_scenario(scenario: Scenario, robot: Robot) -> WeightedQP:
    """The weighted QP mirror of eq. (11) with the scenario's backend, slack and fallback.

    Registered as the resolver ``qp``.
    """
    from .weights import scenario_weights

    return WeightedQP(
        weights=scenario_weights(scenario, robot),
        backend=scenario.solver,
        slack=scenario.slack,
        fallback=scenario.fallback,
    )
