"""Per-tick bound families: each on and off, their physical meaning, feasibility, errors."""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

import mmqp.limits.families as limits_module
from mmqp.actuators import load_actuator_table
from mmqp.errors import ActuatorError, ParameterError
from mmqp.limits.box import Bounds
from mmqp.limits.families import (
    ACCEL_RISE_TIME,
    ACCEL_SAMPLES,
    ACCEL_SEED,
    ACCEL_TORQUE_SHARE,
    Limits,
    default_accel_limit,
)

T0 = 0.05
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def isort_key(name):
    return (0 if name.isupper() else 1 if name[0].isupper() else 2), name


def random_q(robot, rng, beyond=0.0):
    """A configuration whose arm joints lie within their limits widened by ``beyond``."""
    qa = rng.uniform(robot.arm_lower - beyond, robot.arm_upper + beyond)
    return robot.configuration(*rng.uniform(-2, 2, 2), rng.uniform(-3, 3), qa)


def valid(bounds):
    """Bounds' own validation accepts the arrays (lower ≤ upper, no NaN)."""
    Bounds(bounds.lower.copy(), bounds.upper.copy())
    return bounds


@pytest.fixture(scope="module")
def accel(robots):
    return {name: default_accel_limit(robot) for name, robot in robots.items()}


# ---------------------------------------------------------------------- families
def test_no_family_gives_an_unbounded_box(robot):
    q = random_q(robot, np.random.default_rng(0))
    b = valid(Limits(velocity=False, position=False).bounds(robot, q, None, T0))
    assert np.all(b.lower == -math.inf) and np.all(b.upper == math.inf)


def test_velocity_family_alone(robot):
    q = random_q(robot, np.random.default_rng(1))
    b = valid(Limits(position=False).bounds(robot, q, None, T0))
    assert np.array_equal(b.upper, robot.velocity_limit)
    assert np.array_equal(b.lower, -robot.velocity_limit)


def test_position_family_alone(robot):
    rng = np.random.default_rng(2)
    q = random_q(robot, rng)
    qa = robot.arm_configuration(q)
    b = valid(Limits(velocity=False).bounds(robot, q, None, T0))
    assert np.all(np.isinf(b.lower[:2])) and np.all(np.isinf(b.upper[:2]))  # no base limit
    assert np.allclose(b.lower[2:], (robot.arm_lower - qa) / T0, rtol=1e-15, atol=0)
    assert np.allclose(b.upper[2:], (robot.arm_upper - qa) / T0, rtol=1e-15, atol=0)


def test_acceleration_family_alone(robot, accel):
    rng = np.random.default_rng(3)
    q = random_q(robot, rng)
    v_prev = rng.uniform(-1, 1, robot.n)
    a = accel[robot.spec.name]
    limits = Limits(velocity=False, position=False, acceleration=True, accel_limit=a)
    b = valid(limits.bounds(robot, q, v_prev, T0))
    assert np.allclose(b.lower, v_prev - a * T0, rtol=1e-15, atol=1e-15)
    assert np.allclose(b.upper, v_prev + a * T0, rtol=1e-15, atol=1e-15)
    at_rest = limits.bounds(robot, q, None, T0)  # None: the robot is at rest
    assert np.allclose(at_rest.upper, a * T0) and np.allclose(at_rest.lower, -a * T0)


def test_families_intersect(robot):
    rng = np.random.default_rng(4)
    limits = Limits.for_robot(robot)
    for _ in range(50):
        q, v_prev = random_q(robot, rng), rng.uniform(-0.5, 0.5, robot.n) * robot.velocity_limit
        b = valid(limits.bounds(robot, q, v_prev, T0))
        parts = [
            Limits(position=False).bounds(robot, q, v_prev, T0),
            Limits(velocity=False).bounds(robot, q, v_prev, T0),
            dataclasses.replace(limits, velocity=False, position=False).bounds(
                robot, q, v_prev, T0
            ),
        ]
        lower = np.max([p.lower for p in parts], axis=0)
        upper = np.min([p.upper for p in parts], axis=0)
        if np.all(lower <= upper):  # no family had to give way
            assert np.array_equal(b.lower, lower) and np.array_equal(b.upper, upper)


