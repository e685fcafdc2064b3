"""The power-cost resolver qp-power: its KKT conditions, its eq. (11) limit, its power
model against the energy meter and the plant, and its bad input."""

import dataclasses
import json

import numpy as np
import pytest
import qpsolvers
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.cli import main
from mmqp.config import scenario_from_toml
from mmqp.energy import EnergyModel
from mmqp.errors import ConfigError, ParameterError
from mmqp.plant import Plant, PlantOptions
from mmqp.plant.ground import yaw_factor
from mmqp.resolve import RESOLVERS, Bounds, PowerQP
from mmqp.resolve.power_model import build_power_model, huber
from mmqp.scenario import Scenario

ACTIVE = 1e-7


def _state(robot, rng):
    """A random arm configuration within its limits, its task Jacobian and gravity."""
    lo = robot.model.lowerPositionLimit[robot.arm_q_index]
    hi = robot.model.upperPositionLimit[robot.arm_q_index]
    q_arm = lo + (hi - lo) * rng.uniform(0.2, 0.8, size=lo.size)
    q = robot.configuration(0.0, 0.0, rng.uniform(-np.pi, np.pi), q_arm)
    _, J = robot.kinematics(q)
    return q, J


def _no_friction_table(table, *, viscous=True):
    """The table with Coulomb friction (and optionally viscous friction) set to 0."""
    acts = tuple(
        dataclasses.replace(
            a, coulomb_friction=0.0, **({} if viscous else {"viscous_friction": 0.0})
        )
        for a in table.actuators
    )
    return dataclasses.replace(table, actuators=acts, rolling_resistance=0.0)


def _kkt(qp, J, b, v0, bounds, slack=False):
    """Solve in x-space and return (x, P, q, A, b, lb, ub) of the QP solved."""
    x, ws = qp._solve(J, b, v0, bounds, slack)
    return (
        x,
        ws.P.copy(),
        ws.q.copy(),
        ws.A.copy(),
        ws.b_upper.copy(),
        ws.lower[: ws.N],
        ws.upper[: ws.N],
        ws,
    )


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), slack=st.booleans())
def test_kkt_conditions_on_random_ticks(paper, seed, slack):
    """Stationarity with multipliers, complementarity (box and L1 pairs), feasibility."""
    rng = np.random.default_rng(seed)
    qp = PowerQP(paper, v0_weight=float(rng.uniform(0.05, 5.0)), slack=slack)
    q, J = _state(paper, rng)
    qp.observe(q)
    qp.u_star = float(rng.uniform(-0.5, 0.5))
    b = rng.normal(0.0, 0.3, 3)
    v0 = rng.normal(0.0, 0.3, paper.n)
    limit = rng.uniform(0.2, 2.0, paper.n)
    lower, upper = -limit, limit * rng.uniform(0.3, 1.0, paper.n)
    if not slack:  # widen the box round a point of J v = b, so the exact task is feasible
        v_task = np.linalg.lstsq(J, b, rcond=None)[0]
        lower, upper = np.minimum(lower, v_task - 0.01), np.maximum(upper, v_task + 0.01)
    x, P, c, A, rhs, lb, ub, ws = _kkt(qp, J, b, v0, Bounds(lower, upper), slack)
    scale = 1.0 + np.abs(c).max()
    # primal feasibility
    np.testing.assert_allclose(A @ x, rhs, atol=1e-8 * scale)
    assert np.all(x >= lb - 1e-8) and np.all(x <= ub + 1e-8)
    # stationarity: P x + c + Aᵀ y + μ = 0 with μ = 0 off the active box
    r = P @ x + c
    at_lower = x <= lb + ACTIVE
    at_upper = x >= ub - ACTIVE
    free = ~(at_lower | at_upper)
    y, *_ = np.linalg.lstsq(A[:, free].T, -r[free], rcond=None)
    mu = -(r + A.T @ y)
    np.testing.assert_allclose(mu[free], 0.0, atol=1e-6 * scale)
    # dual feasibility = the sign of the box multipliers (μ = μ_upper − μ_lower)
    assert np.all(mu[at_lower & ~at_upper] <= 1e-6 * scale)
    assert np.all(mu[at_upper & ~at_lower] >= -1e-6 * scale)
    # complementarity of the L1 pairs: t⁺ t⁻ = 0, so t⁺ + t⁻ is the absolute value
    tp, tm = x[ws.t_plus], x[ws.t_minus]
    assert np.all(np.minimum(tp, tm) <= 1e-7)
    v = x[: paper.n]
    np.testing.assert_allclose((tp - tm)[:-1], qp.model.A @ v, atol=1e-8)


