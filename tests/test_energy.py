"""Energy meter: the breakdown adds up, the meter creates no energy, units, errors."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import mmqp.energy.meter as energy_module
import mmqp.energy.summary as energy_summary
import mmqp.energy.terms as energy_terms
from mmqp.actuators import ActuatorTable, load_actuator_table
from mmqp.energy.meter import (
    ACTUATOR_TERMS,
    DEFAULT_SMOOTHING_SPEED,
    ENERGY_TERMS,
    PAPER_BUS_VOLTAGE,
    EnergyMeter,
    EnergyModel,
    charge_to_energy,
    energy_to_charge,
)
from mmqp.errors import ParameterError

#: Relative tolerance of the bookkeeping identities (the brief's figure).
BOOKKEEPING_RTOL = 1e-9
#: Relative tolerance of identities that hold to floating-point rounding.
ROUNDING_RTOL = 1e-12
#: The plant's internal step and the number of steps per control tick.
PLANT_STEP = 1e-3
STEPS_PER_TICK = 50


@pytest.fixture(scope="module")
def table() -> ActuatorTable:
    return load_actuator_table()


def random_trace(rng, k, n, torque=10.0, speed=2.0, accel=5.0):
    """(k, n) torques, speeds and accelerations of both signs (motoring and braking)."""
    tau = torque * rng.standard_normal((k, n))
    omega = speed * rng.standard_normal((k, n))
    alpha = accel * rng.standard_normal((k, n))
    return tau, omega, alpha


def meter_ticks(model, rng, ticks=6, uneven=False, **scales):
    """Meter ``ticks`` random ticks; return the meter and the evaluations."""
    meter = EnergyMeter(model)
    evaluations = []
    n = len(model.names)
    for _ in range(ticks):
        trace = random_trace(rng, STEPS_PER_TICK, n, **scales)
        dt = PLANT_STEP * rng.uniform(0.5, 1.5, STEPS_PER_TICK) if uneven else PLANT_STEP
        evaluations.append((meter.add(*trace, dt), dt))
    return meter, evaluations


def ideal_table(table):
    """R = b = τ_c = J_a = standby = electronics = 0, η_d = 1, k_e = k_t."""
    specs = []
    for spec in table.actuators:
        ideal = dataclasses.replace(
            spec,
            k_e=spec.k_t,
            viscous_friction=0.0,
            coulomb_friction=0.0,
            rotor_inertia=0.0,
            standby_current=0.0,
        )
        # ActuatorSpec rejects R = 0 (a winding has resistance); force it for this test.
        object.__setattr__(ideal, "resistance", 0.0)
        specs.append(ideal)
    return dataclasses.replace(
        table, actuators=tuple(specs), drive_efficiency=1.0, electronics_power=0.0
    )


def reference_sample(table, lam, eps, tau, omega, alpha):
    """The model's equations for one sample, written out scalar by scalar."""
    v_bus = table.bus_voltage
    eta = table.drive_efficiency
    out = []
    for j, spec in enumerate(table.actuators):
        tau_m = (
            tau[j]
            + spec.rotor_inertia * alpha[j]
            + spec.viscous_friction * omega[j]
            + spec.coulomb_friction * math.tanh(omega[j] / eps)
        )
        i = tau_m / spec.k_t
        u = spec.resistance * i + spec.k_e * omega[j]
        p = u * i
        p_s = v_bus * spec.standby_current + (p / eta if p >= 0 else lam * eta * p)
        out.append((i, u, p, p_s))
    return np.array(out)


# --- the model's equations -------------------------------------------------------------


