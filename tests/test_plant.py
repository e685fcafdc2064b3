"""The simulated robot: holding, energy conservation, ground forces, loops, bad parameters."""

from __future__ import annotations

import copy
import dataclasses
import importlib
import importlib.resources
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from model_plant import ModelPlant

from mmqp.actuators import load_actuator_table
from mmqp.errors import ParameterError, SimulationError
from mmqp.plant import (
    FRICTION_SPEED,
    GROUND_MODELS,
    Plant,
    PlantOptions,
    default_track_factor,
    motor_map,
)
from mmqp.plant.compensation import InputModel, velocity_input_model

T0 = 0.05
DT = 1e-3
#: An arm pose reaching forward: every pitch joint carries gravity.
ARM_OUT = np.array([0.3, 0.6, -0.9, 0.2, 0.7, 0.1])


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def column(table, attr):
    return np.array([getattr(spec, attr) for spec in table.actuators])


def arm_rows(plant, robot):
    """Row of each arm joint's motor in the table order."""
    return [plant.actuator_names.index(plant.table.by_joint(j).name) for j in robot.arm_joint_names]


def mechanical_energy(robot, plant, q, v):
    """Kinetic + potential energy [J], from Pinocchio on the full velocity S v.

    Pinocchio's kinetic energy counts the armature at the geometric wheel rates of S;
    the rotors really turn at A v (χ ≠ 1 when turning), so the armature term is
    replaced by ½ Σ J_a ω².
    """
    model, data = robot.model, robot.model.createData()
    vf = robot.S @ v
    kinetic = pin.computeKineticEnergy(model, data, q, vf)
    kinetic -= 0.5 * float(np.sum(np.asarray(model.armature) * vf**2))
    kinetic += 0.5 * float(np.sum(column(plant.table, "rotor_inertia") * (plant.A @ v) ** 2))
    return kinetic, pin.computePotentialEnergy(model, data, q)


PLANT_MODULES = (
    "mmqp.plant",
    "mmqp.plant.options",
    "mmqp.plant.drive",
    "mmqp.plant.ground",
    "mmqp.plant.stepping",
    "mmqp.plant.plant",
    "mmqp.plant.compensation",
)


def test_public_names_resolve_and_are_sorted():
    for name in PLANT_MODULES:
        module = importlib.import_module(name)

        def key(n):
            return (0 if n.isupper() else 1 if n[0].isupper() else 2, n)

        assert module.__all__ == sorted(module.__all__, key=key), name
        for attr in module.__all__:
            assert hasattr(module, attr), f"{name}.{attr}"


@pytest.mark.parametrize(
    "statement",
    [
        "import mmqp.plant.options",
        "from mmqp.plant.options import GROUND_MODELS",
        "from mmqp.plant import GROUND_MODELS, PlantOptions",
    ],
)
def test_options_load_without_pinocchio(statement):
    """The options (GROUND_MODELS, which the scenario layer reads) do not import the dynamics."""
    probe = "print('pinocchio' in sys.modules, 'mmqp.plant.plant' in sys.modules)"
    code = f"import sys; {statement}; {probe}"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_lazy_names_are_the_submodules_and_unknown_names_raise():
    plant_package = importlib.import_module("mmqp.plant")
    from mmqp.plant import options
    from mmqp.plant import plant as plant_module

    assert plant_package.Plant is plant_module.Plant
    assert plant_package.GROUND_MODELS is options.GROUND_MODELS
    assert set(plant_package.__all__) <= set(dir(plant_package))
    with pytest.raises(AttributeError, match=r"'mmqp.plant' has no attribute 'InputModels'"):
        plant_package.InputModels  # noqa: B018


def test_friction_smoothing_is_the_energy_meters():
    energy = importlib.import_module("mmqp.energy.meter")
    assert energy.DEFAULT_SMOOTHING_SPEED == FRICTION_SPEED