def test_limit_power_scale_zero_is_eq11(paper):
    """s = 0, ε > 0, no bound active: the command is eq. (11), J⁺b + (I − J⁺J) v0."""
    rng = np.random.default_rng(3)
    qp = PowerQP(paper, v0_weight=0.7, power_scale=0.0)
    for _ in range(20):
        q, J = _state(paper, rng)
        qp.observe(q)
        b, v0 = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, paper.n)
        Jp = np.linalg.pinv(J)
        expected = Jp @ b + (np.eye(paper.n) - Jp @ J) @ v0
        wide = Bounds.symmetric(np.full(paper.n, 1e3))
        for bounds in (None, wide):
            np.testing.assert_allclose(qp.solve(J, b, v0, bounds).v, expected, atol=1e-8)


def test_only_quadratic_terms_give_the_weighted_pseudo_inverse(paper):
    """c = 0, g = 0, no turning: W = 2H + εI + δ LᵀL and v0 shifted to ε W⁻¹ v0."""
    table = _no_friction_table(paper.actuators())
    eps = 0.3
    qp = PowerQP(paper, table, plant_options=PlantOptions(ground="none"), v0_weight=eps)
    assert np.all(qp.model.coulomb == 0.0)
    W = qp.hessian + qp.delta * qp.L.T @ qp.L
    rng = np.random.default_rng(5)
    for _ in range(10):
        _, J = _state(paper, rng)
        b, v0 = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, paper.n)
        qp.v_prev = np.zeros(paper.n)  # the acceleration term's linear part is 0
        Wi = np.linalg.inv(W)
        shifted = eps * Wi @ v0
        expected = shifted + Wi @ J.T @ np.linalg.solve(J @ Wi @ J.T, b - J @ shifted)
        np.testing.assert_allclose(qp.solve(J, b, v0).v, expected, atol=1e-8)
        # and the regularisation is small: within 1e-3 (relative) of W = 2H + εI
        Wi0 = np.linalg.inv(qp.hessian)
        shifted = eps * Wi0 @ v0
        plain = shifted + Wi0 @ J.T @ np.linalg.solve(J @ Wi0 @ J.T, b - J @ shifted)
        assert np.abs(expected - plain).max() < 1e-3 * (1 + np.abs(plain).max())


def _meter_power(meter, tau, omega):
    """Servo power summed over the motors, without standby [W]."""
    ev = meter.evaluate(tau[None], omega[None], np.zeros((1, omega.size)))
    return float(ev.servo_power.sum() - ev.term("standby").sum())


def test_gravity_and_quadratic_terms_equal_the_meter_while_motoring(paper):
    """Without Coulomb friction the meter's power is quadratic in v: H and g(q) exactly."""
    table = _no_friction_table(paper.actuators())
    model = build_power_model(paper, table, PlantOptions(ground="none"))
    meter = EnergyModel(table)
    qp = PowerQP(paper, table, plant_options=PlantOptions(ground="none"))
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(40):
        q, _ = _state(paper, rng)
        g = paper.dynamics(q, np.zeros(paper.n)).g[2:]
        h = np.zeros(model.A.shape[0])
        h[model.arm_rows] = g[model.arm_joints]
        v = rng.normal(0.0, 0.02, paper.n)
        omega = model.A @ v
        ev = meter.evaluate(h[None], omega[None], np.zeros((1, omega.size)))
        if np.any(ev.motor_power <= 0):  # a braking motor: the model's other branch
            continue
        # finite difference of the gravity term: the meter's slope along v at 0
        d = 1e-6
        slope = (_meter_power(meter, h, d * omega) - _meter_power(meter, h, 0 * omega)) / d
        linear, l1 = model.gravity_terms(g)
        lifting = linear @ v + l1 @ np.abs(omega)  # the model's slope at lifting motors
        exact = linear @ v + (np.sign(omega * h) * l1) @ np.abs(omega)  # a·ω summed
        assert slope == pytest.approx(exact, rel=1e-5, abs=1e-6)
        # the whole difference is the quadratic form plus the linear term a·ω
        diff = _meter_power(meter, h, omega) - _meter_power(meter, h, 0 * omega)
        assert diff == pytest.approx(v @ model.quadratic @ v + exact, rel=1e-9, abs=1e-12)
        assert lifting >= exact - 1e-12  # lowering is never credited more than lifting costs
        checked += 1
    assert checked >= 10
    qp.observe(q)  # the resolver's linear cost is the model's, linearised at q
    np.testing.assert_allclose(qp.costs()[0], model.gravity_terms(g)[0])


