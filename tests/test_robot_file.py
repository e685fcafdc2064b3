"""Robot files, the mount pose, kinematic bases, estimated actuators and URDF checks."""

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.cli import main
from mmqp.config import load_scenario
from mmqp.errors import ConfigError, RobotModelError
from mmqp.plant.base import PLANTS
from mmqp.robot.actuator_estimate import (
    BUS_VOLTAGE,
    RANGE_FACTORS,
    SPEED_MARGIN,
    _classes,
    estimate_actuators,
    estimate_servo,
)
from mmqp.robot.file import open_robot, parse_robot_file, read_robot_file
from mmqp.robot.robot import Robot
from mmqp.robot.spec import _example_robot_data_dir
from mmqp.robot.urdf_check import urdf_problems
from mmqp.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "robots"
UR5_URDF = _example_robot_data_dir() / "robots/ur_description/urdf/ur5_robot.urdf"
UR5_JOINTS = (
    "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
    "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
)  # fmt: skip

ROBOT_TOML = """\
urdf = "ur5.urdf"
ee_frame = "tool0"
arm_joints = [{joints}]
actuators = "estimated"

[mount]
xyz = [0.15, 0.0, 0.35]
rpy = [0.0, 0.0, 0.0]

[base]
kind = "skid-steer"
wheel_radius = 0.1
track = 0.45
chain_ratio = 1.0
speed_limit = 0.8

[base.chassis]
mass = 40.0
size = [0.6, 0.45, 0.25]
"""


def _toml(**replace: str) -> str:
    text = ROBOT_TOML.format(joints=", ".join(f'"{j}"' for j in UR5_JOINTS))
    for old, new in replace.items():
        old = old.replace("__", " ")
        assert old in text, old
        text = text.replace(old, new)
    return text


def _robot_dir(tmp_path: Path, toml: str | None = None, urdf: str | None = None) -> Path:
    """Write robot.toml and ur5.urdf (the UR5's, maybe edited) into tmp_path."""
    (tmp_path / "ur5.urdf").write_text(urdf if urdf is not None else UR5_URDF.read_text())
    file = tmp_path / "robot.toml"
    file.write_text(toml if toml is not None else _toml())
    return file


def _check(file: Path, capsys) -> tuple[int, str, str]:
    code = main(["robots", "--check", str(file)])
    out = capsys.readouterr()
    return code, out.out, out.err


# ------------------------------------------------------------------ the robot file


def test_robot_file_builds_the_ur5_with_its_mount_and_chassis(tmp_path):
    robot = Robot(read_robot_file(_robot_dir(tmp_path)))
    assert robot.n == 8
    assert robot.spec.mount == (0.15, 0.0, 0.35, 0.0, 0.0, 0.0)
    bare = sum(i.mass for i in pin.buildModelFromUrdf(str(UR5_URDF)).inertias)
    mass = sum(i.mass for i in robot.model.inertias)
    assert mass == pytest.approx(bare + 40.0, abs=1e-9)
    assert robot.velocity_limit[0] == pytest.approx(0.8)  # u_max = speed_limit
    assert robot.velocity_limit[1] == pytest.approx(2 * 0.8 / 0.45)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.7)])
def test_mount_pose_moves_the_arm_rigidly(tmp_path, rpy):
    """h_mounted = R(rpy) h_bare + xyz at every arm configuration (base at the origin)."""
    xyz = (0.15, -0.05, 0.35)
    mounted = _toml(**{"xyz = [0.15, 0.0, 0.35]": f"xyz = {list(xyz)}",
                       "rpy = [0.0, 0.0, 0.0]": f"rpy = {list(rpy)}"})  # fmt: skip
    a = Robot(read_robot_file(_robot_dir(tmp_path, mounted)))
    bare = _toml(**{"xyz = [0.15, 0.0, 0.35]": "xyz = [0.0, 0.0, 0.0]"})
    bare = bare.split("[base.chassis]")[0]
    (tmp_path / "bare").mkdir()
    b = Robot(read_robot_file(_robot_dir(tmp_path / "bare", bare)))
    rot = pin.rpy.rpyToMatrix(*rpy)
    rng = np.random.default_rng(3)
    for qa in rng.uniform(a.arm_lower, a.arm_upper, (5, a.arm_dofs)):
        ha = a.fk(a.configuration(0.0, 0.0, 0.0, qa))
        hb = b.fk(b.configuration(0.0, 0.0, 0.0, qa))
        np.testing.assert_allclose(ha, rot @ hb + np.array(xyz), atol=1e-12)