def test_motor_map_and_track_factor(paper, table):
    chi = default_track_factor(table.wheelbase, paper.spec.track)
    assert chi == pytest.approx(1 + (0.40 / 0.45) ** 2)
    A = motor_map(paper, table, chi)
    r, c, B = paper.spec.wheel_radius, table.chain_ratio, paper.spec.track
    u, w = 0.3, 0.2
    v = np.zeros(paper.n)
    v[:2] = (u, w)
    v[2:] = np.arange(1, 7) * 0.1
    omega = A @ v
    names = table.names
    assert omega[names.index("left")] == pytest.approx((u - w * chi * B / 2) / r / c)
    assert omega[names.index("right")] == pytest.approx((u + w * chi * B / 2) / r / c)
    # kinematics of the skid-steer: ω = r (w_R − w_L) / (χ B) with wheel speeds c·ω_side
    wheel_l, wheel_r = c * omega[names.index("left")], c * omega[names.index("right")]
    assert r * (wheel_r - wheel_l) / (chi * B) == pytest.approx(w)
    for k, joint in enumerate(paper.arm_joint_names):
        assert omega[names.index(table.by_joint(joint).name)] == pytest.approx(v[2 + k])


SHIPPED = Path(str(importlib.resources.files("mmqp.urdf"))) / "actuators.toml"
#: The shipped side motors renamed: table key and joint label differ, the role says it.
RENAMED_SIDES = {"left": ("port", "left_track"), "right": ("starboard", "right_track")}


def renamed_table(tmp_path):
    """The shipped table with its side motors called port/starboard on left/right_track."""
    text = SHIPPED.read_text(encoding="utf-8")
    for old, (name, joint) in RENAMED_SIDES.items():
        text = text.replace(f"[actuators.{old}]", f"[actuators.{name}]")
        text = text.replace(f'joint = "{old}"', f'joint = "{joint}"')
    path = tmp_path / "renamed_actuators.toml"
    path.write_text(text, encoding="utf-8")
    return load_actuator_table(path)


def test_side_motors_are_found_by_role_not_by_name(paper, table, tmp_path):
    """A table whose side motors have other names runs the plant identically."""
    other = renamed_table(tmp_path)
    assert other.names[:2] == ("port", "starboard")
    assert [spec.joint for spec in other.actuators[:2]] == ["left_track", "right_track"]
    chi = default_track_factor(table.wheelbase, paper.spec.track)
    assert np.array_equal(motor_map(paper, other, chi), motor_map(paper, table, chi))
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    v_ref = np.array([0.2, 0.3, 0.2, -0.1, 0.1, 0.2, 0.1, 0.3])
    steps = []
    for actuators in (table, other):
        plant = Plant(paper, actuators)
        plant.reset(q0)
        steps.append([plant.step(v_ref, T0) for _ in range(3)])
    for a, b in zip(*steps, strict=True):
        for field in a._fields:
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    models = [InputModel(paper, t, integral_holds_loads=False)(q0, v_ref) for t in (table, other)]
    for x, y in zip(*models, strict=True):
        assert np.array_equal(x, y)


def test_table_without_a_drive_role_does_not_fit(paper, table):
    arm_as_side = dataclasses.replace(table.by_name("left"), joint="joint7", role="arm")
    actuators = tuple(arm_as_side if a.name == "left" else a for a in table.actuators)
    with pytest.raises(
        ParameterError, match=r"without a motor: \['drive-left'\]; arm motors on unknown .*joint7"
    ):
        motor_map(paper, dataclasses.replace(table, actuators=actuators), 1.0)


def test_rotor_inertia_is_counted_once(paper, table):
    plant = Plant(paper, table)
    q = paper.configuration(0, 0, 0, ARM_OUT)
    M_plant = plant._dynamics(q, np.zeros(paper.n))[0]
    M_robot = paper.dynamics(q, np.zeros(paper.n)).M
    J = column(table, "rotor_inertia")
    # everything but the yaw entry is Robot's (rotors at the geometric rate there)
    delta = M_plant - M_robot
    delta[1, 1] = 0.0
    assert np.abs(delta).max() < 1e-12
    # in yaw the rotors turn χ times faster than S says
    chi, r, c, B = plant.track_factor, paper.spec.wheel_radius, table.chain_ratio, paper.spec.track
    rotor_geo = 2 * J[0] * (B / (2 * r * c)) ** 2
    assert M_plant[1, 1] - M_robot[1, 1] == pytest.approx(rotor_geo * (chi**2 - 1), rel=1e-12)


