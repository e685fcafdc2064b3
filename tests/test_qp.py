"""The QP mirror of eq. (11): equality with the closed form, KKT conditions, slack, failures.

Every backend is a real solver (no mocks); every random state is seeded.
"""

import importlib
import logging
import math

import numpy as np
import pytest
import qpsolvers

import mmqp.resolve.qp as qp_module
from mmqp.errors import MmqpError, ParameterError
from mmqp.resolve import Bounds, PseudoInverse, WeightedQP
from mmqp.resolve.qp import (
    DEFAULT_BACKEND,
    DEFAULT_SLACK_WEIGHT,
    NATIVE_BACKENDS,
    NoSolutionFound,
    SolverNotFound,
    available_backends,
)

# qpsolvers warns when OSQP or Clarabel report an infeasible problem (the tests make
# some on purpose) and when the dense problem of build() goes to a sparse backend.
pytestmark = [
    pytest.mark.filterwarnings("ignore:OSQP exited with status:UserWarning"),
    pytest.mark.filterwarnings("ignore:Clarabel.rs terminated with status:UserWarning"),
    pytest.mark.filterwarnings("ignore::qpsolvers.warnings.SparseConversionWarning"),
]

#: Exact backends (active set or tight interior point): the brief's 1e-8.
EXACT = ("daqp", "quadprog", "proxqp", "clarabel", "piqp")
#: OSQP (ADMM + polishing): 1e-6.
ALL = (*EXACT, "osqp")
TOLERANCE = {name: 1e-8 for name in EXACT} | {"osqp": 1e-6}
#: With bounds active: interior-point methods (piqp, clarabel) and proxqp approach an
#: active bound from inside, measured ≤ 2e-8 from daqp's exact answer; OSQP ≤ 1e-12
#: thanks to polishing but held to its 1e-6.
KKT_TOLERANCE = {"daqp": 1e-9, "quadprog": 1e-9, "proxqp": 1e-7, "piqp": 1e-7}
KKT_TOLERANCE |= {"clarabel": 1e-7, "osqp": 1e-6}

#: States per robot in the mirror test. All backends take 1000: OSQP and Clarabel
#: (through qpsolvers, ~1 ms a solve) need ~2 s each per robot on this machine.
MIRROR_STATES = 1000
WEIGHTED_STATES = 200
KKT_STATES = 100


def isort_key(name):
    return (0 if name.isupper() else 1 if name[0].isupper() else 2), name


def resolvers():
    """(id, resolver factory kwargs): every backend through qpsolvers, and natively where it can."""
    out = [(f"{name}-native", {"backend": name, "native": True}) for name in ALL
           if name in NATIVE_BACKENDS]  # fmt: skip
    out += [(name, {"backend": name, "native": False}) for name in ALL]
    return out


RESOLVERS = resolvers()
RESOLVER_IDS = [name for name, _ in RESOLVERS]

#: Backends whose 1,000-state mirror check takes seconds: run it in the slow set only.
SLOW_BACKENDS = ("osqp", "clarabel")
MIRRORED = [
    pytest.param(name, kwargs, id=name, marks=[pytest.mark.slow] * (name in SLOW_BACKENDS))
    for name, kwargs in RESOLVERS
]


def backend_of(kwargs):
    return kwargs["backend"]


def random_configuration(robot, rng):
    qa = rng.uniform(robot.arm_lower, robot.arm_upper)
    return robot.configuration(*rng.uniform(-2, 2, 2), rng.uniform(-3, 3), qa)


def inactive_states(robot, count, seed):
    """(J, b, v0, bounds) with eq. (11)'s solution well inside the velocity limits."""
    rng = np.random.default_rng(seed)
    law = PseudoInverse(saturate=False)
    bounds = Bounds.symmetric(robot.velocity_limit)
    states = []
    for _ in range(count):
        J = robot.jacobian(random_configuration(robot, rng))
        b = rng.normal(scale=0.3, size=3)
        v0 = rng.normal(scale=0.3, size=robot.n)
        v = law.solve(J, b, v0).v
        scale = min(1.0, 0.5 / float(np.max(np.abs(v) / robot.velocity_limit)))
        states.append((J, scale * b, scale * v0, bounds))  # the law is linear in (b, v0)
    return states


@pytest.fixture(scope="module")
def mirror_states(robots):
    return {name: inactive_states(robot, MIRROR_STATES, 11) for name, robot in robots.items()}


