"""The wheels' rim-speed rows |u ± ω·B_eff/2| ≤ u_max: derived, and kept by every QP resolver."""

from __future__ import annotations

import numpy as np
import pytest

from mmqp.build import build
from mmqp.limits import Bounds, Limits, wheel_rows
from mmqp.plant.drive import default_track_factor
from mmqp.resolve import WeightedQP
from mmqp.resolve.natives import NATIVE_SOLVERS
from mmqp.resolve.power import PowerQP
from mmqp.resolve.qp import available_backends
from mmqp.resolve.weights import null_space_target, weights
from mmqp.scenario import Scenario
from mmqp.sim import simulate

#: How far a command may cross a row (daqp's primal tolerance is 1e-9).
ROW_TOLERANCE = 1e-8


def _tick(paper):
    """J, b and a v0 that asks for a fast turn at speed: the outer wheel over its limit."""
    sim = build(Scenario(path="chair", plant="kinematic"))
    q = sim.q0
    _, J = paper.kinematics(q)
    b = np.array([0.4, 0.1, 0.0])
    v0 = np.zeros(paper.n)
    v0[:2] = (0.7, 3.0)
    return q, J, b, v0


def test_rows_are_the_plants_wheel_speeds(paper):
    rows = wheel_rows(paper)
    table = paper.actuators()
    chi = default_track_factor(table.wheelbase, paper.spec.track)
    assert rows.track == pytest.approx(chi * paper.spec.track)
    assert rows.limit.tolist() == pytest.approx([paper.velocity_limit[0]] * 2)
    v = np.zeros(paper.n)
    v[:2] = (0.5, 1.0)
    left, right = rows.speeds(v)
    assert left == pytest.approx(0.5 - rows.track / 2)
    assert right == pytest.approx(0.5 + rows.track / 2)
    assert Limits(velocity=False).wheel_rows(paper) is None
    assert Limits().wheel_rows(paper) is not None


def test_a_binding_wheel_row_meets_the_kkt_conditions(paper):
    rows = wheel_rows(paper)
    _, J, b, v0 = _tick(paper)
    w = weights("platform", paper)
    box = Bounds.symmetric(paper.velocity_limit)
    free = WeightedQP(weights=w).solve(J, b, v0, box).v
    assert rows.violation(free) > 0.01  # without the rows the outer wheel is over
    res = WeightedQP(weights=w, rows=rows).solve(J, b, v0, box)
    v = res.v
    assert rows.violation(v) < ROW_TOLERANCE
    assert np.abs(J @ v - b).max() < 1e-9
    g = rows.speeds(v)
    upper = np.abs(g - rows.limit) < 1e-7
    lower = np.abs(g + rows.limit) < 1e-7
    assert upper.any() or lower.any()  # the row is active
    assert res.active[0] and res.active[1]
    # stationarity: W (v − v0) + Jᵀ λ + Σ μ_i s_i G_iᵀ + Σ ν_j s_j e_j = 0, μ, ν ≥ 0
    box_up = np.abs(v - box.upper) < 1e-7
    box_lo = np.abs(v - box.lower) < 1e-7
    cols = [J.T]
    signs = []
    for i in np.flatnonzero(upper | lower):
        cols.append((rows.G[i] * (1.0 if upper[i] else -1.0))[:, None])
        signs.append(True)
    eye = np.eye(paper.n)
    for j in np.flatnonzero(box_up | box_lo):
        cols.append((eye[j] * (1.0 if box_up[j] else -1.0))[:, None])
        signs.append(True)
    K = np.hstack(cols)
    grad = w * (v - null_space_target(J, v0))  # the weighted QP pulls to v0's null part
    mult, *_ = np.linalg.lstsq(K, -grad, rcond=None)
    assert np.abs(K @ mult + grad).max() < 1e-8
    assert np.all(mult[3:] >= -1e-9)  # inequality multipliers are non-negative