# ---------------------------------------------------------------------- physics
@given(seed=seeds)
def test_position_rate_bounds_keep_q_within_limits_after_one_tick(robot, seed):
    rng = np.random.default_rng(seed)
    q = random_q(robot, rng)
    b = Limits().bounds(robot, q, None, T0)
    corners = [b.lower, b.upper, rng.uniform(b.lower, b.upper)]
    for v in corners:
        q_next = robot.integrate(q, v, T0)
        assert robot.within_limits(q_next, tol=1e-12)


@given(seed=seeds)
def test_acceleration_bounds_hold(robot, accel, seed):
    rng = np.random.default_rng(seed)
    a = accel[robot.spec.name]
    limits = Limits.for_robot(robot)
    q = random_q(robot, rng)
    v_prev = rng.uniform(-0.9, 0.9, robot.n) * robot.velocity_limit
    b = valid(limits.bounds(robot, q, v_prev, T0))
    held = b.lower == b.upper
    tol = 1e-12
    for v in (b.lower, b.upper, rng.uniform(b.lower, b.upper)):
        ok = np.abs(v - v_prev) <= a * T0 + tol
        assert np.all(ok | held)
        assert np.all(np.abs(v) <= robot.velocity_limit + tol)


def test_default_limits_and_for_robot(paper):
    assert Limits() == Limits(velocity=True, position=True, acceleration=False)
    limits = Limits.for_robot(paper)
    assert limits.velocity and limits.position and limits.acceleration
    assert np.array_equal(limits.accel_limit, default_accel_limit(paper))
    assert limits == Limits.for_robot(paper) and limits != Limits()
    off = Limits.for_robot(paper, acceleration=False)
    assert not off.acceleration and off.accel_limit is not None
    with pytest.raises(dataclasses.FrozenInstanceError):
        limits.velocity = False
    with pytest.raises(ValueError, match="read-only"):
        limits.accel_limit[0] = 1.0


# ---------------------------------------------------------------------- feasibility
def test_joint_beyond_its_limit_may_stop_or_move_back(paper):
    qa = paper.arm_lower + 0.5 * (paper.arm_upper - paper.arm_lower)
    qa[1] = paper.arm_upper[1] + 1.0  # far beyond: (q_max − q)/T0 = −20 rad/s
    qa[2] = paper.arm_lower[2] - 0.01  # just below its lower limit
    q = paper.configuration(0.0, 0.0, 0.0, qa)
    b = valid(Limits().bounds(paper, q, None, T0))
    j1, j2 = 2 + 1, 2 + 2
    assert b.upper[j1] == 0.0 and b.lower[j1] == -paper.velocity_limit[j1]  # back at full speed
    assert b.lower[j2] == 0.0 and b.upper[j2] > 0.0
    only_position = valid(Limits(velocity=False).bounds(paper, q, None, T0))
    assert only_position.upper[j1] == 0.0
    assert only_position.lower[j1] == pytest.approx((paper.arm_lower[1] - qa[1]) / T0)


def test_acceleration_yields_to_position_and_velocity(paper, accel):
    a = accel["paper"]
    limits = Limits.for_robot(paper)
    qa = np.zeros(paper.arm_dofs)
    qa[0] = paper.arm_upper[0] - 0.001  # 1 mrad before the limit: at most 0.02 rad/s
    q = paper.configuration(0.0, 0.0, 0.0, qa)
    v_prev = np.zeros(paper.n)
    v_prev[2] = 2.0  # cannot brake to 0.02 rad/s with a_max·T0 ≈ 0.76 rad/s
    v_prev[3] = 2.0 * paper.velocity_limit[3]  # beyond the speed limit (e.g. a disturbance)
    b = valid(limits.bounds(paper, q, v_prev, T0))
    assert b.lower[2] == b.upper[2] == pytest.approx(0.001 / T0)  # stops at the limit
    assert b.lower[3] == b.upper[3] == paper.velocity_limit[3]  # brought to the limit
    rest = ~np.isin(np.arange(paper.n), [2, 3])
    assert np.allclose(b.upper[rest] - b.lower[rest], 2 * a[rest] * T0)