# ---------------------------------------------------------------------- eq. (11)
@pytest.mark.parametrize(("name", "kwargs"), MIRRORED)
@pytest.mark.parametrize("robot_name", ["paper", "tiago"])
def test_identity_qp_is_eq_11(mirror_states, robot_name, name, kwargs):
    qp = WeightedQP(**kwargs)
    law = PseudoInverse(saturate=False)
    worst = 0.0
    for J, b, v0, bounds in mirror_states[robot_name]:
        res = qp.solve(J, b, v0, bounds)
        assert res.status == "ok" and res.slack is None
        assert not res.active.any()
        worst = max(worst, float(np.abs(res.v - law.solve(J, b, v0).v).max()))
    assert worst <= TOLERANCE[backend_of(kwargs)], f"{name}: {worst:.3g}"


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
def test_weighted_qp_is_the_weighted_pseudo_inverse(robot, name, kwargs):
    rng = np.random.default_rng(23)
    w = rng.uniform(0.2, 8.0, robot.n)
    qp = WeightedQP(weights=w, **kwargs)
    worst = 0.0
    for J, b, v0, _ in inactive_states(robot, WEIGHTED_STATES, 29):
        Winv = 1.0 / w
        JW = J * Winv  # J W⁻¹
        expected = Winv * (J.T @ np.linalg.solve(JW @ J.T, b - J @ v0)) + v0
        res = qp.solve(J, b, v0, Bounds.symmetric(np.full(robot.n, 1e3)))
        worst = max(worst, float(np.abs(res.v - expected).max()))
    assert worst <= TOLERANCE[backend_of(kwargs)], f"{name}: {worst:.3g}"


def test_identity_weights_and_none_agree(paper):
    J, b, v0, bounds = inactive_states(paper, 1, 3)[0]
    a = WeightedQP().solve(J, b, v0, bounds).v
    c = WeightedQP(weights=np.ones(paper.n)).solve(J, b, v0, bounds).v
    assert np.abs(a - c).max() < 1e-14


def test_no_bounds_is_eq_11(robot):
    for J, b, v0, _ in inactive_states(robot, 20, 5):
        v = WeightedQP().solve(J, b, v0, None).v
        assert np.abs(v - PseudoInverse(saturate=False).solve(J, b, v0).v).max() < 1e-12


# ---------------------------------------------------------------------- active bounds
def bounded_states(robot, count, seed):
    """Feasible tasks (b = J v_f, v_f inside the box) whose optimum lies on the box."""
    rng = np.random.default_rng(seed)
    limit = np.asarray(robot.velocity_limit)
    states = []
    for _ in range(count):
        J = robot.jacobian(random_configuration(robot, rng))
        v_f = rng.uniform(-0.5, 0.5, robot.n) * limit
        v0 = rng.uniform(-2.5, 2.5, robot.n) * limit  # pulls the optimum onto the box
        states.append((J, J @ v_f, v0, Bounds.symmetric(limit)))
    return states