def _unicycle_file(tmp_path: Path) -> Path:
    text = _toml().split("[base]")[0].replace('actuators = "estimated"\n', "")
    text += '[base]\nkind = "unicycle"\nspeed_limit = 0.5\nturn_rate_limit = 1.2\n'
    return _robot_dir(tmp_path, text)


def test_unicycle_base_needs_only_its_speed_limits(tmp_path):
    file = _unicycle_file(tmp_path)
    robot = Robot(read_robot_file(file))
    assert not robot.spec.wheeled and robot.actuators() is None
    assert tuple(robot.velocity_limit[:2]) == (0.5, 1.2)
    with pytest.raises(ConfigError, match="no actuator table"):
        PLANTS.create("dynamic", Scenario(robot=str(file)), robot)


@pytest.mark.slow
def test_unicycle_base_runs_on_the_kinematic_plant(tmp_path):
    args = ["run", "--robot", str(_unicycle_file(tmp_path)), "--plant", "kinematic",
            "--distance", "0.3", "--out", str(tmp_path / "run"), "--no-progress"]  # fmt: skip
    assert main(args) == 0


def test_scenario_toml_names_a_robot_file_beside_it(tmp_path):
    _robot_dir(tmp_path)
    (tmp_path / "scenario.toml").write_text('robot = "robot.toml"\nplant = "kinematic"\n')
    scenario = load_scenario(tmp_path / "scenario.toml")
    assert Path(scenario.robot) == tmp_path / "robot.toml"


def test_frame_matching_a_link_and_a_joint_is_one_line_listing_both(tmp_path, capsys):
    urdf = UR5_URDF.read_text().replace('"wrist_3_link"', '"wrist_3_joint"')
    file = _robot_dir(tmp_path, _toml(**{'ee_frame = "tool0"': 'ee_frame = "wrist_3_joint"'}), urdf)
    code, _, err = _check(file, capsys)
    assert code == 2
    [line] = err.strip().splitlines()
    assert "matches 2 frames" in line and "body frame" in line and "joint frame" in line


# ------------------------------------------------------------------ the corpus of bad inputs

#: URDF edits -> what the one error line must name.
BAD_URDFS = {
    "mass not a number": (('<mass value="3.7"/>', '<mass value="3.7kg"/>'), "link 'shoulder_link'"),
    "negative mass": (('<mass value="3.7"/>', '<mass value="-3.7"/>'), "link 'shoulder_link'"),
    "indefinite inertia": (
        ('ixx="0.010267495893"', 'ixx="-0.010267495893"'),
        "link 'shoulder_link'",
    ),
    "triangle inequality": (('izz="0.00666"', 'izz="0.5"'), "link 'shoulder_link'"),
    "lower above upper": (
        ('lower="-3.14159265359" upper="3.14159265359"', 'lower="1.0" upper="-1.0"'),
        "joint 'elbow_joint'",
    ),
}