# ---------------------------------------------------------------------------- holding
def test_holding_the_arm_out_costs_just_the_gravity_torque(paper, table):
    """From zero integrators the loops catch the sagging arm and hold it still.

    Near ω = 0 the smoothed Coulomb friction acts as a stiff damper (τ_c/ω_ε), so the
    last creep dies out with a time constant of about 0.6 s; 6 s settle it.
    """
    plant = Plant(paper, table, PlantOptions(preload=False))
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    for _ in range(round(6.0 / T0)):
        out = plant.step(np.zeros(paper.n), T0)
    rows = arm_rows(plant, paper)
    gravity = paper.dynamics(out.q, np.zeros(paper.n)).g[2:]
    assert np.abs(gravity[[1, 2]]).min() > 4.0  # shoulder and elbow carry the arm
    tol = 1e-3 * np.abs(gravity) + 1e-4  # [N·m]; joints 1 and 6 carry no gravity
    assert np.all(np.abs(out.tau[-1, rows] - gravity) <= tol)
    # at rest the motor torque is the holding torque: friction is 0 at ω = 0
    assert np.abs(out.omega[-1]).max() < 1e-5
    assert np.all(np.abs(out.tau_m[-1, rows] - gravity) <= tol)
    current = out.tau_m[-1, rows] / column(table, "k_t")[rows]
    expected = gravity / column(table, "k_t")[rows]
    assert current == pytest.approx(expected, rel=1e-3, abs=1e-6)
    # joint 2 (H54-200, k_t 5.843 N·m/A) holds its gravity torque with about 2 A
    assert 1.0 < abs(current[1]) < 3.0
    # the sag the integrators needed is a few mrad
    assert np.abs(paper.arm_configuration(out.q) - ARM_OUT).max() < 0.02


def test_preloaded_loops_hold_from_the_first_step(paper, table):
    plant = Plant(paper, table)
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    plant.reset(q0)
    out = plant.step(np.zeros(paper.n), T0)
    gravity = paper.dynamics(q0, np.zeros(paper.n)).g[2:]
    assert np.abs(out.tau_m[:, arm_rows(plant, paper)] - gravity).max() < 1e-6
    assert np.abs(out.q - q0).max() < 1e-9


# ---------------------------------------------------------------------------- energy
FREE_OPTIONS = dict(motor_friction=False, ground="none", voltage_saturation=False)


@pytest.mark.slow
@pytest.mark.parametrize("every", [1, 5])
def test_free_motion_conserves_energy(paper, table, every):
    """Motors off (τ_m = 0), no friction: KE + PE stays constant over 10 s.

    The arm swings from its stable (hanging) pose and the free base rolls and turns
    in reaction. Tolerance: 1 % of the largest kinetic energy of the run (the
    potential energy's datum is arbitrary). M̄, C̄ v + ḡ are updated every
    ``every`` internal steps (see the module docstring for the error of freezing them
    over a whole control period).
    """
    plant = Plant(paper, table, PlantOptions(**FREE_OPTIONS, dynamics_every=every))
    q0 = paper.configuration(0.0, 0.0, 0.0, np.array([0.0, math.pi, 0.0, 0.0, 0.0, 0.0]))
    plant.reset(q0, np.array([0.2, 0.3, 0.5, 0.6, -0.4, 0.5, 0.8, 1.0]))
    energies, kinetic = [], []
    off = np.zeros(paper.n)
    for _ in range(round(10.0 / T0)):
        out = plant.step(off, T0, torque=off)
        ke, pe = mechanical_energy(paper, plant, out.q, out.v)
        energies.append(ke + pe)
        kinetic.append(ke)
    assert np.all(out.tau_m == 0.0)
    spread = max(energies) - min(energies)
    assert max(kinetic) > 2.0  # it really moves
    assert spread < 0.01 * max(kinetic), (spread, max(kinetic))