def kkt_residuals(w, J, b, v0, bounds, v, tol):
    """Return (stationarity, primal, wrong dual sign) of v for the hard-constrained QP.

    Stationarity W (v − v0) + Jᵀλ + μ = 0 with μ supported on the bounds within tol
    of v (complementary slackness), μ ≥ 0 at an upper and ≤ 0 at a lower bound.
    """
    at_upper = bounds.upper - v <= tol
    at_lower = (v - bounds.lower <= tol) & ~at_upper
    active = at_upper | at_lower
    E = np.eye(v.size)[:, active]
    K = np.hstack([J.T, E])
    grad = w * (v - v0)
    mult, *_ = np.linalg.lstsq(K, -grad, rcond=None)
    stationarity = float(np.abs(grad + K @ mult).max())
    primal = max(float(np.abs(J @ v - b).max()), bounds.violation(v))
    mu = mult[J.shape[0] :]
    sign_upper = at_upper[active]
    wrong = 0.0
    if np.linalg.matrix_rank(K) == K.shape[1]:  # multipliers unique: their sign is defined
        wrong = max(0.0, float(np.max(-mu[sign_upper], initial=0.0)))
        wrong = max(wrong, float(np.max(mu[~sign_upper], initial=0.0)))
    return stationarity, primal, wrong, int(active.sum())


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
@pytest.mark.parametrize("weighted", [False, True], ids=["W=I", "W=diag"])
def test_kkt_conditions_with_active_bounds(robot, name, kwargs, weighted):
    rng = np.random.default_rng(31)
    w = rng.uniform(0.5, 5.0, robot.n) if weighted else np.ones(robot.n)
    qp = WeightedQP(weights=w if weighted else None, **kwargs)
    tol = KKT_TOLERANCE[backend_of(kwargs)]
    active_total = 0
    for J, b, v0, bounds in bounded_states(robot, KKT_STATES, 37):
        res = qp.solve(J, b, v0, bounds)
        assert bounds.violation(res.v) <= tol
        stationarity, primal, wrong_sign, n_active = kkt_residuals(
            w, J, b, v0, bounds, res.v, 10 * tol
        )
        scale = 1.0 + float(np.abs(w * (res.v - v0)).max())
        assert stationarity <= 100 * tol * scale, f"{name}: stationarity {stationarity:.3g}"
        assert primal <= 10 * tol, f"{name}: primal {primal:.3g}"
        assert wrong_sign <= 100 * tol * scale, f"{name}: dual sign {wrong_sign:.3g}"
        active_total += n_active
    assert active_total >= KKT_STATES  # the states do exercise the bounds


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
def test_hand_computed_example(name, kwargs):
    # min ½‖v‖² s.t. v1 + v2 = 1, v1 ≤ 0.2: v = (0.2, 0.8), the first bound active.
    J, b, v0 = np.array([[1.0, 1.0]]), np.array([1.0]), np.zeros(2)
    bounds = Bounds(np.array([-1.0, -math.inf]), np.array([0.2, math.inf]))
    res = WeightedQP(**kwargs).solve(J, b, v0, bounds)
    tol = TOLERANCE[backend_of(kwargs)]
    assert np.abs(res.v - [0.2, 0.8]).max() <= tol
    assert res.active.tolist() == [True, False]
    assert res.solve_time > 0
    # weighted: W = diag(1, 4), no bound: v = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ b = (0.8, 0.2)
    res = WeightedQP(weights=[1.0, 4.0], **kwargs).solve(J, b, v0)
    assert np.abs(res.v - [0.8, 0.2]).max() <= tol


# ---------------------------------------------------------------------- slack
def infeasible_task(robot, seed):
    rng = np.random.default_rng(seed)
    J = robot.jacobian(random_configuration(robot, rng))
    bounds = Bounds.symmetric(np.full(robot.n, 0.01))
    return J, np.array([0.5, -0.4, 0.3]), np.zeros(robot.n), bounds


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
def test_slack_returns_v_within_bounds_when_the_task_is_infeasible(robot, name, kwargs):
    J, b, v0, bounds = infeasible_task(robot, 41)
    with pytest.raises(NoSolutionFound):
        WeightedQP(**kwargs).solve(J, b, v0, bounds)
    res = WeightedQP(slack=True, **kwargs).solve(J, b, v0, bounds)
    tol = TOLERANCE[backend_of(kwargs)]
    assert res.status == "slack"
    assert bounds.violation(res.v) <= tol
    assert res.slack.shape == (3,) and np.linalg.norm(res.slack) > 0.1
    assert np.abs(J @ res.v + res.slack - b).max() <= 10 * tol


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
def test_slack_on_a_feasible_task_is_damped_least_squares(paper, name, kwargs):
    # Eliminating σ: v = v0 + W⁻¹Jᵀ(JW⁻¹Jᵀ + I/ρ)⁻¹(b − J v0) (module docstring).
    rho = DEFAULT_SLACK_WEIGHT
    for J, b, v0, bounds in inactive_states(paper, 20, 43):
        res = WeightedQP(slack=True, **kwargs).solve(J, b, v0, bounds)
        x = np.linalg.solve(J @ J.T + np.eye(3) / rho, b - J @ v0)
        assert np.abs(res.v - (v0 + J.T @ x)).max() <= TOLERANCE[backend_of(kwargs)]
        assert np.abs(res.slack - x / rho).max() <= TOLERANCE[backend_of(kwargs)]
        assert res.status == "ok"  # σ ~ 1e-7: below SLACK_TOLERANCE