@pytest.mark.parametrize(
    ("backend", "native"),
    [(name, True) for name in NATIVE_SOLVERS]
    + [("daqp", False), ("quadprog", False), ("proxqp", False)],
)
def test_every_backend_keeps_the_rows_and_agrees_with_daqp(paper, backend, native):
    if backend not in available_backends():
        pytest.skip(f"{backend} is not installed")
    rows = wheel_rows(paper)
    _, J, b, v0 = _tick(paper)
    w = weights("platform", paper)
    box = Bounds.symmetric(paper.velocity_limit)
    exact = WeightedQP(weights=w, rows=rows).solve(J, b, v0, box).v
    v = WeightedQP(weights=w, rows=rows, backend=backend, native=native).solve(J, b, v0, box).v
    assert rows.violation(v) < 1e-6
    assert np.abs(v - exact).max() < 1e-5


def test_qp_power_keeps_the_rows(paper):
    rows = wheel_rows(paper)
    q, J, b, v0 = _tick(paper)
    qp = PowerQP(paper, paper.actuators())
    qp.set_rows(rows)
    qp.observe(q)
    v = qp.solve(J, b, v0, Bounds.symmetric(paper.velocity_limit)).v
    assert rows.violation(v) < ROW_TOLERANCE
    assert np.abs(J @ v - b).max() < 1e-8


def test_no_row_active_leaves_the_qp_unchanged(paper):
    """Far from the rows the QP with them is the QP without them (and so eq. (11) with W = I)."""
    rows = wheel_rows(paper)
    _, J, b, _ = _tick(paper)
    v0 = np.zeros(paper.n)
    box = Bounds.symmetric(paper.velocity_limit)
    with_rows = WeightedQP(rows=rows).solve(J, b, v0, box).v
    without = WeightedQP().solve(J, b, v0, box).v
    assert rows.violation(with_rows * 1.5) == 0.0
    assert np.abs(with_rows - without).max() < 1e-12


def test_the_controller_hands_its_rows_to_the_qp():
    sim = build(Scenario(path="chair", resolver="qp", weights="platform", plant="kinematic"))
    assert sim.controller.resolver.rows is not None
    off = build(Scenario(path="chair", resolver="qp", plant="kinematic", limits=("position",)))
    assert off.controller.resolver.rows is None


def test_chair_qp_platform_commands_stay_within_the_wheels():
    """The chair's qp-platform cell (the compare matrix's scenario), first metres."""
    scenario = Scenario(
        path="chair", speed_law="constant", resolver="qp", weights="platform",
        limits=("velocity", "position"), fallback="slack", distance=6.0,
    )  # fmt: skip
    sim = build(scenario)
    run = simulate(sim)
    rows = wheel_rows(sim.robot)
    assert rows.violation(run["v_c"]) < ROW_TOLERANCE
    assert run.summary.status == "completed"


def test_mpc_plans_within_the_wheels_over_its_horizon():
    sim = build(
        Scenario(path="chair", resolver="mpc", plant="kinematic", mpc_proximal=0.0,
                 mpc_horizon=0.5, mpc_steps=5, limits=("velocity", "position"))
    )  # fmt: skip
    ctrl, q = sim.controller, sim.q0
    mpc, robot = ctrl.resolver, sim.robot
    rows = wheel_rows(robot)
    tick = ctrl.step(q, 0.0)
    h = robot.fk(q)
    sample = sim.path.nearest_sample(h, 0.0)
    v0 = tick.v0.copy()
    v0[:2] = (0.7, 4.0)  # a fast turn at speed: the first move's outer wheel would be over
    mpc.observe(q, sample.s, sample)
    v = mpc.solve(tick.J, tick.b, v0, Bounds.symmetric(robot.velocity_limit)).v
    plan = mpc.last_plan
    assert rows.violation(plan) < ROW_TOLERANCE
    assert rows.violation(v) < ROW_TOLERANCE
    assert np.max(np.abs(rows.speeds(v))) > rows.limit[0] - 1e-6  # the row binds