def test_motor_work_equals_the_change_of_mechanical_energy(paper, table):
    """Loops driving, friction and ground off: ∫ τ_m·ω dt = Δ(KE + PE) within 1 %."""
    plant = Plant(paper, table, PlantOptions(motor_friction=False, ground="none"))
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    plant.reset(q0)
    e0 = sum(mechanical_energy(paper, plant, q0, np.zeros(paper.n)))
    amplitude = np.array([0.4, 0.5, 0.5, 0.4, -0.5, 0.6, 0.7, 0.8])
    rate = np.array([0.5, 0.7, 1.0, 0.8, 0.9, 1.1, 1.2, 1.3])
    work, gaps, changes = 0.0, [], []
    for k in range(round(10.0 / T0)):
        out = plant.step(amplitude * np.sin(rate * k * T0), T0)
        work += float(np.sum(out.tau_m * out.omega)) * DT
        change = sum(mechanical_energy(paper, plant, out.q, out.v)) - e0
        gaps.append(work - change)
        changes.append(change)
    # the generalized force Aᵀτ_m does the same work on v
    v_mid = out.omega @ np.linalg.inv(plant.A).T
    power_v = np.sum((out.tau_m @ plant.A) * v_mid, axis=1)
    assert power_v == pytest.approx(np.sum(out.tau_m * out.omega, axis=1), rel=1e-9, abs=1e-12)
    scale = max(abs(c) for c in changes)
    assert scale > 3.0
    assert max(abs(g) for g in gaps) < 0.01 * scale


# ---------------------------------------------------------------------------- ground
def closed_form_turning_moment(robot, table, q, options, chi):
    """Resisting moment [N·m] (work per radian) of turning on the spot, from first principles."""
    model, data = robot.model, robot.model.createData()
    mass = pin.computeTotalMass(model)
    weight = mass * -model.gravity.linear[2]
    com = pin.centerOfMass(model, data, q)
    x, y, theta = robot.base_pose(q)
    xc = math.cos(theta) * (com[0] - x) + math.sin(theta) * (com[1] - y)
    yc = -math.sin(theta) * (com[0] - x) + math.cos(theta) * (com[1] - y)
    L, B = table.wheelbase, robot.spec.track
    fx, fy = 0.5 + xc / L, 0.5 + yc / B
    loads = weight * np.array([fx * fy, (1 - fx) * fy, fx * (1 - fy), (1 - fx) * (1 - fy)])
    xs = np.array([L / 2, -L / 2, L / 2, -L / 2])
    rolling = table.rolling_resistance * loads.sum() * chi * B / 2
    if options.ground == "kozlowski":
        lateral = chi * table.lateral_friction * float(np.sum(loads * np.abs(xs)))
    elif options.ground == "combined-slip":
        # every contact slides at ω ρ while its surface rolls at ω χ B/2: a = κ ρ/(χ B/2)
        rho = math.hypot((chi - 1) * B / 2, L / 2)
        a = options.slip_stiffness * rho / (chi * B / 2)
        share = 1.0 - (1.0 - math.exp(-a)) / a
        lateral = table.lateral_friction * rho * share * float(loads.sum())
    else:
        lateral = table.lateral_friction * float(np.sum(loads * np.hypot((chi - 1) * B / 2, xs)))
    return lateral + rolling, loads


@pytest.mark.parametrize("ground", ["combined-slip", "kozlowski", "slip"])
def test_turning_on_the_spot_costs_the_friction_moment_times_the_angle(paper, table, ground):
    options = PlantOptions(ground=ground)
    plant = Plant(paper, table, options)
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    plant.reset(q0)
    v_ref = np.zeros(paper.n)
    v_ref[1] = 0.5
    for _ in range(round(1.0 / T0)):  # spin up
        plant.step(v_ref, T0)
    theta, work = plant.robot.base_pose(plant.q)[2], 0.0
    angle = 0.0
    for _ in range(round(4.0 / T0)):
        out = plant.step(v_ref, T0)
        work += float(out.ground_power.sum()) * DT
        new = paper.base_pose(out.q)[2]
        angle += math.remainder(new - theta, math.tau)
        theta = new
    moment, loads = closed_form_turning_moment(paper, table, out.q, options, plant.track_factor)
    assert plant.wheel_loads() == pytest.approx(loads, rel=1e-6)
    assert angle == pytest.approx(2.0, rel=1e-3)  # 0.5 rad/s for 4 s
    assert abs(out.v[0]) < 1e-6
    assert work == pytest.approx(moment * angle, rel=0.05)
    # the side motors deliver it against each other
    left, right = plant.actuator_names.index("left"), plant.actuator_names.index("right")
    assert out.tau_m[-1, left] < 0 < out.tau_m[-1, right]


