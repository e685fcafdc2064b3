"""The paper's robot URDF: it loads, its parsers agree, and its figures are physical."""

from __future__ import annotations

import importlib.resources
import importlib.util
import itertools
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from mmqp.actuators import load_actuator_table

URDF_DIR = Path(str(importlib.resources.files("mmqp.urdf")))
URDF_PATH = URDF_DIR / "paper_robot.urdf"
#: The generator is a development tool in the checkout, not part of the package.
BUILD_SCRIPT = Path(__file__).resolve().parents[1] / "tools" / "build_paper_robot.py"

ARM_JOINTS = [f"joint{i}" for i in range(1, 7)]
WHEEL_JOINTS = ["wheel_fl_joint", "wheel_rl_joint", "wheel_fr_joint", "wheel_rr_joint"]
PLATFORM_LINKS = {
    "base_link",
    "battery_link",
    "motor_left_link",
    "motor_right_link",
    "wheel_fl_link",
    "wheel_rl_link",
    "wheel_fr_link",
    "wheel_rr_link",
}
ARM_LINKS = {"arm_base_link", *(f"link{i}" for i in range(1, 7))}
ALL_LINKS = {"base_footprint", "ee_link", *PLATFORM_LINKS, *ARM_LINKS}
N_CONFIGS = 200
TOL = 1e-9


@pytest.fixture(scope="module")
def fixed_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF_PATH))


@pytest.fixture(scope="module")
def planar_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF_PATH), pin.JointModelPlanar())


@pytest.fixture(scope="module")
def ydf() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(URDF_PATH))


def _random_angles(model: pin.Model, rng: np.random.Generator) -> dict[str, float]:
    """Arm joints uniformly within their limits, wheels at any angle [rad]."""
    angles = {}
    for name in ARM_JOINTS:
        j = model.getJointId(name)
        lo = model.lowerPositionLimit[model.idx_qs[j]]
        hi = model.upperPositionLimit[model.idx_qs[j]]
        angles[name] = float(rng.uniform(lo, hi))
    for name in WHEEL_JOINTS:
        angles[name] = float(rng.uniform(-4 * np.pi, 4 * np.pi))
    return angles


def _pin_q(model: pin.Model, angles: dict[str, float], base=None) -> np.ndarray:
    """Pinocchio configuration from joint angles; continuous joints as (cos, sin)."""
    q = pin.neutral(model)
    for name, angle in angles.items():
        j = model.getJointId(name)
        iq = model.idx_qs[j]
        if model.nqs[j] == 2:
            q[iq : iq + 2] = np.cos(angle), np.sin(angle)
        else:
            q[iq] = angle
    if base is not None:
        q[:4] = base
    return q


def _pin_frames(model: pin.Model, q: np.ndarray) -> dict[str, pin.SE3]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {
        f.name: data.oMf[i]
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and f.name in ALL_LINKS
    }


def _link_masses(ydf: yourdfpy.URDF) -> dict[str, float]:
    return {
        name: link.inertial.mass
        for name, link in ydf.link_map.items()
        if link.inertial is not None and link.inertial.mass is not None
    }


# --- loading and names ------------------------------------------------------------------


def test_loads_in_pinocchio_with_fixed_base(fixed_model):
    assert set(fixed_model.names[1:]) == {*ARM_JOINTS, *WHEEL_JOINTS}
    assert fixed_model.nv == 10
    assert fixed_model.nq == 6 + 2 * 4  # continuous joints are (cos, sin)
    frames = {f.name for f in fixed_model.frames}
    assert frames >= ALL_LINKS


def test_loads_in_pinocchio_with_planar_root(planar_model):
    root = planar_model.joints[1]
    assert root.nq == 4
    assert root.nv == 3
    assert planar_model.nv == 13
    assert {planar_model.frames[i].name for i in range(len(planar_model.frames))} >= ALL_LINKS