# ---------------------------------------------------------------------- failures
@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
def test_no_solution_found_carries_problem_and_status(paper, name, kwargs):
    J, b, v0, bounds = infeasible_task(paper, 47)
    with pytest.raises(NoSolutionFound) as info:
        WeightedQP(**kwargs).solve(J, b, v0, bounds)
    err = info.value
    assert isinstance(err, MmqpError)
    assert isinstance(err.problem, qpsolvers.Problem)
    assert np.array_equal(err.problem.A, J) and np.array_equal(err.problem.b, b)
    assert np.array_equal(err.problem.lb, bounds.lower)
    assert err.backend == backend_of(kwargs)
    assert err.status and err.status in str(err)
    if name == "daqp-native":
        assert err.status == "daqp exitflag -1 (infeasible)"


@pytest.mark.parametrize(("name", "kwargs"), RESOLVERS, ids=RESOLVER_IDS)
@pytest.mark.parametrize("slack", [False, True])
def test_nan_is_never_passed_on(paper, name, kwargs, slack):
    J, b, v0, bounds = inactive_states(paper, 1, 53)[0]
    b = b.copy()
    b[0] = math.nan
    with pytest.raises(NoSolutionFound) as info:
        WeightedQP(slack=slack, **kwargs).solve(J, b, v0, bounds)
    assert info.value.status


def test_a_failure_does_not_poison_the_next_tick(paper):
    qp = WeightedQP()
    J, b, v0, bounds = infeasible_task(paper, 59)
    with pytest.raises(NoSolutionFound):
        qp.solve(J, b, v0, bounds)
    for J, b, v0, bounds in inactive_states(paper, 10, 61):
        v = qp.solve(J, b, v0, bounds).v
        assert np.abs(v - PseudoInverse(saturate=False).solve(J, b, v0).v).max() < 1e-12


def test_fallback_slack_triggers_and_logs(paper, caplog):
    J, b, v0, bounds = infeasible_task(paper, 67)
    qp = WeightedQP(fallback="slack")
    with caplog.at_level(logging.WARNING, logger="mmqp.resolve.qp"):
        res = qp.solve(J, b, v0, bounds)
        res2 = qp.solve(J, b, v0, bounds)
    assert res.status == res2.status == "fallback-slack"
    assert bounds.violation(res.v) <= 1e-9 and np.linalg.norm(res.slack) > 0.1
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 2  # logged every time it triggers
    assert "task slack" in warnings[0].getMessage() and "infeasible" in warnings[0].getMessage()
    # a feasible tick takes the normal path, silently
    caplog.clear()
    J, b, v0, bounds = inactive_states(paper, 1, 71)[0]
    with caplog.at_level(logging.WARNING, logger="mmqp.resolve.qp"):
        assert qp.solve(J, b, v0, bounds).status == "ok"
    assert not caplog.records


def test_fallback_pinv_triggers_and_logs(paper, caplog):
    J, b, v0, bounds = infeasible_task(paper, 73)
    w = np.linspace(1.0, 3.0, paper.n)
    qp = WeightedQP(weights=w, fallback="pinv")
    with caplog.at_level(logging.WARNING, logger="mmqp.resolve.qp"):
        res = qp.solve(J, b, v0, bounds)
    expected = PseudoInverse(weights=w).solve(J, b, v0, bounds)
    assert res.status == "fallback-pinv" and res.slack is None
    assert np.array_equal(res.v, expected.v) and np.array_equal(res.active, expected.active)
    assert bounds.violation(res.v) == 0.0
    assert len(caplog.records) == 1 and "pseudo-inverse" in caplog.records[0].getMessage()


@pytest.mark.parametrize("fallback", ["slack", "pinv"])
def test_fallbacks_still_raise_on_nan(paper, fallback):
    J, _, v0, bounds = inactive_states(paper, 1, 79)[0]
    with pytest.raises(NoSolutionFound):
        WeightedQP(fallback=fallback).solve(J, np.full(3, math.nan), v0, bounds)


def test_fallback_slack_with_slack_on_raises(paper):
    J, _, v0, bounds = inactive_states(paper, 1, 83)[0]
    with pytest.raises(NoSolutionFound):
        WeightedQP(slack=True, fallback="slack").solve(J, np.full(3, math.nan), v0, bounds)


def test_rank_deficient_task(paper):
    rng = np.random.default_rng(89)
    J = rng.normal(size=(3, paper.n))
    J[2] = J[0] + J[1]
    bounds = Bounds.symmetric(np.full(paper.n, 10.0))
    consistent = J @ rng.normal(size=paper.n)
    v = WeightedQP().solve(J, consistent, np.zeros(paper.n), bounds).v
    assert np.abs(J @ v - consistent).max() < 1e-12
    with pytest.raises(NoSolutionFound, match="exitflag -6"):
        WeightedQP().solve(J, np.array([1.0, 0.0, 0.0]), np.zeros(paper.n), bounds)
    res = WeightedQP(slack=True).solve(J, np.array([1.0, 0.0, 0.0]), np.zeros(paper.n), bounds)
    assert res.status == "slack"