def test_wheel_loads_balance_weight_and_moments(paper, table):
    plant = Plant(paper, table)
    q = paper.configuration(1.0, -2.0, 0.7, ARM_OUT)
    loads = plant.wheel_loads(q)
    model, data = paper.model, paper.model.createData()
    weight = pin.computeTotalMass(model) * 9.81
    assert loads.sum() == pytest.approx(weight, rel=1e-12)
    L, B = table.wheelbase, paper.spec.track
    xs = np.array([L / 2, -L / 2, L / 2, -L / 2])
    ys = np.array([B / 2, B / 2, -B / 2, -B / 2])
    com = pin.centerOfMass(model, data, q)
    x, y, theta = paper.base_pose(q)
    xc = math.cos(theta) * (com[0] - x) + math.sin(theta) * (com[1] - y)
    yc = -math.sin(theta) * (com[0] - x) + math.cos(theta) * (com[1] - y)
    assert loads @ xs == pytest.approx(weight * xc, rel=1e-9)
    assert loads @ ys == pytest.approx(weight * yc, abs=1e-9)
    assert loads[0] > loads[1]  # the arm reaches forward


def test_straight_motion_pays_rolling_resistance(paper, table):
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    v_ref = np.zeros(paper.n)
    v_ref[0] = 0.3
    for _ in range(round(2.0 / T0)):
        out = plant.step(v_ref, T0)
    mass = pin.computeTotalMass(paper.model)
    expected = table.rolling_resistance * mass * 9.81 * 0.3
    assert out.v[0] == pytest.approx(0.3, rel=1e-4)
    assert out.ground_power.mean() == pytest.approx(expected, rel=0.05)
    # no side slip; the sides' unequal rolling resistance barely turns it
    assert abs(paper.base_pose(out.q)[1]) < 1e-4


def test_frictionless_ground_costs_nothing(paper, table):
    plant = Plant(paper, table, PlantOptions(ground="none"))
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    v_ref = np.zeros(paper.n)
    v_ref[:2] = (0.3, 0.4)
    out = plant.step(v_ref, T0)
    assert np.all(out.ground_power == 0.0)


# ---------------------------------------------------------------------------- loops
#: The measured 1 % settling time of a 0.3 (m or rad)/s velocity step with the default
#: loops (the integral's zero makes it overshoot by up to ~11 % first).
SETTLING_TIME = 0.3


def test_velocity_step_settles_within_the_documented_time(paper, table):
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    v_ref = np.full(paper.n, 0.3)
    speeds = []
    for _ in range(round(1.0 / T0)):
        out = plant.step(v_ref, T0)
        speeds.append(out.omega @ np.linalg.inv(plant.A).T)
    speeds = np.concatenate(speeds)
    t = np.arange(1, len(speeds) + 1) * DT
    outside = np.abs(speeds - v_ref) > 0.01 * 0.3
    settled = t[np.flatnonzero(outside.any(axis=1))[-1]]
    assert 0.05 < settled < SETTLING_TIME
    assert not out.torque_saturated.any() and not out.voltage_saturated.any()
    assert out.v == pytest.approx(v_ref, rel=0.01)


def test_torque_limit_clips_a_large_step(paper, table):
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    wrist = paper.arm_joint_names.index("joint5")
    row = plant.actuator_names.index(table.by_joint("joint5").name)
    limit = table.by_joint("joint5").torque_limit
    v_ref = np.zeros(paper.n)
    v_ref[2 + wrist] = 3.0  # K_P·3 rad/s = 42 N·m, far above the H42-20's 5.1 N·m
    out = plant.step(v_ref, T0)
    assert np.abs(out.tau_m).max(axis=0)[row] == pytest.approx(limit, rel=1e-12)
    assert out.torque_saturated[:, row].any()
    assert not out.voltage_saturated[:, row].any()
    assert np.all(np.abs(out.tau_m) <= column(table, "torque_limit") * (1 + 1e-12))


def test_bus_voltage_limits_the_speed(paper, table):
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    v_ref = np.zeros(paper.n)
    v_ref[2] = 5.0  # joint 1 (vertical axis): beyond the H54-200's 4.2 rad/s at 29 V
    for _ in range(round(2.0 / T0)):
        out = plant.step(v_ref, T0)
    row = plant.actuator_names.index(table.by_joint("joint1").name)
    spec = table.by_joint("joint1")
    # |R i + k_e ω| ≤ V_bus at each step's starting speed
    before = out.omega - 0.5 * out.alpha * DT
    voltage = spec.resistance * out.tau_m / column(table, "k_t") + column(table, "k_e") * before
    assert np.all(np.abs(voltage) <= table.bus_voltage * (1 + 1e-12))
    assert out.voltage_saturated[:, row].all()
    assert abs(voltage[-1, row]) == pytest.approx(table.bus_voltage, rel=1e-9)
    # it settles at the servo's no-load speed (friction only)
    assert out.v[2] == pytest.approx(spec.speed_limit, rel=2e-3)