#: robot.toml edits -> what the one error line must name.
BAD_FILES = {
    "unknown key": ({'actuators = "estimated"': 'actuator = "estimated"'}, "'actuator'"),
    "missing ee_frame": ({'ee_frame = "tool0"': ""}, "'ee_frame' is missing"),
    "missing frame": ({'ee_frame = "tool0"': 'ee_frame = "tool9"'}, "'tool9' is not in"),
    "unknown joint": ({'"elbow_joint"': '"elbow"'}, "joint 'elbow'"),
    "negative wheel radius": ({"wheel_radius = 0.1": "wheel_radius = -0.1"}, "wheel_radius = -0.1"),
    "base kind": ({'kind = "skid-steer"': 'kind = "tank"'}, "kind = 'tank'"),
    "mount of two numbers": ({"xyz = [0.15, 0.0, 0.35]": "xyz = [0.15, 0.0]"}, "xyz = [0.15, 0.0]"),
    "skid-steer without track": ({"track = 0.45": ""}, "'track' is missing"),
    "missing urdf file": ({'urdf = "ur5.urdf"': 'urdf = "nope.urdf"'}, "urdf = 'nope.urdf'"),
    "chassis mass": ({"mass = 40.0": "mass = 0"}, "mass = 0"),
    "not TOML": ({"[base]": "[base"}, "not valid TOML"),
    "actuator file missing": (
        {'actuators = "estimated"': 'actuators = "none.toml"'},
        "actuators = 'none.toml'",
    ),
    "unicycle with wheel keys": (
        {'kind = "skid-steer"': 'kind = "unicycle"\nturn_rate_limit = 1.0'},
        "key 'wheel_radius'",
    ),
}


def _one_line(code: int, err: str, expected: str) -> None:
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    assert expected in lines[0], lines[0]


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_bad_urdf_is_one_line_naming_the_link_or_joint(tmp_path, capsys, case):
    (old, new), expected = BAD_URDFS[case]
    text = UR5_URDF.read_text()
    assert old in text
    file = _robot_dir(tmp_path, urdf=text.replace(old, new, 1))
    _one_line(*_check(file, capsys)[::2], expected)
    out = tmp_path / "run"
    code = main(["run", "--robot", str(file), "--plant", "kinematic", "--distance", "0.1",
                 "--out", str(out), "--no-progress"])  # fmt: skip
    _one_line(code, capsys.readouterr().err, expected)


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_robot_file_is_one_line_naming_the_key(tmp_path, capsys, case):
    edits, expected = BAD_FILES[case]
    file = _robot_dir(tmp_path, _toml(**{k.replace(" ", "__"): v for k, v in edits.items()}))
    _one_line(*_check(file, capsys)[::2], expected)


