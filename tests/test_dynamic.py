"""Dynamic compensation (eq. 24 corrected): error decay on the model, mismatch on the plant."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from model_plant import ModelPlant

from mmqp.actuators import load_actuator_table
from mmqp.errors import ParameterError
from mmqp.plant import Plant, PlantOptions
from mmqp.plant.compensation import Compensator, InputModel, check_velocity_weights

T0 = 0.05
ARM_OUT = np.array([0.0, 0.6, -0.9, 0.0, 0.7, 0.0])
W_V = np.array([0.3, 0.4, 0.5, 0.55, 0.6, 0.65, 0.7, 0.8])


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def smooth_command(t):
    """(n,) a smooth v_c(t) moving every coordinate [m/s, rad/s]."""
    amplitude = np.array([0.3, 0.4, 0.4, 0.3, -0.3, 0.4, 0.4, 0.5])
    rate = np.array([0.6, 0.5, 0.8, 0.7, 0.9, 1.1, 1.0, 1.2])
    return amplitude * np.sin(rate * t)


@pytest.mark.parametrize("integral_holds_loads", [False, True])
def test_error_decays_as_w_to_the_k_on_the_exact_model(paper, table, integral_holds_loads):
    """With the plant = the compensator's model, ṽ(k) = W_v ṽ(k−1) (eq. 25)."""
    model = InputModel(paper, table, integral_holds_loads=integral_holds_loads)
    plant = ModelPlant(paper, model)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT), np.zeros(paper.n))
    comp = Compensator(model, W_V, T0)
    errors = []
    for k in range(80):
        v_c = smooth_command(k * T0) + 0.2
        v_ref = comp(plant.q, plant.v, v_c)
        errors.append(v_c - plant.step(v_ref, T0).v)
    errors = np.array(errors)
    initial = smooth_command(0.0) + 0.2  # ṽ before the first tick (robot at rest)
    assert errors[0] == pytest.approx(W_V * initial, rel=1e-9, abs=1e-12)
    for k in range(1, len(errors)):
        assert errors[k] == pytest.approx(W_V * errors[k - 1], rel=1e-6, abs=1e-12), k
    assert errors[-1] == pytest.approx(W_V**80 * initial, rel=1e-5, abs=1e-13)
    assert np.abs(errors[-1]).max() < 1e-6


def tracking_rms(robot, table, options, enabled, *, integral_holds_loads=True, seconds=10.0):
    """RMS and max of ṽ = v_c − v over a smooth run on a plant 20 % heavier than the model."""
    plant = Plant(robot, table, dataclasses.replace(options, mass_scale=1.2))
    plant.reset(robot.configuration(0.0, 0.0, 0.0, ARM_OUT))
    model = InputModel(robot, table, options, integral_holds_loads=integral_holds_loads)
    comp = Compensator(model, 0.5, T0, enabled=enabled)
    errors = []
    for k in range(round(seconds / T0)):
        v_c = smooth_command(k * T0)
        errors.append(v_c - plant.step(comp(plant.q, plant.v, v_c), T0).v)
    errors = np.array(errors)
    return float(np.sqrt(np.mean(errors**2))), float(np.abs(errors).max())


def slow_loops(table, time_constant=2 * T0):
    """Loops slower than the control period (K_P = J_a/τ_v, τ_v = 2·T0), no motor friction.

    This is the situation eq. (24) is designed for. The motors' Coulomb friction is
    left out: a loop this soft (K_P = 8.4 N·m·s/rad on the H54-200, 0.37 on the H42-20)
    would need τ_c/K_P of 0.6 to 4 rad/s of speed error to break it away.
    """
    J = np.array([spec.rotor_inertia for spec in table.actuators])
    kp = J / time_constant
    return PlantOptions(kp=tuple(kp), ki=tuple(kp / (4 * time_constant)), motor_friction=False)


def test_compensation_lowers_the_error_of_slow_loops_despite_a_mass_mismatch(paper, table):
    options = slow_loops(table)
    without, worst_without = tracking_rms(paper, table, options, enabled=False)
    with_, worst_with = tracking_rms(paper, table, options, enabled=True)
    assert worst_with < 0.5 and worst_without < 0.5  # bounded: below the command's size
    assert with_ < 0.85 * without, (with_, without)  # measured: 0.062 vs 0.085


