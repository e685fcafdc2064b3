"""The friction-consistent ground model (issue 11): budget, limits, trend, plant consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.actuators import load_actuator_table
from mmqp.errors import ParameterError
from mmqp.plant import Plant, PlantOptions
from mmqp.plant.drive import build_drive
from mmqp.plant.ground import (
    ground_forces,
    shear_factor,
    slip_arm,
    wheel_forces,
    yaw_factor,
    yaw_factor_function,
)

T0 = 0.05
ARM = np.array([0.3, 0.6, -0.9, 0.2, 0.7, 0.1])
#: Wheel-contact slip per unit yaw rate (4, 2), built from the geometry in each test.


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def drive_for(robot, table, **options):
    return build_drive(robot, table, PlantOptions(**options))


def uneven_loads(drive):
    """Loads of a centre of mass off to the front left (none zero)."""
    weight = 300.0
    fx, fy = 0.5 + 0.06 / drive.wheelbase, 0.5 + 0.04 / drive.track
    return weight * np.array([fx * fy, (1 - fx) * fy, fx * (1 - fy), (1 - fx) * (1 - fy)])


def slip_arms(drive):
    c = (drive.chi - 1.0) * drive.track / 2.0
    x = drive.wheelbase / 2.0
    return np.array([[c, x], [c, -x], [-c, x], [-c, -x]])


def chassis_speeds(drive, omega_motors):
    """(u, ω) of (k, n_act) motor output speeds."""
    return omega_motors @ drive.A_inv[0], omega_motors @ drive.A_inv[1]


def tight_curves(plant, robot, seconds):
    """Drive curves down to a 0.1 m radius, spins and reversals, the arm swinging.

    Yields (loads at the period's start, PlantStep) per control period.
    """
    for j in range(round(seconds / T0)):
        t = j * T0
        v_ref = np.zeros(robot.n)
        v_ref[0] = 0.35 * math.sin(0.9 * t)
        v_ref[1] = 1.6 * math.sin(0.6 * t + 0.4)
        v_ref[2:] = 0.4 * np.sin(0.7 * t + np.arange(robot.n - 2))
        loads = plant.wheel_loads()
        yield loads, plant.step(v_ref, T0)


@pytest.mark.parametrize("ground", ["combined-slip", "slip"])
def test_no_wheel_force_exceeds_its_friction_budget_at_any_internal_step(paper, table, ground):
    """Every internal step of 6 s of tight curves: |F_i| ≤ μ N_i, and the plant applies F."""
    options = PlantOptions(ground=ground)
    drive = build_drive(paper, table, options)
    plant = Plant(paper, table, options)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM))
    arms = slip_arms(drive)
    worst, radii = 0.0, []
    for loads, out in tight_curves(plant, paper, 6.0):
        ground_now = ground_forces(drive, loads)
        start = out.omega - 0.5 * out.alpha * options.dt  # the speeds each step's force used
        for speeds in (start, out.omega):
            u, w = chassis_speeds(drive, speeds)
            forces = wheel_forces(drive, ground_now, u, w)
            ratio = np.linalg.norm(forces, axis=2) / (drive.mu_lat * loads)
            worst = max(worst, float(ratio.max()))
        radii.append(np.abs(u / w).min())
        # the plant's ground power is exactly these forces' (plus rolling) at the mid speeds
        slip_power = -np.einsum("kij,ij->k", forces, arms) * w
        rolling = (np.tanh(out.omega / options.friction_speed) * out.omega) @ ground_now.rolling
        assert out.ground_power == pytest.approx(slip_power + rolling, rel=1e-9, abs=1e-9)
    assert min(radii) < 0.1  # the run did turn tightly
    assert worst <= 1.0 + 1e-9
    assert worst > 0.9  # and used most of the budget somewhere


def test_the_kozlowski_closed_form_exceeds_the_budget(paper, table):
    """The upper bound: lateral μN plus longitudinal μN·L/B, sqrt(1 + (L/B)²) of the budget."""
    drive = drive_for(paper, table, ground="kozlowski")
    loads = uneven_loads(drive)
    forces = wheel_forces(drive, ground_forces(drive, loads), np.array([0.0]), np.array([1.0]))
    ratio = np.linalg.norm(forces[0], axis=1) / (drive.mu_lat * loads)
    expected = math.hypot(1.0, drive.wheelbase / drive.track)
    assert ratio == pytest.approx(np.full(4, expected * math.tanh(1.0 / _yaw_eps(drive))))
    assert ratio.min() > 1.3


def _yaw_eps(drive):
    return drive.options.friction_speed * drive.r * drive.chain / (drive.wheelbase / 2.0)


def test_pure_spin_tends_to_the_coulomb_moment_as_the_patch_stiffens(paper, table):
    """κ → ∞ (and |ω| far above the smoothing): every contact slides at full μ N, the
    "slip" model's μ ρ Σ N; φ(a) = 1 − O(1/a)."""
    loads = uneven_loads(drive_for(paper, table))
    closed = None
    for kappa, tol in ((1e2, 3e-2), (1e4, 1e-3)):
        drive = drive_for(paper, table, slip_stiffness=kappa)
        ground = ground_forces(drive, loads)
        moment = ground.moment * float(yaw_factor(drive, ground, 0.0, 50.0))
        closed = drive.mu_lat * slip_arm(drive) * loads.sum()
        assert moment == pytest.approx(closed, rel=tol)
        assert moment < closed
    assert ground.moment == pytest.approx(closed, rel=1e-12)


def test_pure_spin_at_the_default_stiffness(paper, table):
    """u = 0: a = κ ρ/(χ B/2) on every wheel, the moment μ ρ Σ N φ(a)."""
    drive = drive_for(paper, table)
    loads = uneven_loads(drive)
    ground = ground_forces(drive, loads)
    rho, kappa = slip_arm(drive), drive.options.slip_stiffness
    a = kappa * rho / (drive.chi * drive.track / 2.0)
    phi = 1.0 - (1.0 - math.exp(-a)) / a
    moment = ground.moment * float(yaw_factor(drive, ground, 0.0, 2.0))
    assert moment == pytest.approx(drive.mu_lat * rho * loads.sum() * phi, rel=1e-4)


def test_large_radius_moment_falls_as_one_over_the_radius(paper, table):
    """R → ∞: M R → κ ρ² μ Σ N / 2 (the patch's linear, elastic regime)."""
    drive = drive_for(paper, table)
    loads = uneven_loads(drive)
    ground = ground_forces(drive, loads)
    rho, kappa = slip_arm(drive), drive.options.slip_stiffness
    limit = kappa * rho**2 * drive.mu_lat * loads.sum() / 2.0
    for radius in (1e3, 1e4):
        u = 0.5
        moment = ground.moment * float(yaw_factor(drive, ground, u, u / radius))
        assert moment * radius == pytest.approx(limit, rel=2.0 / radius * 10)


def test_rolling_resistance_is_the_closed_form_on_a_straight_line(paper, table):
    """ω = 0: no yaw moment; the side motors meet μ_rr N r per wheel, times the chain."""
    drive = drive_for(paper, table)
    loads = uneven_loads(drive)
    ground = ground_forces(drive, loads)
    assert float(yaw_factor(drive, ground, 0.4, 0.0)) == 0.0
    lever = drive.r * drive.chain
    assert ground.rolling[drive.left] == pytest.approx(drive.mu_rr * loads[:2].sum() * lever)
    assert ground.rolling[drive.right] == pytest.approx(drive.mu_rr * loads[2:].sum() * lever)
    u = 0.4
    power = ground.rolling @ np.abs(drive.A @ np.r_[u, 0.0, np.zeros(drive.A.shape[0] - 2)])
    assert power == pytest.approx(drive.mu_rr * loads.sum() * u, rel=1e-12)


def test_turning_resistance_falls_with_the_radius(paper, table):
    """The trend Morales et al. (2009) and Yu et al. (2010) measure: beyond the inner
    wheel's pivot radius χ B/2 the moment at a given speed falls monotonically with R."""
    drive = drive_for(paper, table)
    ground = ground_forces(drive, uneven_loads(drive))
    radii = np.geomspace(drive.chi * drive.track / 2.0, 50.0, 200)
    speed = 0.5
    moments = ground.moment * yaw_factor(drive, ground, np.full_like(radii, speed), speed / radii)
    assert np.all(np.diff(moments) < 0.0)
    assert moments[-1] < 0.1 * moments[0]
    # the closed forms do not fall: kozlowski and slip give one moment at every radius
    near = radii[radii < 2.0]  # yaw rates ≥ 0.25 rad/s, far above the tanh's smoothing
    for model in ("kozlowski", "slip"):
        d = drive_for(paper, table, ground=model)
        g = ground_forces(d, uneven_loads(d))
        flat = g.moment * yaw_factor(d, g, np.full_like(near, speed), speed / near)
        assert np.ptp(flat) < 1e-9 * flat.max()


@settings(max_examples=60, deadline=None)
@given(
    u=st.floats(-1.0, 1.0),
    w=st.floats(-3.0, 3.0),
    kappa=st.floats(1.0, 100.0),
)
def test_the_plant_loop_factor_is_the_vectorised_one(paper, table, u, w, kappa):
    drive = drive_for(paper, table, slip_stiffness=kappa)
    ground = ground_forces(drive, uneven_loads(drive))
    motors = drive.A @ np.r_[u, w, np.zeros(drive.A.shape[0] - 2)]
    scalar = yaw_factor_function(drive, ground)(motors[drive.left], motors[drive.right])
    vector = float(yaw_factor(drive, ground, u, w))
    assert scalar == pytest.approx(vector, rel=1e-12, abs=1e-15)
    assert abs(vector) < 1.0
    assert vector * w >= 0.0  # the moment always resists the turn


def test_shear_factor_is_smooth_through_its_series_switch():
    a = np.array([0.0, 1e-4, 0.999e-3, 1.001e-3, 0.1, 5.0, 200.0])
    exact = np.array([0.5, *[(x - 1 + math.exp(-x)) / x**2 for x in a[1:]]])
    exact[1] = 0.5 - 1e-4 / 6  # series; the closed form cancels there
    assert shear_factor(a) == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, "stiff"])
