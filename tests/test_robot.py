import math

import numpy as np
import pinocchio as pin
import pytest

from mmqp.errors import FrameNotFoundError, RobotModelError
from mmqp.robot import (
    ROBOT_NAMES,
    ROBOTS,
    TIAGO_ARM_JOINTS,
    TIAGO_LOCKED,
    Robot,
    RobotSpec,
    load_robot,
    paper_robot_spec,
    robot_names,
    tiago_spec,
)


def random_configuration(robot, rng):
    qa = rng.uniform(robot.arm_lower, robot.arm_upper)
    x, y = rng.uniform(-3, 3, 2)
    theta = rng.uniform(-math.pi, math.pi)
    return robot.configuration(x, y, theta, qa)


def test_controlled_velocity_layout(robot):
    assert robot.S.shape == (robot.model.nv, robot.n)
    assert robot.n == 2 + len(robot.spec.arm_joints)
    assert robot.velocity_limit.shape == (robot.n,)
    assert np.all(robot.velocity_limit > 0)
    # the planar joint's lateral velocity vy is never commanded
    root = robot.model.joints[robot.model.getJointId("root_joint")]
    assert np.all(robot.S[root.idx_v + 1] == 0)


def test_jacobian_matches_finite_differences_along_unicycle_motion(robot):
    rng = np.random.default_rng(7)
    eps = 1e-6
    worst = 0.0
    for _ in range(40):
        q = random_configuration(robot, rng)
        h, J = robot.kinematics(q)
        for i in range(robot.n):
            e = np.zeros(robot.n)
            e[i] = 1.0
            fd = (robot.fk(robot.integrate(q, e, eps)) - robot.fk(robot.integrate(q, e, -eps))) / (
                2 * eps
            )
            worst = max(worst, float(np.abs(fd - J[:, i]).max()))
        assert np.allclose(h, robot.fk(q), atol=1e-15)
    assert worst < 1e-6, worst


def test_base_moves_without_side_slip(robot):
    rng = np.random.default_rng(3)
    q = random_configuration(robot, rng)
    x0, y0, th0 = robot.base_pose(q)
    v = np.zeros(robot.n)
    v[0] = 0.4
    q1 = robot.integrate(q, v, 0.5)
    x1, y1, th1 = robot.base_pose(q1)
    assert th1 == pytest.approx(th0, abs=1e-12)
    lateral = -(x1 - x0) * math.sin(th0) + (y1 - y0) * math.cos(th0)
    forward = (x1 - x0) * math.cos(th0) + (y1 - y0) * math.sin(th0)
    assert lateral == pytest.approx(0.0, abs=1e-12)
    assert forward == pytest.approx(0.2, abs=1e-12)
    # a pure turn keeps the base where it is
    v = np.zeros(robot.n)
    v[1] = 0.7
    x2, y2, th2 = robot.base_pose(robot.integrate(q, v, 1.0))
    assert (x2, y2) == pytest.approx((x0, y0), abs=1e-12)
    assert math.remainder(th2 - th0 - 0.7, math.tau) == pytest.approx(0.0, abs=1e-12)


def test_wheels_spin_with_the_unicycle_velocity(paper):
    spec = paper.spec
    q = paper.configuration(0, 0, 0, np.zeros(paper.arm_dofs))
    v = np.zeros(paper.n)
    v[0], v[1] = 0.3, 0.5
    vq = paper.S @ v
    for name in spec.left_wheels:
        j = paper.model.joints[paper.model.getJointId(name)]
        assert vq[j.idx_v] == pytest.approx((0.3 - 0.5 * spec.track / 2) / spec.wheel_radius)
    for name in spec.right_wheels:
        j = paper.model.joints[paper.model.getJointId(name)]
        assert vq[j.idx_v] == pytest.approx((0.3 + 0.5 * spec.track / 2) / spec.wheel_radius)
    assert paper.integrate(q, v, 0.1).shape == q.shape