def test_every_problem_of_a_urdf_is_listed(tmp_path, capsys):
    text = UR5_URDF.read_text().replace('<mass value="3.7"/>', '<mass value="x"/>', 1)
    text = text.replace('<mass value="8.393"/>', '<mass value="-1"/>', 1)
    code, _, err = _check(_robot_dir(tmp_path, urdf=text), capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 2 and "'shoulder_link'" in lines[0] and "'upper_arm_link'" in lines[1]


def test_shipped_and_example_urdfs_pass_the_checks():
    for name in ("ur_description/urdf/ur5_robot.urdf", "panda_description/urdf/panda.urdf",
                 "tiago_description/robots/tiago_no_hand.urdf"):  # fmt: skip
        assert urdf_problems((_example_robot_data_dir() / "robots" / name).read_text()) == []
    assert urdf_problems((ROOT / "urdf" / "paper_robot.urdf").read_text()) == []


# ------------------------------------------------------------------ estimated actuators


@settings(max_examples=30, deadline=None)
@given(torque=st.floats(0.5, 500.0), speed=st.floats(0.2, 20.0))
def test_estimated_servo_keeps_its_class_ratios(torque, speed):
    servo, model = estimate_servo("j", "j", "arm", torque, speed)
    ref, v_ref = _classes()[model]
    assert servo.torque_limit == pytest.approx(torque)
    # stall-to-rated ratio, mechanical time constant, k_e/k_t and friction shares kept
    sigma = servo.k_t * BUS_VOLTAGE / (servo.resistance * torque)
    assert sigma == pytest.approx(ref.k_t * v_ref / (ref.resistance * ref.torque_limit))
    t_mech = servo.rotor_inertia * servo.resistance / (servo.k_t * servo.k_e)
    assert t_mech == pytest.approx(ref.rotor_inertia * ref.resistance / (ref.k_t * ref.k_e))
    assert servo.k_e / servo.k_t == pytest.approx(ref.k_e / ref.k_t)
    assert servo.coulomb_friction / torque == pytest.approx(ref.coulomb_friction / ref.torque_limit)
    # reaches the joint's speed: the no-load speed is below SPEED_MARGIN·ω only by friction
    assert speed < servo.speed_limit <= SPEED_MARGIN * speed
    # the class is the nearest in log torque
    for spec, _ in _classes().values():
        assert abs(math.log(torque / ref.torque_limit)) <= abs(math.log(torque / spec.torque_limit))


def test_estimated_table_is_flagged_and_every_constant_has_a_range():
    robot = open_robot(str(EXAMPLES / "ur5_skid.toml"))
    estimate = estimate_actuators(robot)
    table = estimate.table
    assert table.estimated and robot.actuators().estimated
    assert [a.role for a in table.actuators][:2] == ["drive-left", "drive-right"]
    for servo in table.actuators:
        for key, (lo, hi) in RANGE_FACTORS.items():
            low, high = estimate.ranges[f"{servo.name}.{key}"]
            assert low == pytest.approx(lo * getattr(servo, key))
            assert low <= getattr(servo, key) <= high == pytest.approx(hi * getattr(servo, key))
    for key in ("drive.efficiency", "drive.electronics_power", "platform.lateral_friction"):
        low, high = estimate.ranges[key]
        assert low < high
    assert table.by_joint("elbow_joint").torque_limit == 150.0


# ------------------------------------------------------------------ the examples, run and reopened


def _run_and_view(robot_file: Path, tmp_path: Path, capsys, distance: str) -> dict:
    out = tmp_path / "run"
    args = ["run", "--robot", str(robot_file), "--plant", "dynamic", "--distance", distance,
            "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert re.search(r"energy \(actuators estimated\)\s+\d", printed)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["summary"]["status"] == "completed"
    assert summary["summary"]["energy"]["actuators"] == "estimated"
    joint = summary["meta"]["arm_joints"][0]
    low, high = summary["meta"]["actuator_ranges"][f"{joint}.k_t"]
    assert 0 < low < high
    moved = tmp_path / "elsewhere" / "run"
    shutil.copytree(out, moved)  # reopened from another folder, robot file not at hand
    html = tmp_path / "view.html"
    assert main(["view", str(moved), "--html", str(html), "--boxes"]) == 0
    assert html.stat().st_size > 0
    return summary["summary"]


def test_ur5_example_runs_dynamic_with_estimated_energy_and_reopens(tmp_path, capsys):
    pytest.importorskip("meshcat")
    summary = _run_and_view(EXAMPLES / "ur5_skid.toml", tmp_path, capsys, "1")
    assert summary["energy"]["energy"] > 0 and summary["max_error"] < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5_skid", "panda_skid"])
def test_example_robot_runs_10_m_dynamic_and_view_reopens_it(tmp_path, capsys, name):
    pytest.importorskip("meshcat")
    summary = _run_and_view(EXAMPLES / f"{name}.toml", tmp_path, capsys, "10")
    assert summary["distance"] >= 10.0 and summary["rms_error"] < 0.005


def test_reopening_needs_no_robot_file_on_disk(tmp_path):
    file = _robot_dir(tmp_path)
    spec = read_robot_file(file)
    text = (tmp_path / "ur5.urdf").read_text()
    shutil.rmtree(tmp_path)
    again = parse_robot_file(spec.robot_file, "stored", tmp_path, urdf_text=text)
    robot = Robot(again)
    assert robot.n == 8 and robot.spec.mount == spec.mount
    with pytest.raises(RobotModelError):
        read_robot_file(file)


def test_compare_rows_and_title_flag_estimated_actuators():
    from mmqp.experiments.runner import metrics_of

    summary = {"status": "completed", "energy": {"energy": 5.0, "actuators": "estimated"}}
    assert metrics_of(summary)["actuators"] == "estimated"
    assert "actuators" not in metrics_of({"status": "completed", "energy": {"energy": 5.0}})