@given(
    seed=seeds,
    beyond=st.floats(0.0, 2.0),
    speed=st.floats(0.0, 3.0),
    period=st.floats(1e-3, 1.0),
    flags=st.tuples(st.booleans(), st.booleans(), st.booleans()),
)
def test_bounds_are_always_feasible(robot, accel, seed, beyond, speed, period, flags):
    rng = np.random.default_rng(seed)
    velocity, position, acceleration = flags
    limits = Limits(velocity, position, acceleration, accel[robot.spec.name])
    q = random_q(robot, rng, beyond=beyond)
    v_prev = rng.uniform(-speed, speed, robot.n) * robot.velocity_limit
    b = valid(limits.bounds(robot, q, v_prev, period))
    assert b.lower.shape == b.upper.shape == (robot.n,)
    assert np.all(b.lower <= 0.0) or acceleration  # without accel limits 0 is always allowed


# ---------------------------------------------------------------------- default a_max
def test_default_accel_limit_follows_its_derivation(paper, accel):
    a = accel["paper"]
    table = load_actuator_table()
    assert a.shape == (paper.n,) and np.all(a > 0)
    # platform by hand: Q_u = 2 τ/(r g), J_rot,u = 2 J_a/(r g)², M_uu = total mass + wheel spin
    side = table.by_name("left")
    rg = table.wheel_radius * table.chain_ratio
    model = pin.Model(paper.model)
    model.armature[:] = 0.0
    M = pin.crba(model, model.createData(), paper.configuration(0, 0, 0, np.zeros(6)))
    M = np.triu(M) + np.triu(M, 1).T
    M_uu = (paper.S.T @ M @ paper.S)[0, 0]
    assert M_uu > pin.computeTotalMass(model)  # the wheels' spin adds to the mass
    expected_u = (
        ACCEL_TORQUE_SHARE * (2 * side.torque_limit / rg) / (M_uu + 2 * side.rotor_inertia / rg**2)
    )
    assert a[0] == pytest.approx(expected_u, rel=1e-12)
    # arm: conservative at every configuration, tight at the sampled worst one
    rng = np.random.default_rng(ACCEL_SEED)
    samples = rng.uniform(paper.arm_lower, paper.arm_upper, (ACCEL_SAMPLES, paper.arm_dofs))
    data = model.createData()
    needed = []
    for qa in samples:
        M = pin.crba(model, data, paper.configuration(0, 0, 0, qa))
        M = np.triu(M) + np.triu(M, 1).T
        diag = np.diag(paper.S.T @ M @ paper.S)[2:]
        rotor = np.array([table.by_joint(j).rotor_inertia for j in paper.arm_joint_names])
        needed.append(a[2:] * (diag + rotor))  # torque to reach a_max there [N·m]
    tau = np.array([table.by_joint(j).torque_limit for j in paper.arm_joint_names])
    assert np.all(np.max(needed, axis=0) == pytest.approx(ACCEL_TORQUE_SHARE * tau, rel=1e-12))


def test_the_torque_reserve_covers_gravity(paper, accel):
    # the docstring's claim: the (1 − share) reserve holds the arm against gravity
    table = load_actuator_table()
    tau = np.array([table.by_joint(j).torque_limit for j in paper.arm_joint_names])
    rng = np.random.default_rng(5)
    data = paper.model.createData()
    g_max = np.zeros(paper.arm_dofs)
    for _ in range(500):
        q = random_q(paper, rng)
        g = paper.S.T @ pin.computeGeneralizedGravity(paper.model, data, q)
        g_max = np.maximum(g_max, np.abs(g[2:]))
    assert np.all(g_max <= (1 - ACCEL_TORQUE_SHARE) * tau)
    assert g_max[1] > 10.0  # joint 2 does carry the arm