def test_loads_in_yourdfpy(ydf):
    assert set(ydf.link_map) == ALL_LINKS
    assert ydf.base_link == "base_footprint"
    assert set(ydf.actuated_joint_names) == {*ARM_JOINTS, *WHEEL_JOINTS}


def test_joint_names_types_and_axes(ydf):
    expected = {
        "base_footprint_joint": ("fixed", "base_footprint", "base_link", None),
        "arm_mount_joint": ("fixed", "base_link", "arm_base_link", None),
        "ee_joint": ("fixed", "link6", "ee_link", None),
        "joint1": ("revolute", "arm_base_link", "link1", (0, 0, 1)),
        "joint2": ("revolute", "link1", "link2", (0, 1, 0)),
        "joint3": ("revolute", "link2", "link3", (0, 1, 0)),
        "joint4": ("revolute", "link3", "link4", (1, 0, 0)),
        "joint5": ("revolute", "link4", "link5", (0, 1, 0)),
        "joint6": ("revolute", "link5", "link6", (1, 0, 0)),
        **{
            w: ("continuous", "base_link", w.replace("_joint", "_link"), (0, 1, 0))
            for w in WHEEL_JOINTS
        },
    }
    for name, (kind, parent, child, axis) in expected.items():
        joint = ydf.joint_map[name]
        assert (joint.type, joint.parent, joint.child) == (kind, parent, child), name
        if axis is not None:
            np.testing.assert_allclose(joint.axis, axis, err_msg=name)
    for name in ("battery_link", "motor_left_link", "motor_right_link"):
        joints = [j for j in ydf.joint_map.values() if j.child == name]
        assert len(joints) == 1
        assert (joints[0].type, joints[0].parent) == ("fixed", "base_link")


def test_geometry_is_primitives_with_materials(ydf):
    for name, link in ydf.link_map.items():
        for element in (*link.visuals, *link.collisions):
            geometry = element.geometry
            assert geometry.mesh is None, name
            assert any(g is not None for g in (geometry.box, geometry.cylinder, geometry.sphere))
        for visual in link.visuals:
            assert visual.material is not None, name
            assert visual.material.name in ydf._material_map, name
            assert ydf._material_map[visual.material.name].color is not None


# --- forward kinematics -----------------------------------------------------------------


def test_pinocchio_and_yourdfpy_agree_on_every_link(fixed_model, ydf):
    rng = np.random.default_rng(20190510)
    order = ydf.actuated_joint_names
    for _ in range(N_CONFIGS):
        angles = _random_angles(fixed_model, rng)
        ydf.update_cfg(np.array([angles[name] for name in order]))
        frames = _pin_frames(fixed_model, _pin_q(fixed_model, angles))
        assert set(frames) == ALL_LINKS
        for link, placement in frames.items():
            T = ydf.get_transform(frame_to=link, frame_from="base_footprint")
            np.testing.assert_allclose(placement.translation, T[:3, 3], rtol=0, atol=TOL)
            np.testing.assert_allclose(placement.rotation, T[:3, :3], rtol=0, atol=TOL)


def test_planar_root_at_origin_gives_the_fixed_base_frames(fixed_model, planar_model):
    rng = np.random.default_rng(7)
    for _ in range(N_CONFIGS):
        angles = _random_angles(fixed_model, rng)
        fixed = _pin_frames(fixed_model, _pin_q(fixed_model, angles))
        planar = _pin_frames(planar_model, _pin_q(planar_model, angles, base=(0, 0, 1, 0)))
        for link in ALL_LINKS:
            np.testing.assert_allclose(planar[link].homogeneous, fixed[link].homogeneous, atol=TOL)


def test_planar_root_moves_the_whole_robot(planar_model):
    theta = 0.7
    base = (1.5, -2.0, np.cos(theta), np.sin(theta))
    moved = _pin_frames(planar_model, _pin_q(planar_model, {}, base=base))
    home = _pin_frames(planar_model, _pin_q(planar_model, {}, base=(0, 0, 1, 0)))
    offset = pin.SE3(pin.utils.rotate("z", theta), np.array([1.5, -2.0, 0.0]))
    for link in ALL_LINKS:
        np.testing.assert_allclose(
            moved[link].homogeneous, (offset * home[link]).homogeneous, atol=TOL
        )