def test_bad_slip_stiffness_is_one_line(bad):
    with pytest.raises(ParameterError, match=r"^slip_stiffness = .* is not accepted; accepted"):
        PlantOptions(slip_stiffness=bad)


@pytest.mark.parametrize("model", ["none", "kozlowski", "slip", "combined-slip"])
def test_compiled_ground_power_equals_the_numpy_expressions(paper, table, model):
    """assembly.ground_power against rolling + moment·yaw_factor·ω in NumPy, per step."""
    from mmqp.plant.assembly import GROUND_MODEL_CODES, ground_power
    from mmqp.plant.drive import YAW
    from mmqp.plant.ground import _SERIES_BELOW, _combined_constants, yaw_smoothing

    drive = drive_for(paper, table, ground=model)
    ground = ground_forces(drive, uneven_loads(drive))
    rng = np.random.default_rng(3)
    n = drive.A.shape[0]
    # speeds from rest (the series branch of φ(a)/a) to fast turns, one step a row
    v = np.vstack([np.zeros(n), rng.normal(scale=1e-4, size=(3, n)), rng.normal(size=(60, n))])
    omega = v @ drive.A.T
    fs = 0.05
    rolling = (np.tanh(omega / fs) * omega) @ ground.rolling
    yaw_rate = omega @ drive.A_inv[YAW]
    factor = yaw_factor(drive, ground, omega @ drive.A_inv[0], yaw_rate)
    expected = rolling + ground.moment * factor * yaw_rate
    kr, half, eps2, _, _ = _combined_constants(drive)
    constants = (yaw_smoothing(drive), kr, half, eps2, ground.left_share, _SERIES_BELOW)
    out = np.full(len(omega), np.nan)
    ground_power(
        omega, ground.rolling, float(ground.moment), drive.A_inv[0], drive.A_inv[YAW], fs,
        GROUND_MODEL_CODES[model], constants, out,
    )  # fmt: skip
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12)
    assert model == "none" or np.abs(expected).max() > 1.0  # a test that can fail