def test_saturated_steps_match_the_unsaturated_path_elsewhere(paper, table):
    """The clipping path gives the same motion as the fast path when nothing clips."""
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    v_ref = np.array([0.2, 0.1, 0.2, -0.1, 0.1, 0.2, 0.1, 0.3])
    fast = Plant(paper, table)
    fast.reset(q0)
    full = Plant(paper, table)
    full.reset(q0)
    full._run_fast = lambda *args, **kwargs: None  # force the clipping path
    a = fast.step(v_ref, T0)
    b = full.step(v_ref, T0)
    assert np.abs(a.omega - b.omega).max() < 1e-12
    assert np.abs(a.q - b.q).max() < 1e-14


def test_meter_recovers_the_motor_torque(paper, table):
    energy = importlib.import_module("mmqp.energy.meter")
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    out = plant.step(np.array([0.2, 0.3, 0.2, -0.1, 0.1, 0.2, 0.1, 0.3]), T0)
    ev = energy.EnergyModel(table).evaluate(out.tau, out.omega, out.alpha)
    assert ev.current * column(table, "k_t") == pytest.approx(out.tau_m, rel=1e-9, abs=1e-9)


def test_disturbance_is_seeded_and_bounded(paper, table):
    amplitude = (5.0, 2.0, 1.0, 1.0, 1.0, 0.5, 0.2, 0.2)
    runs = []
    for _ in range(2):
        plant = Plant(paper, table, PlantOptions(disturbance=amplitude, seed=3))
        plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
        runs.append([plant.step(np.zeros(paper.n), T0).v for _ in range(10)])
    assert np.array_equal(runs[0], runs[1])
    assert np.abs(runs[0]).max() > 0  # it pushes
    assert np.abs(runs[0]).max() < 0.05  # the loops hold it


def test_heavier_plant_moves_slower(paper, table):
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    nominal, heavy = Plant(paper, table), Plant(paper, table, PlantOptions(mass_scale=1.2))
    assert heavy.mass == pytest.approx(1.2 * nominal.mass)
    assert paper.model.inertias[1].mass == pytest.approx(nominal._model.inertias[1].mass)
    torque = np.zeros(paper.n)
    torque[:2] = 10.0  # both sides push forward
    for plant in (nominal, heavy):
        plant.reset(q0)
    a = nominal.step(np.zeros(paper.n), T0, torque=torque).v[0]
    b = heavy.step(np.zeros(paper.n), T0, torque=torque).v[0]
    assert 0 < b < a


def test_velocity_input_model_describes_the_loops(paper, table):
    """P-only part of the loops: Aᵀ K_P A (v_ref − v) = M̄ v̇ + ... → M v̇ + C v + g = v_ref."""
    q = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    v = np.array([0.2, 0.1, 0.2, -0.1, 0.1, 0.2, 0.1, 0.3])
    model = velocity_input_model(paper, q, v, table=table, integral_holds_loads=False)
    plant = Plant(paper, table)
    A, kp = plant.A, plant.kp
    H = A.T @ (kp[:, None] * A)
    dyn = paper.dynamics(q, v)
    M_bar = plant._dynamics(q, v)[0]
    inertia, gravity = model.M, model.g
    assert inertia == pytest.approx(np.linalg.solve(H, M_bar), rel=1e-10)
    assert gravity == pytest.approx(np.linalg.solve(H, dyn.g), rel=1e-10, abs=1e-12)
    # a P-only servo (K_I → 0 over one step) at this state accelerates as the model says
    v_ref = v + np.array([0.05, -0.05, 0.02, 0.03, -0.02, 0.04, -0.03, 0.02])
    lean = Plant(paper, table, PlantOptions(ki=tuple(1e-12 * kp), preload=False))
    lean.reset(q, v)
    out = lean.step(v_ref, DT)
    v_dot = (out.v - v) / DT
    predicted = np.linalg.solve(model.M, v_ref - model.Cv - model.g)
    assert v_dot == pytest.approx(predicted, rel=1e-6, abs=1e-6)
    held = InputModel(paper, table)(q, v)
    assert np.allclose(held.M, model.M, rtol=1e-12) and np.array_equal(held.Cv, v)
    assert np.all(held.g == 0)