# --- physical figures -------------------------------------------------------------------


def test_masses(ydf, planar_model):
    masses = _link_masses(ydf)
    assert set(masses) == PLATFORM_LINKS | ARM_LINKS  # base_footprint and ee_link are frames
    platform = sum(masses[name] for name in PLATFORM_LINKS)
    arm = sum(masses[name] for name in ARM_LINKS)
    assert 15.0 <= platform <= 20.0
    assert 5.0 <= arm <= 6.5
    assert pin.computeTotalMass(planar_model) == pytest.approx(platform + arm, rel=1e-12)
    table = load_actuator_table()
    assert masses["battery_link"] == pytest.approx(2.6, abs=0.1)
    for side in ("left", "right"):
        assert masses[f"motor_{side}_link"] == pytest.approx(table.by_name(side).mass)
    for wheel in ("fl", "rl", "fr", "rr"):
        assert 0.5 <= masses[f"wheel_{wheel}_link"] <= 0.7
    # every arm link is at least its servo (the servo of joint i+1 sits in link i)
    servos = {"arm_base_link": "joint1", **{f"link{i}": f"joint{i + 1}" for i in range(1, 6)}}
    for link, joint in servos.items():
        assert masses[link] > table.by_name(joint).mass


def test_platform_geometry(planar_model, ydf):
    frames = _pin_frames(planar_model, _pin_q(planar_model, {}, base=(0, 0, 1, 0)))
    table = load_actuator_table()
    centres = {w: frames[f"wheel_{w}_link"].translation for w in ("fl", "rl", "fr", "rr")}
    assert frames["base_footprint"].translation[2] == pytest.approx(0.0, abs=TOL)
    for wheel, centre in centres.items():
        assert centre[2] == pytest.approx(0.10, abs=TOL), wheel  # axle height = radius
        (tyre,) = ydf.link_map[f"wheel_{wheel}_link"].collisions
        assert tyre.geometry.cylinder.radius == pytest.approx(0.10, abs=TOL)
        assert tyre.geometry.cylinder.radius == pytest.approx(table.wheel_radius, abs=TOL)
    assert frames["base_link"].translation[2] == pytest.approx(0.10, abs=TOL)
    for front, rear in (("fl", "rl"), ("fr", "rr")):
        wheelbase = centres[front][0] - centres[rear][0]
        assert wheelbase == pytest.approx(0.40, abs=TOL)
        assert wheelbase == pytest.approx(table.wheelbase, abs=TOL)
    for left, right in (("fl", "fr"), ("rl", "rr")):
        track = centres[left][1] - centres[right][1]
        assert track == pytest.approx(0.45, abs=TOL)
        assert track == pytest.approx(table.track, abs=TOL)
        assert centres[left][1] == pytest.approx(0.225, abs=TOL)


def _check_inertia(inertia: np.ndarray, where: str) -> None:
    np.testing.assert_allclose(inertia, inertia.T, atol=1e-15, err_msg=where)
    principal = np.linalg.eigvalsh(inertia)
    assert principal.min() > 0.0, where
    for i, j, k in itertools.permutations(range(3)):
        assert principal[i] + principal[j] >= principal[k] * (1 - 1e-12), where


def test_inertias_are_physical(ydf, fixed_model, planar_model):
    for name, link in ydf.link_map.items():
        if link.inertial is not None:
            _check_inertia(np.asarray(link.inertial.inertia), f"URDF link {name}")
    for model in (fixed_model, planar_model):
        for name, inertia in zip(model.names[1:], model.inertias[1:], strict=True):
            _check_inertia(inertia.inertia, f"Pinocchio body of {name}")