def test_manipulability_is_sqrt_det(robot):
    rng = np.random.default_rng(11)
    q = random_configuration(robot, rng)
    J = robot.jacobian(q)
    assert robot.manipulability(J) == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)))
    assert robot.manipulability(J) == pytest.approx(np.prod(np.linalg.svd(J, compute_uv=False)))


def test_manipulability_is_invariant_to_the_base_pose(robot):
    qa = 0.5 * (robot.arm_lower + robot.arm_upper)
    w1 = robot.manipulability(robot.jacobian(robot.configuration(0, 0, 0, qa)))
    w2 = robot.manipulability(robot.jacobian(robot.configuration(2.0, -1.0, 1.3, qa)))
    assert w1 == pytest.approx(w2, rel=1e-12)


def test_configuration_round_trip(robot):
    rng = np.random.default_rng(5)
    qa = rng.uniform(robot.arm_lower, robot.arm_upper)
    q = robot.configuration(1.5, -2.0, 2.5, qa)
    assert robot.base_pose(q) == pytest.approx((1.5, -2.0, 2.5))
    assert np.allclose(robot.arm_configuration(q), qa)
    assert robot.within_limits(q)


def test_height_range_covers_the_papers_path_heights(robot):
    low, high = robot.height_range()
    assert low < 0.45 and high > 0.75


def test_copy_has_its_own_data(robot):
    other = robot.copy()
    assert other.data is not robot.data
    assert other.model is robot.model


def test_tiago_controls_torso_and_arm_and_locks_head_and_wheels(tiago):
    names = list(tiago.model.names)
    assert "head_1_joint" not in names and "wheel_left_joint" not in names
    assert tiago.arm_joint_names[0] == "torso_lift_joint"
    assert tiago.n == 10


def test_tiago_lock_choice_is_configurable():
    spec = tiago_spec(
        arm_joints=("arm_1_joint", "arm_2_joint", "arm_3_joint", "arm_4_joint"),
        locked_joints=(
            ("torso_lift_joint", 0.2),
            ("arm_5_joint", 0.0),
            ("arm_6_joint", 0.0),
            ("arm_7_joint", 0.0),
            ("head_1_joint", 0.0),
            ("head_2_joint", 0.0),
            ("wheel_left_joint", 0.0),
            ("wheel_right_joint", 0.0),
        ),
    )
    robot = Robot(spec)
    assert robot.n == 6
    # the torso is locked at 0.2 m: the arm sits 0.2 m higher than at 0
    low = Robot(
        tiago_spec(
            arm_joints=spec.arm_joints,
            locked_joints=(("torso_lift_joint", 0.0), *spec.locked_joints[1:]),
        )
    )
    qa = np.zeros(4) + 0.3
    dz = robot.fk(robot.configuration(0, 0, 0, qa))[2] - low.fk(low.configuration(0, 0, 0, qa))[2]
    assert dz == pytest.approx(0.2, abs=1e-12)


def test_the_users_model_is_not_mutated():
    spec = paper_robot_spec()
    full = pin.buildModelFromUrdf(spec.urdf, pin.JointModelPlanar())
    before = (full.nq, full.nv, list(full.names))
    Robot(spec)
    assert (full.nq, full.nv, list(full.names)) == before


# ---------------------------------------------------------------- errors, one per message


def test_unknown_robot_name():
    with pytest.raises(
        RobotModelError, match=r"^robot = 'r2d2' is not accepted; accepted: one of paper, tiago"
    ):
        load_robot("r2d2")
    with pytest.raises(RobotModelError, match=r"robot = None is not accepted"):
        load_robot(None)


def test_the_registry_knows_the_shipped_robots():
    assert ROBOT_NAMES == ("paper", "tiago")
    assert robot_names()[:2] == ROBOT_NAMES
    assert ROBOTS.create("paper") == paper_robot_spec()
    assert all(ROBOTS.doc(name) for name in ROBOT_NAMES)