def test_model_plant_integrates_eq_2(paper, table):
    fn = InputModel(paper, table, integral_holds_loads=False)
    plant = ModelPlant(paper, fn)
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    v0 = np.full(paper.n, 0.1)
    plant.reset(q0, v0)
    v_ref = np.full(paper.n, 0.2)
    M, Cv, g = fn(q0, v0)
    out = plant.step(v_ref, T0)
    assert out.v == pytest.approx(v0 + T0 * np.linalg.solve(M, v_ref - Cv - g), rel=1e-12)
    assert out.q == pytest.approx(paper.integrate(q0, out.v, T0), abs=1e-15)


# ---------------------------------------------------------------------------- errors
def test_non_finite_state_names_the_step(paper, table):
    plant = Plant(paper, table, PlantOptions(disturbance=(1e300,) * paper.n))
    q0 = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    plant.reset(q0)
    plant.step(np.zeros(paper.n), T0)  # ~1e299: still finite
    with pytest.raises(SimulationError, match=r"not finite at internal step 50 \(t = 0.0510 s\)"):
        plant.step(np.zeros(paper.n), T0)
    assert plant.steps == 50  # the state before the failing call is kept
    assert np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.v))


def test_bad_step_arrays_are_named(paper, table):
    plant = Plant(paper, table)
    with pytest.raises(ParameterError, match=r"v_ref.shape = \(3,\) is not accepted; .* \(8,\)"):
        plant.step(np.zeros(3), T0)
    with pytest.raises(ParameterError, match=r"torque = .* accepted: a finite array of shape"):
        plant.step(np.zeros(paper.n), T0, torque=np.zeros(2))


def test_non_finite_reference_is_refused(paper, table):
    plant = Plant(paper, table)
    plant.reset(paper.configuration(0.0, 0.0, 0.0, ARM_OUT))
    v_ref = np.zeros(paper.n)
    v_ref[3] = np.nan
    with pytest.raises(SimulationError, match=r"v_ref .* not finite at internal step 0"):
        plant.step(v_ref, T0)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (dict(dt=0.0), r"dt = 0.0 is not accepted; accepted: a number > 0 \[s\]"),
        (dict(dt=-1e-3), r"dt = -0.001 is not accepted; accepted: a number > 0"),
        (
            dict(ground="mud"),
            r"ground = 'mud' is not accepted; accepted: "
            r"one of combined-slip, kozlowski, slip, none",
        ),
        (dict(track_factor=0.5), r"track_factor = 0.5 is not accepted; accepted: a number >= 1"),
        (dict(rolling_resistance=-0.01), r"rolling_resistance = -0.01 is not accepted; .* >= 0"),
        (dict(lateral_friction=-0.6), r"lateral_friction = -0.6 is not accepted; .* >= 0"),
        (dict(kp=(104.0, 0.0)), r"kp\[1\] = 0.0 is not accepted; accepted: a number > 0"),
        (dict(kp=5.0), r"kp = 5.0 is not accepted; accepted: a sequence of numbers"),
        (dict(ki=(-1.0,)), r"ki\[0\] = -1.0 is not accepted; accepted: a number > 0"),
        (dict(integral_time=0), r"integral_time = 0 is not accepted; accepted: a number > 0"),
        (dict(friction_speed=0.0), r"friction_speed = 0.0 is not accepted; .* > 0 \[rad/s\]"),
        (dict(mass_scale=-1.2), r"mass_scale = -1.2 is not accepted; accepted: a number > 0"),
        (dict(disturbance=(1.0, -2.0)), r"disturbance\[1\] = -2.0 is not accepted; .* >= 0"),
        (dict(dynamics_every=0), r"dynamics_every = 0 is not accepted; accepted: an integer >= 1"),
        (dict(motor_friction="yes"), r"motor_friction = 'yes' is not accepted; .* true or false"),
        (dict(seed=1.5), r"seed = 1.5 is not accepted; accepted: an integer"),
    ],
)
def test_bad_options_are_named(options, message):
    with pytest.raises(ParameterError, match=message):
        PlantOptions(**options)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("k_t", 0.0, r"actuator 'joint2': k_t = 0.0 is not accepted; accepted: a number > 0"),
        ("resistance", -0.3, r"actuator 'joint2': resistance = -0.3 is not accepted; .* > 0"),
        ("coulomb_friction", -1.0, r"'joint2': coulomb_friction = -1.0 is not accepted; .*>= 0"),
        ("viscous_friction", -0.1, r"'joint2': viscous_friction = -0.1 is not accepted; .*>= 0"),
        ("rotor_inertia", -0.5, r"'joint2': rotor_inertia = -0.5 is not accepted; .* >= 0"),
    ],
)
def test_bad_actuator_constants_are_named(paper, table, key, value, message):
    """Constants that bypassed the table's own checks are still refused by the plant."""
    bad = copy.copy(table.by_name("joint2"))
    object.__setattr__(bad, key, value)
    actuators = tuple(bad if a.name == "joint2" else a for a in table.actuators)
    with pytest.raises(ParameterError, match=message):
        Plant(paper, dataclasses.replace(table, actuators=actuators))