def test_default_accel_limit_ignores_the_model_armature(paper):
    # the rotor inertias enter once, from the table, whether or not the model has armature
    bare = paper.copy()
    bare.model = pin.Model(paper.model)
    bare.model.armature[:] = 0.0
    assert np.array_equal(default_accel_limit(bare), default_accel_limit(paper))


def test_robot_without_actuator_data_uses_the_rise_time_rule(tiago, accel):
    assert np.allclose(accel["tiago"], tiago.velocity_limit / ACCEL_RISE_TIME, rtol=1e-15)
    with pytest.raises(ActuatorError, match="torso_lift_joint"):
        default_accel_limit(tiago, load_actuator_table())


# ---------------------------------------------------------------------- errors
@pytest.mark.parametrize("period", [0.0, -0.05, math.nan, math.inf, True, "0.05"])
def test_bad_period(paper, period):
    with pytest.raises(
        ParameterError, match=r"T0 = .* is not accepted; accepted: a number > 0 \[s\]"
    ):
        Limits().bounds(paper, random_q(paper, np.random.default_rng(6)), None, period)


def test_bad_configuration_and_velocity(paper, accel):
    q = random_q(paper, np.random.default_rng(7))
    with pytest.raises(ParameterError, match=r"q has shape \(3,\).*\(18,\)"):
        Limits().bounds(paper, q[:3], None, T0)
    bad = q.copy()
    bad[paper.arm_q_index[0]] = math.nan
    with pytest.raises(ParameterError, match="must be finite"):
        Limits().bounds(paper, bad, None, T0)
    limits = Limits.for_robot(paper)
    with pytest.raises(ParameterError, match=r"v_prev has shape \(3,\)"):
        limits.bounds(paper, q, np.zeros(3), T0)
    with pytest.raises(ParameterError, match=r"v_prev .* finite"):
        limits.bounds(paper, q, np.full(paper.n, math.inf), T0)
    with pytest.raises(ParameterError, match=r"accel_limit has 3 entries.*n = 8"):
        Limits(acceleration=True, accel_limit=np.ones(3)).bounds(paper, q, None, T0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"velocity": 1}, "Limits.velocity = 1"),
        ({"position": "yes"}, "Limits.position = 'yes'"),
        ({"acceleration": None}, "Limits.acceleration = None"),
        ({"acceleration": True}, "needs accel_limit.*Limits.for_robot"),
        ({"accel_limit": [1.0, 0.0]}, "accel_limit = .*> 0"),
        ({"accel_limit": [1.0, -2.0]}, "accel_limit"),
        ({"accel_limit": [1.0, math.nan]}, "accel_limit"),
        ({"accel_limit": np.ones((2, 2))}, "accel_limit"),
        ({"accel_limit": []}, "accel_limit"),
    ],
)
def test_limits_validation(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        Limits(**kwargs)


def test_infinite_accel_limit_leaves_a_component_free(paper):
    a = np.full(paper.n, 10.0)
    a[0] = math.inf
    limits = Limits(velocity=False, position=False, acceleration=True, accel_limit=a)
    b = valid(limits.bounds(paper, random_q(paper, np.random.default_rng(8)), None, T0))
    assert b.lower[0] == -math.inf and b.upper[0] == math.inf
    assert b.upper[1] == pytest.approx(10.0 * T0)


def test_module_all_is_sorted_and_resolves():
    assert limits_module.__all__ == sorted(limits_module.__all__, key=isort_key)
    for name in limits_module.__all__:
        assert hasattr(limits_module, name)