# ---------------------------------------------------------------------- build
def test_build_returns_the_documented_problem(paper):
    J, b, v0, bounds = inactive_states(paper, 1, 97)[0]
    w = np.linspace(1.0, 2.0, paper.n)
    qp = WeightedQP(weights=w)
    p = qp.build(J, b, v0, bounds)
    assert np.array_equal(p.P, np.diag(w))
    assert np.allclose(p.q, -w * v0, rtol=0, atol=0)
    assert np.array_equal(p.A, J) and np.array_equal(p.b, b)
    assert np.array_equal(p.lb, bounds.lower) and np.array_equal(p.ub, bounds.upper)
    assert p.G is None and p.h is None
    # a later tick (other data, other bounds) does not change a problem already handed out
    wider = Bounds(2 * bounds.lower, 2 * bounds.upper)
    qp.solve(2 * J, 2 * b, 2 * v0, wider)
    qp.build(3 * J, 3 * b, 3 * v0, wider)
    assert np.array_equal(p.A, J) and np.array_equal(p.b, b)
    assert np.array_equal(p.q, -w * v0)
    assert np.array_equal(p.lb, bounds.lower) and np.array_equal(p.ub, bounds.upper)
    # solving the built problem with any backend gives the resolver's answer
    v = qp.solve(J, b, v0, bounds).v
    for name in ALL:
        x = qpsolvers.solve_problem(p, name, **qp_module.BACKEND_SETTINGS.get(name, {})).x
        assert np.abs(x - v).max() <= TOLERANCE[name]


def test_build_with_slack(paper):
    J, b, v0, bounds = inactive_states(paper, 1, 101)[0]
    p = WeightedQP(slack_weight=1e4).build(J, b, v0, bounds, slack=True)
    n, m = paper.n, 3
    assert p.P.shape == (n + m, n + m)
    assert np.array_equal(np.diag(p.P), np.r_[np.ones(n), np.full(m, 1e4)])
    assert np.array_equal(p.A, np.hstack([J, np.eye(m)]))
    assert np.array_equal(p.q, np.r_[-v0, np.zeros(m)])
    assert np.all(np.isinf(p.lb[n:])) and np.all(p.lb[n:] < 0) and np.all(p.ub[n:] > 0)
    assert np.array_equal(p.lb[:n], bounds.lower)
    unbounded = WeightedQP().build(J, b, v0, None)
    assert unbounded.lb is None and unbounded.ub is None


# ---------------------------------------------------------------------- warm start
@pytest.mark.parametrize(
    "kwargs", [{"backend": "daqp"}, {"backend": "osqp"}, {"backend": "daqp", "native": False}]
)
def test_warm_start_gives_the_cold_answers(paper, kwargs):
    warm, cold = WeightedQP(**kwargs), WeightedQP(warm_start=False, **kwargs)
    tol = TOLERANCE[kwargs["backend"]]
    # a sequence of nearby states, as in a run: warm starts actually start warm
    states = bounded_states(paper, 30, 103)
    for J, b, v0, bounds in states:
        a = warm.solve(J, b, v0, bounds).v
        c = cold.solve(J, b, v0, bounds).v
        assert np.abs(a - c).max() <= tol


# ---------------------------------------------------------------------- backends
@pytest.mark.parametrize("name", ["gurobi", "mosek"])
def test_missing_backend_names_the_installed_ones_and_the_pip_command(name):
    assert name not in qpsolvers.available_solvers
    with pytest.raises(SolverNotFound) as info:
        WeightedQP(backend=name)
    message = str(info.value)
    for installed in qpsolvers.available_solvers:
        assert installed in message
    assert f"pip install qpsolvers[{name}]" in message
    package = {"gurobi": "gurobipy", "mosek": "mosek"}[name]
    assert f"pip install {package}" in message
    assert info.value.backend == name
    assert info.value.installed == tuple(qpsolvers.available_solvers)
    assert isinstance(info.value, MmqpError)


def test_unknown_backend_is_named():
    with pytest.raises(SolverNotFound, match="'nonesuch' is not a backend qpsolvers knows") as e:
        WeightedQP(backend="nonesuch")
    assert all(name in str(e.value) for name in available_backends())