def test_compensation_of_stiff_default_loops_is_bounded(paper, table):
    """The default loops (8 ms) are faster than T0 = 50 ms: eq. (24)'s Euler step then
    asks for too little (M/T0 ≈ 0.16), and the error grows rather than falls. Measured:
    RMS 0.0064 without, 0.16 with compensation; both bounded. Feeding g forward to PI
    servos (``integral_holds_loads=False``) is far worse (RMS ≈ 2): the integrators fight it.
    """
    options = PlantOptions()
    without, worst_without = tracking_rms(paper, table, options, enabled=False)
    with_, worst_with = tracking_rms(paper, table, options, enabled=True)
    assert worst_without < 0.1 and worst_with < 0.6
    assert without < 0.02
    assert with_ > without


def test_disabled_compensator_passes_the_command_through(paper, table):
    calls = []

    def model(q, v):
        calls.append(1)
        return np.eye(paper.n), v, np.zeros(paper.n)

    comp = Compensator(model, 0.5, T0, enabled=False)
    v_c = np.arange(paper.n) * 0.1
    out = comp(paper.configuration(0, 0, 0, ARM_OUT), np.zeros(paper.n), v_c)
    assert np.array_equal(out, v_c) and out is not v_c
    assert not calls


def test_compensator_law_and_first_tick(paper):
    M = np.diag(np.arange(1.0, paper.n + 1))
    Cv, g = np.full(paper.n, 0.01), np.full(paper.n, 0.02)
    comp = Compensator(lambda q, v: (M, Cv, g), W_V, T0)
    q = paper.configuration(0, 0, 0, ARM_OUT)
    v = np.full(paper.n, 0.1)
    v_c1, v_c2 = np.full(paper.n, 0.3), np.full(paper.n, 0.35)
    # first tick: ṽ(k−1) = v_c(k) − v
    expected = M @ (v_c1 - W_V * (v_c1 - v) - v) / T0 + Cv + g
    assert comp(q, v, v_c1) == pytest.approx(expected, rel=1e-12)
    v2 = np.full(paper.n, 0.2)
    expected = M @ (v_c2 - W_V * (v_c1 - v2) - v2) / T0 + Cv + g
    assert comp(q, v2, v_c2) == pytest.approx(expected, rel=1e-12)
    comp.reset()
    expected = M @ (v_c2 - W_V * (v_c2 - v2) - v2) / T0 + Cv + g
    assert comp(q, v2, v_c2) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("W_v", "message"),
    [
        (0.0, r"W_v\[0\] = 0.0 is not accepted; accepted: a number in \(0, 1\)"),
        (1.0, r"W_v\[0\] = 1.0 is not accepted; accepted: a number in \(0, 1\)"),
        ([0.5, 0.5, -0.1], r"W_v\[2\] = -0.1 is not accepted; accepted: a number in \(0, 1\)"),
        ([0.5, 1.5], r"W_v\[1\] = 1.5 is not accepted; accepted: a number in \(0, 1\)"),
        ([0.5, float("nan")], r"W_v\[1\] = nan is not accepted; accepted: a number in \(0, 1\)"),
        ([0.5, "a"], r"W_v\[1\] = 'a' is not accepted; accepted: a number in \(0, 1\)"),
        ([True], r"W_v\[0\] = True is not accepted; accepted: a number in \(0, 1\)"),
        ([], r"W_v = \[\] is not accepted; accepted: one number in \(0, 1\)"),
    ],
)
def test_weights_outside_the_unit_interval_are_rejected(W_v, message):
    with pytest.raises(ParameterError, match=message):
        check_velocity_weights(W_v)
    with pytest.raises(ParameterError, match=message):
        Compensator(lambda q, v: None, W_v, T0)


@pytest.mark.parametrize("T0_bad", [0.0, -0.05, float("inf"), "0.05"])
def test_bad_period(T0_bad):
    with pytest.raises(ParameterError, match=r"T0 = .* is not accepted; accepted: a number > 0"):
        Compensator(lambda q, v: None, 0.5, T0_bad)


def test_shape_mismatch(paper):
    comp = Compensator(lambda q, v: None, W_V, T0)
    with pytest.raises(
        ParameterError,
        match=r"v.shape = \(3,\) is not accepted; accepted: \(8,\), the shape of W_v",
    ):
        comp(None, np.zeros(3), np.zeros(paper.n))
    with pytest.raises(ParameterError, match=r"v_c.shape = \(2,\) is not accepted"):
        comp(None, np.zeros(paper.n), np.zeros(2))


def test_enabled_must_be_a_bool():
    with pytest.raises(
        ParameterError, match=r"enabled = 1 is not accepted; accepted: true or false"
    ):
        Compensator(lambda q, v: None, 0.5, T0, enabled=1)