@pytest.mark.parametrize("lam", [0.0, 0.5, 1.0])
def test_evaluate_matches_scalar_equations(table, lam):
    rng = np.random.default_rng(11)
    model = EnergyModel(table, regeneration=lam)
    tau, omega, alpha = random_trace(rng, 20, len(table.actuators))
    ev = model.evaluate(tau, omega, alpha)
    for k in range(tau.shape[0]):
        ref = reference_sample(table, lam, DEFAULT_SMOOTHING_SPEED, tau[k], omega[k], alpha[k])
        np.testing.assert_allclose(ev.current[k], ref[:, 0], rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(ev.voltage[k], ref[:, 1], rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(ev.motor_power[k], ref[:, 2], rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(ev.servo_power[k], ref[:, 3], rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(
            ev.bus_power[k], ref[:, 3].sum() + table.electronics_power, rtol=ROUNDING_RTOL
        )
    assert ev.names == table.names == model.names
    assert ev.terms.shape == (len(ACTUATOR_TERMS), *tau.shape)


def test_motor_power_splits_into_its_terms(table):
    rng = np.random.default_rng(12)
    ev = EnergyModel(table).evaluate(*random_trace(rng, 40, len(table.actuators)))
    motor_terms = ("copper", "mechanical", "viscous_friction", "coulomb_friction")
    motor_terms += ("rotor_kinetic", "gearbox")
    split = sum(ev.term(name) for name in motor_terms)
    scale = sum(np.abs(ev.term(name)) for name in motor_terms)
    assert np.all(np.abs(split - ev.motor_power) <= ROUNDING_RTOL * scale)
    assert np.all(ev.term("drive_loss") >= 0.0)


@pytest.mark.parametrize("lam", [0.0, 0.3, 1.0])
def test_braking_is_its_own_term(table, lam):
    """Braking, not recovered: (1 − λ)|p| of the negative motor power; the drive loss keeps
    (1/η_d − 1) p when motoring and λ (1 − η_d)|p| when regenerating; both add to d(p) − p."""
    rng = np.random.default_rng(13)
    ev = EnergyModel(table, regeneration=lam).evaluate(*random_trace(rng, 60, len(table.actuators)))
    p, eta = ev.motor_power, table.drive_efficiency
    braking_power = np.maximum(-p, 0.0)
    assert (braking_power > 0).any() and (p > 0).any()
    scale = np.abs(p) + 1.0
    braking, drive = ev.term("braking"), ev.term("drive_loss")
    assert np.all(np.abs(braking - (1.0 - lam) * braking_power) <= ROUNDING_RTOL * scale)
    expected_drive = (1.0 / eta - 1.0) * np.maximum(p, 0.0) + lam * (1.0 - eta) * braking_power
    assert np.all(np.abs(drive - expected_drive) <= ROUNDING_RTOL * scale)
    assert np.all(braking >= 0.0) and np.all(drive >= 0.0)
    assert np.all(braking[p >= 0.0] == 0.0)
    d_of_p = np.where(p >= 0.0, p / eta, lam * eta * p)
    assert np.all(np.abs(braking + drive - (d_of_p - p)) <= ROUNDING_RTOL * scale)
    if lam == 0.0:
        assert np.all(drive[p < 0.0] == 0.0)  # nothing regenerated: all of |p| is braking


def test_braking_on_a_metered_run_adds_up_to_1e9(table):
    """Integrated over ticks, with braking samples, the terms add up to the energy (1e-9)."""
    meter, _ = meter_ticks(EnergyModel(table), np.random.default_rng(14))
    summary = meter.summary(distance=1.0)
    assert summary.by_term["braking"] > 0.0
    total = sum(summary.by_term.values())
    assert abs(total - summary.energy) <= 1e-9 * abs(summary.energy)


def test_coulomb_friction_is_smoothed_through_zero_speed(table):
    model = EnergyModel(table, smoothing_speed=0.02)
    n = len(table.actuators)
    omega = np.array([[0.0] * n, [1.0] * n, [-1.0] * n])
    ev = model.evaluate(np.zeros_like(omega), omega, np.zeros_like(omega))
    tau_c = np.array([spec.coulomb_friction for spec in table.actuators])
    np.testing.assert_array_equal(ev.term("coulomb_friction")[0], 0.0)
    # 1 rad/s is 50 smoothing speeds: tanh(50) = 1 to double precision.
    np.testing.assert_allclose(ev.term("coulomb_friction")[1], tau_c, rtol=ROUNDING_RTOL)
    np.testing.assert_allclose(ev.term("coulomb_friction")[2], tau_c, rtol=ROUNDING_RTOL)


def test_rotor_inertia_can_be_left_to_the_load_torque(table):
    rng = np.random.default_rng(13)
    tau, omega, alpha = random_trace(rng, 10, len(table.actuators))
    without = EnergyModel(table, include_rotor_inertia=False).evaluate(tau, omega, alpha)
    np.testing.assert_array_equal(without.term("rotor_kinetic"), 0.0)
    static = EnergyModel(table).evaluate(tau, omega, np.zeros_like(alpha))
    np.testing.assert_allclose(without.current, static.current, rtol=ROUNDING_RTOL)


def test_voltage_saturation_is_flagged_not_clipped(table):
    model = EnergyModel(table)
    n = len(table.actuators)
    fast = np.full((1, n), 5.0)  # k_e ω ≈ 33 V > 29 V for every servo of the table
    slow = np.full((1, n), 1.0)
    omega = np.vstack([slow, fast])
    ev = model.evaluate(np.zeros_like(omega), omega, np.zeros_like(omega))
    assert not ev.saturated[0].any()
    assert ev.saturated[1].all()
    assert np.all(np.abs(ev.voltage[1]) > table.bus_voltage)  # metered as it is
    meter = EnergyMeter(model)
    meter.add(np.zeros_like(omega), omega, np.zeros_like(omega), PLANT_STEP)
    summary = meter.summary(distance=0.0)
    assert summary.saturated_time == dict.fromkeys(table.names, PLANT_STEP)
    assert meter.log().saturated.tolist() == [[True] * n]


# --- bookkeeping -------------------------------------------------------------------------


def assert_books_balance(meter, summary):
    """Per actuator and in total, the integrated terms add up to the integrated power."""
    for name in meter.names:
        entry = summary.breakdown[name]
        assert set(entry) == set(ACTUATOR_TERMS)
        total = sum(entry.values())
        scale = sum(abs(e) for e in entry.values())
        assert abs(total - summary.by_actuator[name]) <= BOOKKEEPING_RTOL * scale, name
    assert set(summary.by_term) == set(ENERGY_TERMS)
    scale = sum(abs(e) for e in summary.by_term.values())
    assert abs(sum(summary.by_term.values()) - summary.energy) <= BOOKKEEPING_RTOL * scale
    servo = sum(summary.by_actuator.values()) + summary.by_term["electronics"]
    assert abs(servo - summary.energy) <= BOOKKEEPING_RTOL * scale
    for term in ACTUATOR_TERMS:
        across = sum(summary.breakdown[name][term] for name in meter.names)
        assert across == pytest.approx(summary.by_term[term], rel=ROUNDING_RTOL, abs=1e-12)


@pytest.mark.parametrize("uneven", [False, True], ids=["even-dt", "uneven-dt"])
@pytest.mark.parametrize("lam", [0.0, 0.5, 1.0])
def test_breakdown_adds_up(table, lam, uneven):
    rng = np.random.default_rng(21)
    meter, evaluations = meter_ticks(EnergyModel(table, regeneration=lam), rng, uneven=uneven)
    assert any((ev.motor_power < 0).any() for ev, _ in evaluations), "no braking sample"
    summary = meter.summary(distance=1.0)
    assert_books_balance(meter, summary)
    # Sample by sample, too.
    for ev, _ in evaluations:
        scale = np.abs(ev.terms).sum(axis=0)
        assert np.all(np.abs(ev.terms.sum(axis=0) - ev.servo_power) <= ROUNDING_RTOL * scale)
    # The rectangle rule, recomputed here.
    expected = sum(float(np.sum(ev.bus_power * dt)) for ev, dt in evaluations)
    assert summary.energy == pytest.approx(expected, rel=ROUNDING_RTOL)
    expected_t = sum(float(np.sum(np.broadcast_to(dt, (STEPS_PER_TICK,)))) for _, dt in evaluations)
    assert summary.duration == pytest.approx(expected_t, rel=ROUNDING_RTOL)


@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 60),
    lam=st.floats(0.0, 1.0),
    torque=st.floats(0.0, 60.0),
    speed=st.floats(0.0, 6.0),
    accel=st.floats(0.0, 40.0),
)
def test_regen_bound_never_above_energy(table, seed, k, lam, torque, speed, accel):
    rng = np.random.default_rng(seed)
    meter = EnergyMeter(EnergyModel(table, regeneration=lam))
    for _ in range(2):
        trace = random_trace(rng, k, len(table.actuators), torque, speed, accel)
        ev = meter.add(*trace, rng.uniform(1e-4, 1e-2, k))
        assert np.all(ev.bus_power_regen <= ev.bus_power)
    summary = meter.summary(distance=1.0)
    assert summary.energy_regen_bound <= summary.energy
    assert_books_balance(meter, summary)


def test_regen_bound_is_the_energy_when_regenerating_ideally(table):
    rng = np.random.default_rng(22)
    meter, _ = meter_ticks(EnergyModel(table, regeneration=1.0), rng)
    summary = meter.summary(distance=1.0)
    assert summary.energy_regen_bound == pytest.approx(summary.energy, rel=ROUNDING_RTOL)
    none, _ = meter_ticks(EnergyModel(table), np.random.default_rng(22))
    assert none.energy_regen_bound == pytest.approx(summary.energy, rel=ROUNDING_RTOL)
    assert none.energy > summary.energy


def test_meter_creates_no_energy(table):
    ideal = ideal_table(table)
    model = EnergyModel(ideal, regeneration=1.0)
    rng = np.random.default_rng(23)
    meter = EnergyMeter(model)
    work = 0.0
    for _ in range(5):
        tau, omega, alpha = random_trace(rng, STEPS_PER_TICK, len(ideal.actuators))
        dt = PLANT_STEP * rng.uniform(0.5, 1.5, STEPS_PER_TICK)
        meter.add(tau, omega, alpha, dt)
        work += float(dt @ (tau * omega).sum(axis=1))
    summary = meter.summary(distance=1.0)
    assert summary.energy == pytest.approx(work, rel=ROUNDING_RTOL)
    assert summary.energy_regen_bound == pytest.approx(work, rel=ROUNDING_RTOL)
    assert summary.by_term["mechanical"] == pytest.approx(work, rel=ROUNDING_RTOL)
    for term in ENERGY_TERMS:
        if term != "mechanical":
            assert summary.by_term[term] == 0.0, term


def test_holding_still_costs_standby_and_copper(table):
    rng = np.random.default_rng(24)
    n = len(table.actuators)
    tau = rng.uniform(-20.0, 20.0, (3, n))
    still = np.zeros_like(tau)
    k_t = np.array([spec.k_t for spec in table.actuators])
    R = np.array([spec.resistance for spec in table.actuators])
    standby = table.bus_voltage * np.array([spec.standby_current for spec in table.actuators])
    for eta in (table.drive_efficiency, 1.0):
        model = EnergyModel(dataclasses.replace(table, drive_efficiency=eta))
        ev = model.evaluate(tau, still, still)
        i = tau / k_t
        np.testing.assert_allclose(ev.current, i, rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(ev.motor_power, R * i**2, rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(ev.servo_power, standby + R * i**2 / eta, rtol=ROUNDING_RTOL)
        np.testing.assert_allclose(
            ev.bus_power,
            (standby + R * i**2 / eta).sum(axis=1) + table.electronics_power,
            rtol=ROUNDING_RTOL,
        )
        for term in ("mechanical", "viscous_friction", "coulomb_friction", "rotor_kinetic"):
            np.testing.assert_array_equal(ev.term(term), 0.0)


# --- units ---------------------------------------------------------------------------------


def test_units_charge_current_power_per_metre(table):
    model = EnergyModel(dataclasses.replace(table, drive_efficiency=1.0))
    rng = np.random.default_rng(25)
    n = len(table.actuators)
    meter = EnergyMeter(model)
    v_bus = table.bus_voltage
    charge = 0.0
    peak = -math.inf
    for _ in range(4):
        # Torque, speed and acceleration of one sign: τ_m ω ≥ 0, so p ≥ 0.
        tau = rng.uniform(0.0, 20.0, (STEPS_PER_TICK, n))
        omega = rng.uniform(0.0, 3.0, (STEPS_PER_TICK, n))
        alpha = rng.uniform(0.0, 5.0, (STEPS_PER_TICK, n))
        ev = meter.add(tau, omega, alpha, PLANT_STEP)
        assert np.all(ev.motor_power >= 0.0)
        # Q = ∫ (Σ standby current + Σ p/V_bus + electronics/V_bus) dt, written as currents.
        currents = [spec.standby_current for spec in table.actuators]
        bus_current = np.sum(currents) + ev.motor_power.sum(axis=1) / v_bus
        bus_current += table.electronics_power / v_bus
        charge += float(bus_current.sum()) * PLANT_STEP
        peak = max(peak, float(ev.bus_power.max()))
    distance = 2.5
    s = meter.summary(distance)
    assert s.charge * v_bus == pytest.approx(s.energy, rel=ROUNDING_RTOL)
    assert s.charge == pytest.approx(charge, rel=ROUNDING_RTOL)
    assert s.duration == pytest.approx(4 * STEPS_PER_TICK * PLANT_STEP, rel=ROUNDING_RTOL)
    assert s.mean_current == pytest.approx(s.charge / s.duration, rel=ROUNDING_RTOL)
    assert s.mean_power == pytest.approx(s.energy / s.duration, rel=ROUNDING_RTOL)
    assert s.energy_per_metre == pytest.approx(s.energy / distance, rel=ROUNDING_RTOL)
    assert s.metres_per_joule == pytest.approx(distance / s.energy, rel=ROUNDING_RTOL)
    assert s.peak_power == peak
    assert s.energy_regen_bound == s.energy  # nothing brakes
    assert s.bus_voltage == v_bus
    assert s.regeneration == 0.0
    assert meter.summary(0.0).energy_per_metre is None


def test_log_records_every_tick(table):
    rng = np.random.default_rng(26)
    meter, evaluations = meter_ticks(EnergyModel(table), rng, ticks=4)
    log = meter.log()
    ticks = len(evaluations)
    n = len(table.actuators)
    assert log.time.shape == log.duration.shape == log.energy.shape == (ticks,)
    assert log.motor_current.shape == log.bus_current.shape == log.saturated.shape == (ticks, n)
    span = STEPS_PER_TICK * PLANT_STEP
    np.testing.assert_allclose(log.duration, span, rtol=ROUNDING_RTOL)
    np.testing.assert_allclose(log.time, span * np.arange(1, ticks + 1), rtol=ROUNDING_RTOL)
    np.testing.assert_allclose(np.cumsum(log.bus_power * log.duration), log.energy)
    assert log.energy[-1] == meter.energy
    np.testing.assert_allclose(log.charge, log.energy / table.bus_voltage, rtol=ROUNDING_RTOL)
    for row, (ev, _) in enumerate(evaluations):
        np.testing.assert_allclose(log.motor_current[row], ev.current.mean(axis=0))
        np.testing.assert_allclose(
            log.bus_current[row], ev.servo_power.mean(axis=0) / table.bus_voltage
        )
    json.dumps(log.to_dict())
    assert EnergyMeter(EnergyModel(table)).log().energy.shape == (0,)


def test_summary_is_json_ready(table):
    rng = np.random.default_rng(27)
    meter, _ = meter_ticks(EnergyModel(table, regeneration=0.5), rng, ticks=2)
    summary = meter.summary(distance=0.4)
    data = json.loads(json.dumps(summary.to_dict()))
    assert data["energy"] == summary.energy
    assert data["by_actuator"] == summary.by_actuator
    assert data["breakdown"]["left"]["copper"] == summary.breakdown["left"]["copper"]
    assert set(data) == {f.name for f in dataclasses.fields(summary)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        summary.energy = 0.0  # type: ignore[misc]


def test_reset_forgets_everything(table):
    rng = np.random.default_rng(28)
    meter, _ = meter_ticks(EnergyModel(table), rng, ticks=2)
    meter.reset()
    assert meter.energy == meter.duration == meter.charge == 0.0
    assert meter.log().time.shape == (0,)


def test_charge_to_energy_reproduces_errata():
    # Table 1: 2.613 A × 190 s ≈ 496 A·s, printed 493.273 "J", that is A·s.
    assert math.isclose(2.613 * 190, 496.0, abs_tol=1.0)
    energy = charge_to_energy(493.273)
    assert energy == pytest.approx(493.273 * 29.0, rel=ROUNDING_RTOL)
    assert round(energy / 1e3, 1) == 14.3  # kJ
    assert PAPER_BUS_VOLTAGE == 29.0
    assert energy_to_charge(energy) == pytest.approx(493.273, rel=ROUNDING_RTOL)
    assert charge_to_energy(2.0, bus_voltage=12.0) == 24.0


# --- errors ----------------------------------------------------------------------------------


def raises(message):
    return pytest.raises(ParameterError, match=re.escape(message))


@pytest.mark.parametrize("lam", [-0.1, 1.5])
def test_regeneration_out_of_range(table, lam):
    with raises(f"regeneration = {lam!r} is not accepted; accepted: a number in [0, 1]"):
        EnergyModel(table, regeneration=lam)


def test_regeneration_not_finite(table):
    with raises("regeneration = nan is not accepted; accepted: a number in [0, 1]"):
        EnergyModel(table, regeneration=math.nan)


def test_regeneration_not_a_number(table):
    with raises("regeneration = True is not accepted; accepted: a number in [0, 1]"):
        EnergyModel(table, regeneration=True)


@pytest.mark.parametrize("eps", [0.0, -0.01])
def test_smoothing_speed_not_positive(table, eps):
    with raises(f"smoothing_speed = {eps!r} is not accepted; accepted: a number > 0 [rad/s]"):
        EnergyModel(table, smoothing_speed=eps)


def test_smoothing_speed_not_finite(table):
    with raises("smoothing_speed = inf is not accepted; accepted: a number > 0 [rad/s]"):
        EnergyModel(table, smoothing_speed=math.inf)


def test_table_of_the_wrong_type():
    with raises("table = 'urdf/actuators.toml' is not accepted; accepted: an ActuatorTable"):
        EnergyModel("urdf/actuators.toml")  # type: ignore[arg-type]


def test_include_rotor_inertia_not_a_bool(table):
    with raises("include_rotor_inertia = 1 is not accepted; accepted: true or false"):
        EnergyModel(table, include_rotor_inertia=1)  # type: ignore[arg-type]


def test_wrong_number_of_actuators(table):
    model = EnergyModel(table)
    good = np.zeros((50, 8))
    with raises(
        "tau.shape = (50, 7) is not accepted; accepted: (k, 8), k samples of the 8 actuators left"
    ):
        model.evaluate(np.zeros((50, 7)), good, good)


def test_one_dimensional_samples(table):
    model = EnergyModel(table)
    good = np.zeros((1, 8))
    with raises("omega.shape = (8,) is not accepted; accepted: (k, 8)"):
        model.evaluate(good, np.zeros(8), good)


def test_shapes_that_differ(table):
    model = EnergyModel(table)
    with raises(
        "(tau, omega, alpha) shapes = ((50, 8), (50, 8), (49, 8)) is not accepted; "
        "accepted: one shape (k, 8)"
    ):
        model.evaluate(np.zeros((50, 8)), np.zeros((50, 8)), np.zeros((49, 8)))


def test_samples_that_are_not_numbers(table):
    model = EnergyModel(table)
    good = np.zeros((1, 8))
    with pytest.raises(
        ParameterError,
        match=r"alpha = \[\['fast', .*\]\] is not accepted; accepted: a \(k, 8\) array",
    ):
        model.evaluate(good, good, [["fast"] * 8])


@pytest.mark.parametrize("name", ["tau", "omega", "alpha"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_samples(table, name, bad):
    model = EnergyModel(table)
    arrays = {key: np.ones((5, 8)) for key in ("tau", "omega", "alpha")}
    arrays[name][3, 2] = bad
    with raises(
        f"{name}[3, 2] = {bad!r} is not accepted; accepted: a finite number "
        "(sample 3 of actuator 'joint1')"
    ):
        model.evaluate(**arrays)


def test_overflowing_samples(table):
    model = EnergyModel(table)
    huge = np.full((1, 8), 1e200)
    with raises("the bus power overflowed"):
        model.evaluate(huge, huge, huge)


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf])
def test_dt_not_positive(table, dt):
    meter = EnergyMeter(EnergyModel(table))
    zeros = np.zeros((50, 8))
    with raises(f"dt = {dt!r} is not accepted; accepted: a number > 0 [s], or a (k,) = (50,)"):
        meter.add(zeros, zeros, zeros, dt)
    assert meter.duration == 0.0 and meter.log().time.shape == (0,)


def test_dt_of_the_wrong_shape(table):
    meter = EnergyMeter(EnergyModel(table))
    zeros = np.zeros((50, 8))
    with raises("dt.shape = (49,) is not accepted; accepted: (50,), one interval per sample"):
        meter.add(zeros, zeros, zeros, np.full(49, 1e-3))


def test_dt_array_with_a_zero(table):
    meter = EnergyMeter(EnergyModel(table))
    zeros = np.zeros((3, 8))
    with raises("is not accepted; accepted: a number > 0 [s], or a (k,) = (3,) array"):
        meter.add(zeros, zeros, zeros, [1e-3, 0.0, 1e-3])


@pytest.mark.parametrize("distance", [-1.0, math.nan])
def test_bad_distance(table, distance):
    meter, _ = meter_ticks(EnergyModel(table), np.random.default_rng(0), ticks=1)
    with raises(f"distance = {distance!r} is not accepted; accepted: a number >= 0 [m]"):
        meter.summary(distance)


def test_summary_of_an_empty_meter(table):
    with raises("the meter holds no samples (duration 0 s); call add() before summary()"):
        EnergyMeter(EnergyModel(table)).summary(1.0)


def test_meter_of_the_wrong_type(table):
    with raises("model = ActuatorTable(") as info:
        EnergyMeter(table)  # type: ignore[arg-type]
    assert str(info.value).endswith("is not accepted; accepted: an EnergyModel")


def test_unknown_term(table):
    ev = EnergyModel(table).evaluate(np.zeros((1, 8)), np.zeros((1, 8)), np.zeros((1, 8)))
    with raises("term = 'heat' is not accepted; accepted: one of copper, mechanical"):
        ev.term("heat")


def test_charge_to_energy_bad_voltage():
    with raises("bus_voltage = 0.0 is not accepted; accepted: a number > 0 [V]"):
        charge_to_energy(1.0, bus_voltage=0.0)


def test_charge_to_energy_bad_charge():
    with raises("charge = nan is not accepted; accepted: a finite number [A·s]"):
        charge_to_energy(math.nan)


# --- API -------------------------------------------------------------------------------------


@pytest.mark.parametrize("module", [energy_module, energy_summary, energy_terms])
def test_public_api_is_sorted_and_resolves(module):
    names = module.__all__

    def isort_key(name):
        return (0 if name.isupper() else 1 if name[0].isupper() else 2), name

    assert names == sorted(names, key=isort_key)
    assert all(hasattr(module, name) for name in names)


def test_energy_re_exports_the_summary_and_the_terms():
    """``from mmqp.energy import X`` keeps working for the names that moved."""
    for module in (energy_summary, energy_terms):
        for name in set(module.__all__) & set(energy_module.__all__):
            assert getattr(energy_module, name) is getattr(module, name), name
    moved = {"ACTUATOR_TERMS", "ENERGY_TERMS", "EnergyEvaluation", "PAPER_BUS_VOLTAGE"}
    moved |= {"EnergyLog", "EnergySummary", "charge_to_energy", "energy_to_charge"}
    assert moved <= set(energy_module.__all__)


def test_model_is_frozen_and_comparable(table):
    model = EnergyModel(table, regeneration=0.25)
    assert model == EnergyModel(table, regeneration=0.25)
    assert dataclasses.replace(model, regeneration=1.0).regeneration == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.regeneration = 0.5  # type: ignore[misc]