def test_backend_names_and_alias():
    assert DEFAULT_BACKEND in available_backends()
    assert WeightedQP().native and WeightedQP().backend == "daqp"
    assert WeightedQP(backend="proxsuite").backend == "proxqp"
    assert WeightedQP(backend="OSQP").backend == "osqp"
    assert WeightedQP(backend="osqp").native  # every backend with one takes its native path
    assert not WeightedQP(backend="osqp", native=False).native
    assert WeightedQP.name == "qp"


def test_osqp_settings_are_the_documented_tight_ones():
    settings = WeightedQP(backend="osqp").settings
    assert settings["eps_abs"] <= 1e-9 and settings["eps_rel"] <= 1e-9
    assert settings["polishing"] is True
    assert WeightedQP(backend="osqp", settings={"max_iter": 5}).settings["max_iter"] == 5


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"weights": [1.0, -1.0]},
            r"weights = \[1.0, -1.0\] is not accepted; accepted: a \(n,\) array",
        ),
        ({"weights": [1.0, math.nan]}, "weights"),
        ({"weights": np.ones((2, 2))}, "weights"),
        ({"slack_weight": 0.0}, r"slack_weight = 0.0 is not accepted; accepted: a number > 0$"),
        ({"slack_weight": math.inf}, r"slack_weight = inf is not accepted; accepted: a number > 0"),
        (
            {"active_tolerance": -1.0},
            r"active_tolerance = -1.0 is not accepted; accepted: a number >= 0",
        ),
        (
            {"fallback": "retry"},
            "fallback = 'retry' is not accepted; accepted: one of raise, slack, pinv",
        ),
        ({"slack": 1}, "slack = 1 is not accepted; accepted: true or false"),
        ({"warm_start": "yes"}, "warm_start = 'yes' is not accepted; accepted: true or false"),
        ({"backend": 3}, r"backend = 3 is not accepted; accepted: a QP backend name"),
    ],
)
def test_parameter_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        WeightedQP(**kwargs)


def test_shape_errors(paper):
    J, b, v0, bounds = inactive_states(paper, 1, 107)[0]
    qp = WeightedQP()
    with pytest.raises(ParameterError, match="b has shape"):
        qp.solve(J, b[:2], v0, bounds)
    with pytest.raises(ParameterError, match="v0"):
        qp.solve(J, b, v0[:3], bounds)
    with pytest.raises(ParameterError, match="J has shape"):
        qp.solve(J[0], b, v0, bounds)
    with pytest.raises(ParameterError, match="bounds have shape"):
        qp.solve(J, b, v0, Bounds.symmetric(np.ones(3)))
    with pytest.raises(ParameterError, match="weights have 3 entries"):
        WeightedQP(weights=np.ones(3)).solve(J, b, v0, bounds)


@pytest.mark.parametrize(
    "name", ["mmqp.resolve.backends", "mmqp.resolve.native", "mmqp.resolve.workspace"]
)
def test_the_backend_modules_export_sorted_names(name):
    module = importlib.import_module(name)
    assert module.__all__ == sorted(module.__all__, key=isort_key)
    for attr in module.__all__:
        assert hasattr(module, attr)


def test_names_moved_to_the_backend_modules_still_import_from_qp():
    from mmqp.resolve import backends, native

    for name in ("BACKEND_SETTINGS", "DEFAULT_BACKEND", "NATIVE_BACKENDS", "SolverNotFound"):
        assert getattr(qp_module, name) is getattr(backends, name)
    assert qp_module.DAQP_EXITFLAGS is native.DAQP_EXITFLAGS


def test_module_exports_resolve_and_are_sorted():
    assert qp_module.__all__ == sorted(qp_module.__all__, key=isort_key)
    for name in qp_module.__all__:
        assert hasattr(qp_module, name)
    import mmqp.resolve

    assert "WeightedQP" in mmqp.resolve.__all__
    assert mmqp.resolve.__all__ == sorted(mmqp.resolve.__all__, key=isort_key)


def test_native_true_is_refused_for_a_backend_without_a_native_path():
    without = [b for b in available_backends() if b not in NATIVE_BACKENDS]
    if not without:
        pytest.skip("every installed backend has a native path")
    with pytest.raises(ParameterError, match="native = True is not accepted; accepted: None or"):
        WeightedQP(backend=without[0], native=True)
