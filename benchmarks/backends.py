"""Every installed QP backend: solve time and accuracy, through qpsolvers and natively.

Two sets of problems, each built by ``WeightedQP.build`` (W = I, no slack) on
states spread along the run:

* ``free``: no bounds (the limits inactive). The reference is eq. (11)
  (``PseudoInverse``): ``max_err`` is max |v − v_eq11|.
* ``bound``: the run's limits (velocity, position, acceleration) with the task
  velocity scaled by :data:`STRESS_SCALE`, keeping only the states where the
  problem stays feasible with its box shrunk by :data:`FEASIBILITY_MARGIN` on
  every side and a bound is active at daqp's solution (the reference).
  Reported beside ``max_err``: the largest equality residual |J v − b|∞ and
  the largest bound violation.

Each problem is solved by every backend through ``qpsolvers.solve_problem``
on the problem as built (dense P and A, the project's settings, no initial
guess: the generic path a user writes) and through its native API
(:mod:`mmqp.benchmarks.natives`), the calls interleaved in a seeded random
order; only the solver call is timed (the data is already built). In the
``bound`` set daqp's ``max_err`` is against its own solution (zero by
construction): its check there is the residual and the violation, and the
agreement of the five other backends with it. A backend is
``correct`` when it reports no failure and stays within :data:`TOLERANCES`.
"""

from __future__ import annotations

import gc
import warnings
from collections.abc import Callable

import numpy as np
import qpsolvers

from mmqp.limits.box import Bounds
from mmqp.limits.families import Limits
from mmqp.resolve.pseudoinverse import PseudoInverse
from mmqp.resolve.qp import BACKEND_SETTINGS, NoSolutionFound, WeightedQP

from .common import interleaved, timing_stats
from .natives import NATIVE_BACKENDS, NativeSolvers
from .states import BenchStates

__all__ = [
    "FEASIBILITY_MARGIN",
    "STRESS_SCALE",
    "TOLERANCES",
    "backend_names",
    "measure_backends",
    "well_posed",
]

#: The task velocity of the ``bound`` set is the run's times this, so that bounds bind.
STRESS_SCALE = 2.0

#: Least margin [m/s, rad/s] by which a ``bound`` problem is feasible: it must stay
#: feasible with every finite bound moved inwards by this much. The ×2 task makes
#: a few problems whose feasible set is almost empty (one in 10,000 on TIAGo, a
#: margin of 3.2e-5, below OSQP's primal-infeasibility tolerance of 1e-4), where
#: ADMM does not converge in a usable time: OSQP was still 3e-3 from daqp's
#: solution after 10⁶ iterations, at every rho, sigma, alpha, scaling and
#: tolerance tried. With its box widened to a margin of 1.3e-4 it still failed, at
#: 3.3e-4 it was within 7e-13: 1e-3 keeps a factor of 3. Such problems say
#: nothing about the run's ticks (the unscaled task never comes near them).
FEASIBILITY_MARGIN = 1e-3

#: Accepted distance to the reference, equality residual and bound violation per
#: backend [m/s, rad/s] (the tolerances of the tests of the QP mirror).
TOLERANCES = {"osqp": 1e-6}
DEFAULT_TOLERANCE = 1e-8
#: With bounds active the interior-point and ADMM methods approach them from inside.
BOUND_TOLERANCE = 1e-6


def backend_names() -> tuple[str, ...]:
    """Return the installed backends this benchmark measures, in a fixed order."""
    installed = set(qpsolvers.available_solvers)
    return tuple(b for b in NATIVE_BACKENDS if b in installed)


def well_posed(
    solver: WeightedQP, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds
) -> bool:
    """Whether J v = b has a solution strictly inside the box, by :data:`FEASIBILITY_MARGIN`.

    Args:
        solver: A QP (daqp) to test with.
        J: (3, n) Jacobian.
        b: (3,) task velocity [m/s].
        v0: (n,) secondary velocity.
        bounds: The box (n,) [m/s, rad/s]; infinite bounds stay infinite.
    """
    lower = bounds.lower + FEASIBILITY_MARGIN
    upper = bounds.upper - FEASIBILITY_MARGIN
    if not np.all(lower <= upper):
        return False
    try:
        solver.solve(J, b, v0, Bounds(lower, upper))
    except NoSolutionFound:
        return False
    return True