def test_wrong_number_of_gains(paper, table):
    with pytest.raises(
        ParameterError,
        match=r"PlantOptions.kp = \(1.0, 2.0\) is not accepted; accepted: one gain per actuator",
    ):
        Plant(paper, table, PlantOptions(kp=(1.0, 2.0)))


def test_wrong_disturbance_length(paper, table):
    with pytest.raises(
        ParameterError,
        match=r"disturbance = \(1.0, 2.0\) is not accepted; accepted: one amplitude per .* \(8\)",
    ):
        Plant(paper, table, PlantOptions(disturbance=(1.0, 2.0)))


def test_negative_link_mass(paper, table):
    bad = paper.copy()
    bad.model = pin.Model(paper.model)
    inertia = bad.model.inertias[3]
    bad.model.inertias[3] = pin.Inertia(-1.0, inertia.lever, inertia.inertia)
    with pytest.raises(
        ParameterError,
        match=r"robot 'paper': mass of body '.*' = -1.0 is not accepted; accepted: a number >= 0",
    ):
        Plant(bad, table)


def test_table_that_does_not_fit_the_robot(tiago, table):
    with pytest.raises(ParameterError, match=r"does not match robot 'tiago'.*without a motor"):
        Plant(tiago, table)


@pytest.mark.parametrize("T0_bad", [0.0505, 0.0004, 0.0, -0.05])
def test_period_must_be_whole_steps(paper, table, T0_bad):
    plant = Plant(paper, table)
    with pytest.raises(ParameterError, match=rf"T0 = {T0_bad} is not accepted; accepted: "):
        plant.step(np.zeros(paper.n), T0_bad)


def test_reset_refuses_bad_states(paper, table):
    plant = Plant(paper, table)
    with pytest.raises(
        ParameterError, match=r"q = .* is not accepted; accepted: a finite array of shape \(18,\)"
    ):
        plant.reset(np.zeros(3))
    q = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    with pytest.raises(
        ParameterError, match=r"v = .* is not accepted; accepted: a finite array of shape \(8,\)"
    ):
        plant.reset(q, np.full(paper.n, np.inf))


def test_ground_models_are_listed():
    assert GROUND_MODELS == ("combined-slip", "kozlowski", "slip", "none")


def test_model_plant_refuses_bad_states(paper, table):
    plant = ModelPlant(paper, InputModel(paper, table))
    with pytest.raises(ParameterError, match=r"q = .* accepted: a finite array of shape \(18,\)"):
        plant.reset(np.zeros(4))
    q = paper.configuration(0.0, 0.0, 0.0, ARM_OUT)
    with pytest.raises(ParameterError, match=r"v = .* accepted: a finite array of shape \(8,\)"):
        plant.reset(q, np.zeros(3))


def test_input_model_flag_must_be_a_bool(paper, table):
    with pytest.raises(
        ParameterError, match=r"integral_holds_loads = 1 is not accepted; accepted: true or false"
    ):
        InputModel(paper, table, integral_holds_loads=1)