def test_a_robot_registered_from_a_factory_loads_by_name():
    # TIAGo with the torso lift locked at 0.2 m: seven controlled arm joints
    def tiago_fixed_torso():
        """TIAGo with its torso lift locked."""
        return tiago_spec(
            arm_joints=TIAGO_ARM_JOINTS[1:],
            locked_joints=(("torso_lift_joint", 0.2), *TIAGO_LOCKED),
        )

    ROBOTS.register("tiago_fixed_torso", tiago_fixed_torso)
    try:
        assert "tiago_fixed_torso" in robot_names()
        robot = load_robot("tiago_fixed_torso")
        assert robot.n == 2 + 7 and robot.arm_joint_names == TIAGO_ARM_JOINTS[1:]
        assert not robot.model.existJointName("torso_lift_joint")
        full = load_robot("tiago")
        q_arm = np.zeros(8)
        q_arm[0] = 0.2
        expected = full.fk(full.configuration(0.5, -0.2, 0.3, q_arm))
        h = robot.fk(robot.configuration(0.5, -0.2, 0.3, np.zeros(7)))
        np.testing.assert_allclose(h, expected, atol=1e-12)
    finally:
        ROBOTS.unregister("tiago_fixed_torso")
    assert "tiago_fixed_torso" not in robot_names()
    with pytest.raises(RobotModelError, match="robot = 'tiago_fixed_torso' is not accepted"):
        load_robot("tiago_fixed_torso")


def test_a_factory_that_returns_no_spec_is_reported():
    ROBOTS.register("broken_robot", lambda: "not a spec")
    try:
        with pytest.raises(RobotModelError, match=r"'broken_robot'.*returned str.*RobotSpec"):
            load_robot("broken_robot")
    finally:
        ROBOTS.unregister("broken_robot")


def test_missing_urdf_file(tmp_path):
    spec = RobotSpec("x", str(tmp_path / "nope.urdf"), "ee", ("j",), 0.1, 0.4, 5.0)
    with pytest.raises(RobotModelError, match=r"nope\.urdf' does not exist"):
        Robot(spec)


def test_unreadable_urdf_file(tmp_path):
    f = tmp_path / "binary.urdf"
    f.write_bytes(b"\xff\xfe\x00\x81")
    spec = RobotSpec("x", str(f), "ee", ("j",), 0.1, 0.4, 5.0)
    with pytest.raises(RobotModelError, match=r"cannot be read"):
        Robot(spec)


def test_not_a_urdf(tmp_path):
    f = tmp_path / "notes.urdf"
    f.write_text("hello")
    spec = RobotSpec("x", str(f), "ee", ("j",), 0.1, 0.4, 5.0)
    with pytest.raises(RobotModelError, match=r"is not a URDF \(no <robot> element\)"):
        Robot(spec)


def test_malformed_urdf(tmp_path):
    f = tmp_path / "bad.urdf"
    f.write_text('<robot name="r"><link name="a"/><joint name="j" type="revolute">')
    spec = RobotSpec("x", str(f), "ee", ("j",), 0.1, 0.4, 5.0)
    with pytest.raises(RobotModelError, match=r"bad\.urdf' is malformed"):
        Robot(spec)


def test_missing_end_effector_frame():
    spec = paper_robot_spec()
    bad = RobotSpec(**{**spec.__dict__, "ee_frame": "gripper_tip"})
    with pytest.raises(FrameNotFoundError, match=r"frame 'gripper_tip' is not in .*ee_link"):
        Robot(bad)


def test_unknown_arm_joint():
    spec = paper_robot_spec()
    bad = RobotSpec(**{**spec.__dict__, "arm_joints": (*spec.arm_joints[:-1], "joint7")})
    with pytest.raises(RobotModelError, match=r"arm joint 'joint7' is not in .*joint1"):
        Robot(bad)


