"""QP backends: their names, the settings each is given, and the call through qpsolvers.

Any installed qpsolvers backend is accepted (``proxsuite`` is an alias of
``proxqp``); a backend that is not installed is reported with the pip command
that installs it (:class:`SolverNotFound`). Every backend but the native one
(:mod:`mmqp.resolve.native`) is solved through ``qpsolvers.solve_problem`` by
:func:`solve_with_qpsolvers`, with :data:`BACKEND_SETTINGS`.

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
  Nearly empty feasible sets: one of those TIAGo problems is feasible by only
  3.2e-5 (the largest uniform margin of its box around J v = b, a linear
  programme), below OSQP's ``eps_prim_inf`` of 1e-4. OSQP returned "primal
  infeasible inaccurate"; with ``eps_prim_inf`` down to 1e-8, rho from 0.1 to
  1e5 (fixed or adaptive), sigma up to 1, alpha from 1 to 1.9, scaling off or
  20, looser eps, or the equality eliminated, it ended at ``max_iter``, still
  3e-3 from daqp's solution after 10⁶ iterations. ADMM is too slow on so thin a
  set and no setting fixes it; use an active-set backend where ticks can be
  that tight (``mmqp bench`` leaves such problems out of its bound set).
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
"""

from __future__ import annotations

import importlib.metadata
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import qpsolvers

from ..checks import reject
from ..errors import MmqpError
from .base import DEFAULT_BACKEND  # the one definition; why daqp: the module docstring
from .workspace import Workspace

__all__ = [
    "BACKEND_ALIASES",
    "BACKEND_SETTINGS",
    "DEFAULT_BACKEND",
    "NATIVE_BACKENDS",
    "PIP_PACKAGES",
    "WARM_START_BACKENDS",
    "SolverNotFound",
    "available_backends",
    "resolve_backend",
    "solve_with_qpsolvers",
]

#: Backends with a native (no qpsolvers) path: daqp's in :mod:`mmqp.resolve.native`,
#: the others' in :mod:`mmqp.resolve.natives`.
NATIVE_BACKENDS = ("daqp", "clarabel", "osqp", "piqp", "proxqp", "quadprog")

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
    """Return the pip command that installs backend ``name``, or None if unknown."""
    try:
        extras = importlib.metadata.metadata("qpsolvers").get_all("Provides-Extra") or []
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        extras = []
    package = PIP_PACKAGES.get(name)
    if name in extras:
        also = f" (or `pip install {package}`)" if package else ""
        return f"`pip install qpsolvers[{name}]`{also}"
    return f"`pip install {package}`" if package else None


def resolve_backend(backend: str) -> str:
    """Return the installed backend's qpsolvers name for ``backend`` (any case, or an alias).

    Raises:
        ParameterError: ``backend`` is not a string.
        SolverNotFound: It is not installed (the message gives the pip command),
            or not a backend qpsolvers knows; either lists the installed ones.
    """
    if not isinstance(backend, str):
        raise reject("backend", backend, "a QP backend name (a string)")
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


def solve_with_qpsolvers(
    ws: Workspace,
    backend: str,
    settings: Mapping[str, Any],
    bounded: bool,
    sparse: bool,
) -> tuple[np.ndarray | None, str]:
    """Solve the workspace's problem with ``qpsolvers.solve_problem``.

    Args:
        ws: The tick's problem data (its ``x_prev`` warm-starts the backends of
            :data:`WARM_START_BACKENDS`).
        backend: The qpsolvers backend name.
        settings: Keyword settings passed to the backend.
        bounded: Pass the box bounds (else lb = ub = None).
        sparse: Give P and A as CSC (the backend takes only sparse matrices).

    Returns:
        ``(x, "ok")`` with x (N,) its own array, or ``(None, status)`` naming why
        there is no solution.
    """
    # NaN data would cost an iterative backend its whole iteration budget (proxqp:
    # ~50 s at eps 1e-10); daqp's native path fails at once, so only check here.
    if not math.isfinite(float(ws.q.sum() + ws.A.sum() + ws.b_upper.sum())):
        return None, f"{backend}: non-finite problem data (NaN or inf in J, b or v0)"
    problem = ws.problem(bounded, copy=False, sparse=sparse)
    initvals = ws.x_prev if backend in WARM_START_BACKENDS else None
    try:
        solution = qpsolvers.solve_problem(problem, solver=backend, initvals=initvals, **settings)
    except (qpsolvers.QPError, ValueError, ArithmeticError) as exc:
        return None, f"{backend}: {type(exc).__name__}: {exc}"
    if not solution.found or solution.x is None:
        return None, f"{backend}: {_backend_status(solution)}"
    return np.array(solution.x, dtype=float), "ok"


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