def test_arm_reach(fixed_model):
    """Largest distance from the joint2 axis (its frame origin) to ee_link is 0.6-0.7 m."""
    model = fixed_model
    data = model.createData()
    j2 = model.getFrameId("joint2")
    ee = model.getFrameId("ee_link")
    i3 = model.idx_qs[model.getJointId("joint3")]
    i5 = model.idx_qs[model.getJointId("joint5")]

    def distance(q3: float, q5: float) -> float:
        q = pin.neutral(model)
        q[i3], q[i5] = q3, q5
        pin.framesForwardKinematics(model, data, q)
        return float(np.linalg.norm(data.oMf[ee].translation - data.oMf[j2].translation))

    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    best = max(
        (distance(a, b), a, b)
        for a in np.linspace(lo[i3], hi[i3], 61)
        for b in np.linspace(lo[i5], hi[i5], 61)
    )
    for step in (0.02, 0.002, 0.0002):  # refine around the coarse maximum
        _, a0, b0 = best
        best = max(
            (distance(a, b), a, b)
            for a in np.clip(a0 + step * np.arange(-10, 11), lo[i3], hi[i3])
            for b in np.clip(b0 + step * np.arange(-10, 11), lo[i5], hi[i5])
        )
    reach = best[0]
    # the segments' lengths bound the reach; the limits let the arm stretch out fully
    segments = np.hypot(0.030, 0.264) + np.hypot(0.195 + 0.063, 0.030) + 0.123 + 0.035
    assert reach == pytest.approx(segments, abs=1e-6)
    assert 0.6 <= reach <= 0.7


@pytest.mark.parametrize("height", [0.45, 0.60, 0.75])
@pytest.mark.parametrize("direction", [0.0, np.pi / 2, -np.pi / 2, np.pi / 4])
def test_end_effector_heights_are_reachable(fixed_model, height, direction):
    """The tool point reaches 0.45-0.75 m above ground 0.4 m from the arm base, off limits."""
    model = fixed_model
    data = model.createData()
    ee = model.getFrameId("ee_link")
    arm = [model.getJointId(name) for name in ARM_JOINTS]
    iq = [model.idx_qs[j] for j in arm]
    iv = [model.idx_vs[j] for j in arm]
    margin = 0.05  # [rad] the solution keeps this far from every limit
    lo = model.lowerPositionLimit[iq] + margin
    hi = model.upperPositionLimit[iq] - margin
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId("arm_base_link")].translation
    target = np.array(
        [base[0] + 0.4 * np.cos(direction), base[1] + 0.4 * np.sin(direction), height]
    )
    rng = np.random.default_rng(int(height * 100) + int(np.degrees(direction)) + 1000)
    error = np.inf
    for _ in range(30):  # restarts from seeded random postures
        q = pin.neutral(model)
        q[iq] = rng.uniform(lo, hi)
        for _ in range(200):  # damped least squares on position, clamped inside limits
            pin.framesForwardKinematics(model, data, q)
            e = target - data.oMf[ee].translation
            error = np.linalg.norm(e)
            if error < 1e-7:
                break
            J = pin.computeFrameJacobian(model, data, q, ee, pin.LOCAL_WORLD_ALIGNED)[:3, iv]
            q[iq] = np.clip(q[iq] + J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(3), e), lo, hi)
        if error < 1e-7:
            break
    assert error < 1e-7
    assert np.all(q[iq] >= lo - 1e-12)
    assert np.all(q[iq] <= hi + 1e-12)


# --- the committed file is the generator's output ---------------------------------------


def test_generated_file_matches_the_generator(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("build_paper_robot", BUILD_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    out = tmp_path / "paper_robot.urdf"
    assert module.main(["--output", str(out), "--table", str(URDF_DIR / "actuators.toml")]) == 0
    assert out.read_text(encoding="utf-8") == URDF_PATH.read_text(encoding="utf-8")
    assert module.build_urdf(load_actuator_table()) == URDF_PATH.read_text(encoding="utf-8")