def test_coulomb_l1_term_equals_the_meter_up_to_the_constant_it_leaves_out(paper):
    """Moving motors: meter(v) − meter(0) = vᵀHv + c|Av| + Σ R τ_c²/(k_t² η) (left out)."""
    table = paper.actuators()
    model = build_power_model(paper, table, PlantOptions(ground="none"))
    meter = EnergyModel(table)
    left_out = sum(a.resistance * (a.coulomb_friction / a.k_t) ** 2 for a in table.actuators)
    left_out /= table.drive_efficiency
    rng = np.random.default_rng(2)
    for _ in range(10):
        v = rng.normal(0.0, 0.3, paper.n)
        omega = model.A @ v
        omega = np.where(np.abs(omega) < 0.5, 0.5 * np.sign(omega + 1e-12), omega)
        v = np.linalg.solve(model.A, omega)
        diff = _meter_power(meter, np.zeros_like(omega), omega) - _meter_power(
            meter, np.zeros_like(omega), 0 * omega
        )
        modelled = model.power(v, np.zeros(paper.arm_dofs), 0.0)
        assert diff == pytest.approx(modelled + left_out, rel=1e-9)


def test_effective_track_and_turning_torque_against_the_plant(paper):
    """Steady turn on the plant: motor speeds differ by ω χ B/(r c), torques by M r c/(χ B)."""
    table = paper.actuators()
    options = PlantOptions()
    model = build_power_model(paper, table, options)
    plant = Plant(paper.copy(), table, options)
    q = paper.configuration(0.0, 0.0, 0.0, np.zeros(paper.arm_dofs))
    plant.reset(q)
    v_ref = np.zeros(paper.n)
    v_ref[:2] = 0.3, 0.4
    for _ in range(30):  # 3 s: the loops settle in ~0.2 s
        step = plant.step(v_ref, 0.1)
    drive = model.drive
    left, right = drive.left, drive.right
    u, w = step.v[0], step.v[1]
    spec = paper.spec
    chain = table.chain_ratio
    effective = drive.chi * spec.track
    assert effective > spec.track * 1.5  # the effective track, not the geometric one
    speed = step.omega[-1]
    assert speed[right] - speed[left] == pytest.approx(
        w * effective / (spec.wheel_radius * chain), rel=1e-6
    )
    # turning torque per motor from the yaw moment through the effective track
    turn = 0.5 * (step.tau[-1, right] - step.tau[-1, left])
    f = model.ground.moment * np.abs(yaw_factor(drive, model.ground, np.array(u), np.array(w)))
    assert turn == pytest.approx(float(f) * spec.wheel_radius * chain / effective, rel=0.02)
    # the geometric track would predict 1.79 times the torque
    assert abs(turn / (float(f) * spec.wheel_radius * chain / spec.track) - 1.0) > 0.3
    # the model's slope D(u) is the ground's ∂M/∂ω at ω = 0
    slope = model.yaw_slope()(u)
    dm = (
        model.ground.moment
        * float(yaw_factor(drive, model.ground, np.array(u), np.array(1e-4)))
        / 1e-4
    )
    assert slope == pytest.approx(dm, rel=1e-3)


def test_huber_turning_model_is_below_the_secant_and_continuous():
    assert huber(0.0, 100.0, 30.0) == 0.0
    knee = 30.0 / 200.0
    assert huber(knee, 100.0, 30.0) == pytest.approx(100.0 * knee**2)
    assert huber(knee * (1 + 1e-9), 100.0, 30.0) == pytest.approx(100.0 * knee**2, rel=1e-6)
    assert huber(1.0, 100.0, 30.0) < 30.0 * 1.0
    assert huber(1.0, 0.0, 30.0) == 0.0


