"""Weightings: identity, platform (Remark 2) and energy (from the actuator table)."""

import dataclasses
import logging
import math

import numpy as np
import pytest

import mmqp.resolve.weights as weights_module
from mmqp.actuators import load_actuator_table
from mmqp.errors import ActuatorError, ParameterError
from mmqp.resolve.weights import (
    DEFAULT_PLATFORM_WEIGHT,
    PLATFORM_ACTUATORS,
    WEIGHTING_NAMES,
    energy_coefficient,
    robot_actuators,
    weights,
)


def isort_key(name):
    return (0 if name.isupper() else 1 if name[0].isupper() else 2), name


def test_names():
    assert WEIGHTING_NAMES == ("identity", "platform", "energy")
    assert DEFAULT_PLATFORM_WEIGHT == 4.0


def test_identity_is_ones(robot):
    w = weights("identity", robot)
    assert w.shape == (robot.n,) and np.array_equal(w, np.ones(robot.n))


def test_platform(robot):
    w = weights("platform", robot)
    assert np.array_equal(w[:2], [4.0, 4.0]) and np.array_equal(w[2:], np.ones(robot.n - 2))
    assert np.array_equal(weights("platform", robot, platform_weight=2.5)[:2], [2.5, 2.5])


def test_energy_coefficient_by_hand():
    # H54-200-S500-R from urdf/actuators.toml: b = 1.391, R = 0.3785 Ω, k_t = 5.843 N·m/A
    spec = load_actuator_table().by_name("joint1")
    assert energy_coefficient(spec) == pytest.approx(1.391 + 0.3785 * (1.391 / 5.843) ** 2)


def test_energy_weights_of_the_paper_robot_by_hand(paper):
    w = weights("energy", paper)
    # copper + viscous coefficients typed from the table (H54-200, H54-100, H42-20)
    c200 = 1.391 + 0.3785 * (1.391 / 5.843) ** 2
    c100 = 0.9380 + 0.6553 * (0.9380 / 5.790) ** 2
    c20 = 0.4564 + 2.592 * (0.4564 / 5.484) ** 2
    rg = 0.10 * 1.75  # wheel radius × chain ratio
    track = 0.45
    expected = np.array(
        [2 * c200 / rg**2, 2 * c200 * track**2 / (4 * rg**2), c200, c200, c100, c100, c20, c20]
    )
    assert np.allclose(w, expected / c20, rtol=1e-12)
    assert w.min() == 1.0 and w[-1] == 1.0  # normalised: the wrist joints are the cheapest
    assert w[0] > w[1] > w[2] > w[4] > w[6]


def test_energy_form_equals_the_side_motors_dissipation(paper):
    # c_L ω_L² + c_R ω_R² with ω_{L,R} = (u ∓ ω t/2)/(r g) is exactly w_u u² + w_ω ω²
    table = load_actuator_table()
    c_side = energy_coefficient(table.by_name("left"))
    c_min = min(energy_coefficient(s) for s in table.actuators)
    w = weights("energy", paper) * c_min  # undo the normalisation: [W/(m/s)²], [W/(rad/s)²]
    rg = paper.spec.wheel_radius * table.chain_ratio
    half = paper.spec.track / 2
    rng = np.random.default_rng(0)
    for u, omega in rng.normal(size=(20, 2)):
        left, right = (u - omega * half) / rg, (u + omega * half) / rg
        power = c_side * (left**2 + right**2)
        assert w[0] * u**2 + w[1] * omega**2 == pytest.approx(power, rel=1e-12)


def test_unequal_side_motors_drop_the_cross_term_and_warn(paper, caplog):
    table = load_actuator_table()
    right = dataclasses.replace(table.by_name("right"), viscous_friction=2.0)
    specs = tuple(right if s.name == "right" else s for s in table.actuators)
    table = dataclasses.replace(table, actuators=specs)
    with caplog.at_level(logging.WARNING, logger="mmqp.resolve.weights"):
        w = weights("energy", paper, table)
    assert "cross term" in caplog.text
    c_l, c_r = energy_coefficient(table.by_name("left")), energy_coefficient(right)
    c_min = min(energy_coefficient(s) for s in table.actuators)
    rg = paper.spec.wheel_radius * table.chain_ratio
    assert w[0] == pytest.approx((c_l + c_r) / rg**2 / c_min, rel=1e-12)
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="mmqp.resolve.weights"):
        weights("energy", paper)  # identical sides: exactly diagonal, no warning
    assert not caplog.records


def test_energy_for_tiago_names_what_is_missing(tiago):
    with pytest.raises(ActuatorError) as info:
        weights("energy", tiago)
    message = str(info.value)
    assert "robot 'tiago'" in message
    for joint in tiago.arm_joint_names:
        assert joint in message
    assert "'platform'" in message  # the way out


def test_energy_needs_viscous_friction(paper):
    table = load_actuator_table()
    specs = tuple(
        dataclasses.replace(s, viscous_friction=0.0) if s.name == "joint3" else s
        for s in table.actuators
    )
    with pytest.raises(
        ActuatorError,
        match=r"robot 'paper': viscous_friction of joint3 = 0.0 is not accepted; accepted: .* > 0",
    ):
        weights("energy", paper, dataclasses.replace(table, actuators=specs))


def test_robot_actuators_order(paper):
    specs = robot_actuators(paper, load_actuator_table())
    assert [s.joint for s in specs] == ["left", "right", *paper.arm_joint_names]


def test_side_motors_are_found_by_role_not_by_name(paper):
    """Side motors called port/starboard on joints left_track/right_track weigh the same."""
    table = load_actuator_table()
    renamed = {"left": ("port", "left_track"), "right": ("starboard", "right_track")}
    specs = tuple(
        dataclasses.replace(s, name=renamed[s.name][0], joint=renamed[s.name][1])
        if s.name in renamed
        else s
        for s in table.actuators
    )
    other = dataclasses.replace(table, actuators=specs)
    assert [s.name for s in robot_actuators(paper, other)][:2] == ["port", "starboard"]
    assert np.array_equal(weights("energy", paper, other), weights("energy", paper, table))
    assert PLATFORM_ACTUATORS == ("drive-left", "drive-right")
    without_left = dataclasses.replace(other, actuators=specs[1:])
    with pytest.raises(ActuatorError, match=r"drives no motor for drive-left; .* each role"):
        robot_actuators(paper, without_left)


def test_unknown_weighting():
    with pytest.raises(
        ParameterError,
        match=r"weighting = 'power' is not accepted; accepted: one of identity, platform, energy",
    ):
        weights("power", None)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, True, "4"])
def test_bad_platform_weight(paper, value):
    with pytest.raises(
        ParameterError, match=r"platform_weight = .* is not accepted; accepted: a number > 0"
    ):
        weights("platform", paper, platform_weight=value)


def test_module_all_is_sorted_and_resolves():
    assert weights_module.__all__ == sorted(weights_module.__all__, key=isort_key)
    for name in weights_module.__all__:
        assert hasattr(weights_module, name)