def test_joint_without_a_role():
    spec = paper_robot_spec()
    bad = RobotSpec(**{**spec.__dict__, "arm_joints": spec.arm_joints[:-1]})
    with pytest.raises(RobotModelError, match=r"joints joint6 are neither arm, wheel nor locked"):
        Robot(bad)


def test_joint_with_two_roles():
    spec = paper_robot_spec()
    bad = RobotSpec(**{**spec.__dict__, "locked_joints": (("joint6", 0.0),)})
    with pytest.raises(RobotModelError, match=r"'joint6' is listed as both arm and locked"):
        Robot(bad)


@pytest.mark.parametrize("key", ["wheel_radius", "track", "wheel_speed_limit"])
def test_non_positive_base_geometry(key):
    spec = paper_robot_spec()
    unit = "rad/s" if key == "wheel_speed_limit" else "m"
    with pytest.raises(
        RobotModelError,
        match=rf"robot 'paper': {key} = -1\.0 is not accepted; accepted: a number > 0 \[{unit}\]",
    ):
        RobotSpec(**{**spec.__dict__, key: -1.0})


def test_reduced_dynamics_matches_rnea(robot):
    rng = np.random.default_rng(21)
    for _ in range(10):
        q = random_configuration(robot, rng)
        v, a = rng.normal(size=robot.n), rng.normal(size=robot.n)
        dyn = robot.dynamics(q, v)
        tau = pin.rnea(robot.model, robot.model.createData(), q, robot.S @ v, robot.S @ a)
        assert np.allclose(dyn.M @ a + dyn.c + dyn.g, robot.S.T @ tau, atol=1e-9)
        assert np.allclose(dyn.M, dyn.M.T)
        assert np.linalg.eigvalsh(dyn.M).min() > 0


def test_rotor_inertias_are_on_the_mass_matrix(paper):
    from mmqp.actuators import load_actuator_table

    table = load_actuator_table()
    q = paper.configuration(0, 0, 0, np.zeros(6))
    bare = Robot(RobotSpec(**{**paper.spec.__dict__, "armature": ()}))
    dM = paper.dynamics(q, np.zeros(paper.n)).M - bare.dynamics(q, np.zeros(paper.n)).M
    for k, joint in enumerate(paper.arm_joint_names):
        assert dM[2 + k, 2 + k] == pytest.approx(table.by_joint(joint).rotor_inertia)
    # a side motor's reflected inertia appears at the wheel speed u / r
    side = table.by_name("left").rotor_inertia / table.chain_ratio**2
    r = paper.spec.wheel_radius
    assert dM[0, 0] == pytest.approx(2 * side / r**2)


def test_gravity_work_matches_potential_energy(paper):
    rng = np.random.default_rng(2)
    q = random_configuration(paper, rng)
    v = rng.normal(size=paper.n)
    dt = 1e-6
    g = paper.dynamics(q, v).g
    pe = lambda x: pin.computePotentialEnergy(paper.model, paper.data, x)  # noqa: E731
    dpe = (pe(paper.integrate(q, v, dt)) - pe(paper.integrate(q, v, -dt))) / (2 * dt)
    assert g @ v == pytest.approx(dpe, rel=1e-6, abs=1e-9)


def test_negative_armature_is_rejected():
    spec = paper_robot_spec()
    with pytest.raises(
        RobotModelError,
        match=r"armature of 'joint1' = -1.0 is not accepted; accepted: a number >= 0 \[kg",
    ):
        RobotSpec(**{**spec.__dict__, "armature": (("joint1", -1.0),)})


def test_the_model_steps_module_exports_sorted_names():
    import mmqp.robot.model as steps

    kind = lambda n: (0 if n.isupper() else 1 if n[0].isupper() else 2, n)  # noqa: E731
    assert steps.__all__ == sorted(steps.__all__, key=kind)
    assert all(hasattr(steps, name) for name in steps.__all__)