def test_power_minimiser_uses_less_modelled_power_than_eq11(paper):
    """At s = 1 the QP's modelled power (+ acceleration term) is at most eq. (11)'s."""
    rng = np.random.default_rng(7)
    qp = PowerQP(paper, v0_weight=1e-3)
    for _ in range(10):
        q, J = _state(paper, rng)
        qp.observe(q)
        b, v0 = rng.normal(0, 0.3, 3), np.zeros(paper.n)
        g = paper.dynamics(q, np.zeros(paper.n)).g[2:]
        qp.v_prev = np.zeros(paper.n)
        v = qp.solve(J, b, v0).v
        qp.u_star = 0.0
        pinv = np.linalg.pinv(J) @ b
        H_a = qp.model.inertial
        mine = qp.model.power(v, g, 0.0) + v @ H_a @ v
        assert mine <= qp.model.power(pinv, g, 0.0) + pinv @ H_a @ pinv + 1e-3


def test_registered_and_scenario_option(paper):
    assert "qp-power" in RESOLVERS
    s = scenario_from_toml('distance = 1.0\n[resolver]\nkind = "qp-power"\npower_v0_weight = 2.0\n')
    assert s.resolver == "qp-power" and s.power_v0_weight == 2.0
    qp = RESOLVERS.get("qp-power")(s, paper)
    assert isinstance(qp, PowerQP) and qp.v0_weight == 2.0


def test_bad_toml_value_is_one_line():
    with pytest.raises(ConfigError) as e:
        scenario_from_toml('distance = 1.0\n[resolver]\npower_v0_weight = "big"\n')
    assert "\n" not in str(e.value) and "power_v0_weight" in str(e.value)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_v0_weight_is_one_line(value, paper):
    with pytest.raises(ConfigError) as e:
        Scenario(power_v0_weight=value, distance=1.0)
    assert "\n" not in str(e.value) and "power_v0_weight" in str(e.value)
    with pytest.raises(ParameterError) as e:
        PowerQP(paper, v0_weight=value)
    assert "\n" not in str(e.value)


def test_cli_bad_option_exits_2(capsys):
    assert main(["run", "--resolver", "qp-power", "--power-v0-weight", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "power_v0_weight" in err[0]


def test_mmqp_run_qp_power_end_to_end(tmp_path):
    out = tmp_path / "r"
    code = main(
        ["run", "--resolver", "qp-power", "--distance", "1.5", "--out", str(out), "--no-progress"]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["status"] == "completed" and summary["distance"] >= 1.5 - 1e-6
    assert summary["fallback_ticks"] == 0 and summary["max_error"] < 0.02


@pytest.mark.slow
def test_mmqp_run_qp_power_on_the_dynamic_plant(tmp_path):
    out = tmp_path / "r"
    code = main(
        ["run", "--resolver", "qp-power", "--distance", "1.5", "--out", str(out), "--no-progress"]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["status"] == "completed" and summary["max_error"] < 0.02
    assert summary["energy"]["energy"] > 0


@pytest.mark.parametrize("backend", ["quadprog", "proxqp", "clarabel", "osqp", "piqp"])
def test_other_backends_agree_with_daqp(paper, backend):
    """Every native backend solves the same QP (the semi-definite block regularised)."""
    if backend not in qpsolvers.available_solvers:
        pytest.skip(f"{backend} is not installed")
    rng = np.random.default_rng(13)
    ref = PowerQP(paper)
    other = PowerQP(paper, backend=backend)
    for _ in range(5):
        q, J = _state(paper, rng)
        b, v0 = rng.normal(0, 0.3, 3), rng.normal(0, 0.3, paper.n)
        bounds = Bounds.symmetric(rng.uniform(0.3, 2.0, paper.n))
        for qp in (ref, other):
            qp.observe(q)
        a, c = ref.solve(J, b, v0, bounds).v, other.solve(J, b, v0, bounds).v
        np.testing.assert_allclose(c, a, atol=1e-5)