def _problem_sets(states: BenchStates, count: int) -> tuple[dict[str, tuple[list, list]], int]:
    """Return {set name: (problems, references)} of ``count`` problems each, and how many thin.

    The second value counts the bound-active problems left out of ``bound`` for a
    feasibility margin below :data:`FEASIBILITY_MARGIN`.
    """
    robot, T0 = states.sim.robot, states.T0
    limits = Limits.for_robot(robot)
    builder, law, daqp = WeightedQP(), PseudoInverse(saturate=False), WeightedQP()
    margin_check = WeightedQP()  # its own working set: the references stay as they were
    N = states.count
    free_p, free_x, bound_p, bound_x, thin = [], [], [], [], 0
    for k in np.linspace(0, N - 1, min(count, N)).astype(int):
        J = robot.jacobian(states.q[k])
        b = J @ states.v_c[k]
        free_p.append(builder.build(J, b, states.v0[k], None))
        free_x.append(law.solve(J, b, states.v0[k]).v)
    # the bound set: walk the states in a spread order until ``count`` are found
    stride = max(1, N // max(count, 1))
    order = [k for start in range(stride) for k in range(start, N, stride)]
    for k in order:
        if len(bound_p) >= count:
            break
        J = robot.jacobian(states.q[k])
        b = STRESS_SCALE * (J @ states.v_c[k])
        bounds = limits.bounds(robot, states.q[k], states.v_prev[k], T0)
        try:
            res = daqp.solve(J, b, states.v0[k], bounds)
        except NoSolutionFound:  # infeasible: the scaled task leaves the box
            continue
        if not res.active.any():
            continue
        if not well_posed(margin_check, J, b, states.v0[k], bounds):
            thin += 1
            continue
        bound_p.append(builder.build(J, b, states.v0[k], bounds))
        bound_x.append(res.v)
    return {"free": (free_p, free_x), "bound": (bound_p, bound_x)}, thin


def _accuracy(problem: qpsolvers.Problem, x: np.ndarray | None, ref: np.ndarray) -> tuple:
    """Return (error to ref, equality residual, bound violation), or None if no solution."""
    if x is None or not np.all(np.isfinite(x)):
        return None
    x = np.asarray(x, dtype=float)
    err = float(np.abs(x - ref).max())
    residual = float(np.abs(problem.A @ x - problem.b).max())
    violation = 0.0
    if problem.lb is not None:
        violation = max(violation, float((problem.lb - x).max()))
    if problem.ub is not None:
        violation = max(violation, float((x - problem.ub).max()))
    return err, residual, max(violation, 0.0)


def _measure_set(
    problems: list, refs: list, backends: tuple[str, ...], set_name: str
) -> dict[str, dict]:
    natives = NativeSolvers(problems[0], backends)
    prepared = [natives.prepared(p) for p in problems]
    solutions: dict[str, list] = {}

    def wrapped(name: str) -> Callable[[int], None]:
        settings = dict(BACKEND_SETTINGS.get(name, {}))
        out = solutions.setdefault(f"{name}/qpsolvers", [])

        def call(k: int) -> None:
            solution = qpsolvers.solve_problem(problems[k], solver=name, **settings)
            out.append(solution.x if solution.found else None)

        return call

    def native(name: str) -> Callable[[int], None]:
        out = solutions.setdefault(f"{name}/native", [])

        def call(k: int) -> None:
            out.append(natives.solve(name, prepared[k][name]))

        return call

    methods = {}
    for name in backends:
        methods[f"{name}/qpsolvers"] = wrapped(name)
        methods[f"{name}/native"] = native(name)
    gc.collect()
    gc.disable()
    try:
        with warnings.catch_warnings():  # qpsolvers' dense-to-sparse notices, once per call
            warnings.simplefilter("ignore")
            times = interleaved(methods, len(problems))
    finally:
        gc.enable()
    results = {}
    for key, samples in times.items():
        name, api = key.split("/")
        tol = TOLERANCES.get(name, DEFAULT_TOLERANCE)
        if set_name == "bound":
            tol = max(tol, BOUND_TOLERANCE)
        accs = [_accuracy(p, x, r) for p, x, r in zip(problems, solutions[key], refs, strict=True)]
        found = [a for a in accs if a is not None]
        worst = np.max(np.array(found), axis=0) if found else np.full(3, np.nan)
        failures = len(accs) - len(found)
        results[key] = {
            "backend": name,
            "api": api,
            "problems": set_name,
            **timing_stats(samples),
            "max_err": float(worst[0]),
            "max_eq_residual": float(worst[1]),
            "max_bound_violation": float(worst[2]),
            "failures": failures,
            "tolerance": tol,
            "correct": bool(failures == 0 and found and np.all(worst <= tol)),
        }
    return results


def measure_backends(states: BenchStates, count: int) -> dict:
    """Time and check every installed backend on ``count`` problems of each set.

    Returns:
        ``{"sets": {name: problem count}, "results": {"<backend>/<api>/<set>": {...}}}``.
    """
    backends = backend_names()
    sets, thin = _problem_sets(states, count)
    results, sizes = {}, {}
    for set_name, (problems, refs) in sets.items():
        sizes[set_name] = len(problems)
        if not problems:
            continue
        for key, row in _measure_set(problems, refs, backends, set_name).items():
            results[f"{key}/{set_name}"] = row
    return {
        "backends": list(backends),
        "sets": sizes,
        "stress_scale": STRESS_SCALE,
        "thin_left_out": thin,
        "feasibility_margin": FEASIBILITY_MARGIN,
        "results": results,
    }
