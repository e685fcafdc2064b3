"""The actuator table: the shipped figures, their consistency, and every error message."""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import sys
from pathlib import Path

import pinocchio as pin
import pytest
import yourdfpy

import mmqp.actuators.table
from mmqp.actuators.table import (
    ACTUATOR_ROLES,
    DRIVE_ROLES,
    ROLE_ARM,
    ROLE_DRIVE_LEFT,
    ROLE_DRIVE_RIGHT,
    ActuatorSpec,
    ActuatorTable,
    default_role,
    load_actuator_table,
)
from mmqp.errors import ActuatorError, MmqpError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

URDF_DIR = Path(str(importlib.resources.files("mmqp.urdf")))
SHIPPED = URDF_DIR / "actuators.toml"
URDF_PATH = URDF_DIR / "paper_robot.urdf"

RPM = 2 * math.pi / 60  # [rad/s per rev/min]
RATED_VOLTAGE = 24.0  # [V] the e-Manual's figures are at 24 V

# ROBOTIS e-Manual specification tables (output shaft, 24 V), copied here on purpose:
# the tests check the table's derived constants against them.
DATASHEET = {
    "H54-200-S500-R": {
        "gear_ratio": 501.923,
        "no_load_speed": 33.1 * RPM,
        "no_load_current": 1.65,
        "continuous_speed": 29.0 * RPM,
        "continuous_torque": 44.7,
        "continuous_current": 9.3,
        "standby_current": 0.080,
        "mass": 0.855,
    },
    "H54-100-S500-R": {
        "gear_ratio": 501.923,
        "no_load_speed": 33.3 * RPM,
        "no_load_current": 1.13,
        "continuous_speed": 29.2 * RPM,
        "continuous_torque": 25.3,
        "continuous_current": 5.5,
        "standby_current": 0.080,
        "mass": 0.732,
    },
    "H42-20-S300-R": {
        "gear_ratio": 303.75,
        "no_load_speed": 32.7 * RPM,
        "no_load_current": 0.57,
        "continuous_speed": 29.2 * RPM,
        "continuous_torque": 5.1,
        "continuous_current": 1.5,
        "standby_current": 0.080,
        "mass": 0.340,
    },
}
MODELS = {
    "left": "H54-200-S500-R",
    "right": "H54-200-S500-R",
    "joint1": "H54-200-S500-R",
    "joint2": "H54-200-S500-R",
    "joint3": "H54-100-S500-R",
    "joint4": "H54-100-S500-R",
    "joint5": "H42-20-S300-R",
    "joint6": "H42-20-S300-R",
}
WHEELS = {
    "left": ("wheel_fl_joint", "wheel_rl_joint"),
    "right": ("wheel_fr_joint", "wheel_rr_joint"),
}


@pytest.fixture(scope="module")
def table() -> ActuatorTable:
    return load_actuator_table()


# --- the shipped table ------------------------------------------------------------------


def test_shipped_table_loads(table):
    assert table.names == tuple(MODELS)
    assert len(table.actuators) == 8
    assert table.bus_voltage == 29.0
    assert 0.0 < table.drive_efficiency <= 1.0
    assert table.electronics_power >= 0.0
    assert table.drive_source
    assert table.platform_source
    for name, model in MODELS.items():
        spec = table.by_name(name)
        assert spec.name == name
        assert spec.model == model
        assert spec.joint == name  # arm actuators drive the joint of their name
        assert model in spec.source
        assert table.by_joint(spec.joint) is spec


def test_default_path_is_the_shipped_file(table):
    assert load_actuator_table(SHIPPED) == table
    assert load_actuator_table(str(SHIPPED)) == table


@pytest.mark.parametrize("name", list(MODELS))
def test_datasheet_figures_are_carried(table, name):
    spec = table.by_name(name)
    sheet = DATASHEET[spec.model]
    assert spec.gear_ratio == sheet["gear_ratio"]
    assert spec.mass == sheet["mass"]
    assert spec.standby_current == sheet["standby_current"]
    assert spec.torque_limit == sheet["continuous_torque"]


@pytest.mark.parametrize("name", list(MODELS))
def test_stall_torque_matches_the_datasheet_line(table, name):
    """k_t·V/R equals the stall torque of the line through the two datasheet points."""
    spec = table.by_name(name)
    sheet = DATASHEET[spec.model]
    w0, wc = sheet["no_load_speed"], sheet["continuous_speed"]
    stall = sheet["continuous_torque"] * w0 / (w0 - wc)
    assert spec.k_t * RATED_VOLTAGE / spec.resistance == pytest.approx(stall, rel=0.10)
    assert spec.stall_torque(RATED_VOLTAGE) == pytest.approx(stall, rel=0.10)


@pytest.mark.parametrize("name", list(MODELS))
def test_no_load_speed_matches(table, name):
    spec = table.by_name(name)
    sheet = DATASHEET[spec.model]
    assert RATED_VOLTAGE / spec.k_e == pytest.approx(sheet["no_load_speed"], rel=0.10)
    assert spec.no_load_speed(RATED_VOLTAGE) == pytest.approx(sheet["no_load_speed"], rel=0.01)
    # the speed limit is the no-load speed at the bus voltage (about 40 rpm at 29 V)
    assert spec.speed_limit == pytest.approx(table.bus_voltage / spec.k_e, rel=0.10)
    assert spec.speed_limit == pytest.approx(spec.no_load_speed(table.bus_voltage), rel=1e-3)
    assert 33 * RPM < spec.speed_limit < 41 * RPM


@pytest.mark.parametrize("name", list(MODELS))
def test_model_reproduces_both_datasheet_points(table, name):
    spec = table.by_name(name)
    sheet = DATASHEET[spec.model]
    for torque, speed, current in (
        (0.0, sheet["no_load_speed"], sheet["no_load_current"]),
        (sheet["continuous_torque"], sheet["continuous_speed"], sheet["continuous_current"]),
    ):
        i = (torque + spec.viscous_friction * speed + spec.coulomb_friction) / spec.k_t
        u = spec.resistance * i + spec.k_e * speed
        assert i == pytest.approx(current, rel=0.05)  # k_t ignores b·(w0 - wc)
        assert u == pytest.approx(RATED_VOLTAGE, rel=0.01)


@pytest.mark.parametrize("name", list(MODELS))
def test_derived_figures_are_plausible(table, name):
    spec = table.by_name(name)
    assert 0.75 < spec.k_t / spec.k_e <= 1.0  # the gearbox's load-dependent efficiency
    rotor = spec.rotor_inertia / spec.gear_ratio**2  # back to the motor shaft [kg·m²]
    assert 1e-7 <= rotor <= 1e-4  # 1 to 1000 g·cm², small-servo rotors


def test_platform_constants(table):
    assert table.wheel_radius == 0.10
    assert table.track == 0.45
    assert table.wheelbase == 0.40
    assert 1.5 <= table.chain_ratio <= 2.0
    assert 0.005 <= table.rolling_resistance <= 0.05
    assert 0.3 <= table.lateral_friction <= 1.0


def test_chain_ratio_lets_the_platform_reach_0_6_m_per_s(table):
    for side in ("left", "right"):
        spec = table.by_name(side)
        # unloaded, and with 10 N·m at the motor output
        r_kt = spec.resistance / spec.k_t
        loaded = (table.bus_voltage - r_kt * (10.0 + spec.coulomb_friction)) / (
            spec.k_e + r_kt * spec.viscous_friction
        )
        for motor_speed in (spec.speed_limit, loaded):
            assert motor_speed * table.chain_ratio * table.wheel_radius >= 0.6


def test_urdf_limits_equal_the_table(table):
    model = pin.buildModelFromUrdf(str(URDF_PATH))
    ydf = yourdfpy.URDF.load(str(URDF_PATH))

    def check(joint: str, effort: float, velocity: float) -> None:
        iv = model.idx_vs[model.getJointId(joint)]
        assert model.effortLimit[iv] == pytest.approx(effort, rel=1e-9)
        assert model.velocityLimit[iv] == pytest.approx(velocity, rel=1e-9)
        limit = ydf.joint_map[joint].limit
        assert limit.effort == pytest.approx(effort, rel=1e-9)
        assert limit.velocity == pytest.approx(velocity, rel=1e-9)

    for i in range(1, 7):
        spec = table.by_name(f"joint{i}")
        check(spec.joint, spec.torque_limit, spec.speed_limit)
    for side, wheels in WHEELS.items():
        spec = table.by_name(side)
        for wheel in wheels:
            # wheel speed = motor speed × chain ratio; torque divided by it
            check(
                wheel, spec.torque_limit / table.chain_ratio, spec.speed_limit * table.chain_ratio
            )


# --- the API ----------------------------------------------------------------------------


def test_public_names():
    def isort_key(name):
        return (0 if name.isupper() else 1 if name[0].isupper() else 2), name

    assert mmqp.actuators.table.__all__ == sorted(mmqp.actuators.table.__all__, key=isort_key)
    for name in mmqp.actuators.table.__all__:
        assert hasattr(mmqp.actuators.table, name)


def test_spec_fields_are_the_table_keys():
    keys = {
        "model",
        "joint",
        "gear_ratio",
        "k_t",
        "resistance",
        "k_e",
        "standby_current",
        "viscous_friction",
        "coulomb_friction",
        "rotor_inertia",
        "torque_limit",
        "speed_limit",
        "mass",
        "source",
        "role",
    }
    assert {f.name for f in dataclasses.fields(ActuatorSpec)} == {"name", *keys}
    shipped = tomllib.loads(SHIPPED.read_text(encoding="utf-8"))
    for entry in shipped["actuators"].values():
        assert set(entry) == keys


def test_by_name_and_by_joint_name_the_valid_options(table):
    with pytest.raises(
        ActuatorError,
        match=r"name = 'elbow' is not accepted; accepted: .*one of left, right, joint1, joint2",
    ):
        table.by_name("elbow")
    with pytest.raises(
        ActuatorError,
        match=r"joint = 'wheel_fl_joint' is not accepted; accepted: .*one of left, right, joint1",
    ):
        table.by_joint("wheel_fl_joint")


# --- roles ------------------------------------------------------------------------------


def _without_roles(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.startswith("role =")) + "\n"


def test_shipped_roles(table):
    roles = {spec.name: spec.role for spec in table.actuators}
    assert roles == {
        "left": ROLE_DRIVE_LEFT,
        "right": ROLE_DRIVE_RIGHT,
        **{f"joint{i}": ROLE_ARM for i in range(1, 7)},
    }
    assert table.by_role(ROLE_DRIVE_LEFT) is table.by_name("left")
    assert table.by_role(ROLE_DRIVE_RIGHT) is table.by_name("right")
    assert ("drive-left", "drive-right", "arm") == ACTUATOR_ROLES == (*DRIVE_ROLES, ROLE_ARM)


@pytest.mark.parametrize("name", ["actuators.toml", "tiago_actuators.toml"])
def test_tables_without_roles_load_unchanged(tmp_path, name):
    """A table written before roles (no ``role`` key) gets them from ``joint``."""
    shipped = URDF_DIR / name
    path = tmp_path / name
    path.write_text(_without_roles(shipped.read_text(encoding="utf-8")), encoding="utf-8")
    assert "role =" not in path.read_text(encoding="utf-8")
    assert load_actuator_table(path) == load_actuator_table(shipped)


def test_default_role_follows_the_joint():
    assert default_role("left") == ROLE_DRIVE_LEFT
    assert default_role("right") == ROLE_DRIVE_RIGHT
    assert default_role("joint1") == ROLE_ARM
    assert default_role("left_track") == ROLE_ARM  # a new label needs its role written


def test_roles_are_validated_on_construction(table):
    spec = table.by_name("left")
    assert dataclasses.replace(spec, role=None).role == ROLE_DRIVE_LEFT
    relabelled = dataclasses.replace(spec, joint="left_track")
    assert relabelled.role == ROLE_DRIVE_LEFT  # an explicit role stays
    with pytest.raises(
        ActuatorError,
        match=r"actuator 'left': role = 'side' is not accepted; "
        r"accepted: one of drive-left, drive-right, arm",
    ):
        dataclasses.replace(spec, role="side")
    twin = dataclasses.replace(table.by_name("right"), role=ROLE_DRIVE_LEFT)
    actuators = tuple(twin if a.name == "right" else a for a in table.actuators)
    with pytest.raises(ActuatorError, match=r"actuators left, right all have role 'drive-left'"):
        dataclasses.replace(table, actuators=actuators)


def test_by_role_names_the_roles(table):
    arm_only = dataclasses.replace(
        table, actuators=tuple(a for a in table.actuators if a.role == ROLE_ARM)
    )
    with pytest.raises(
        ActuatorError, match=r"role = 'drive-left' is not accepted; .*\(joint1: arm, "
    ):
        arm_only.by_role(ROLE_DRIVE_LEFT)
    with pytest.raises(ActuatorError, match=r"role = 'arm' is not accepted; .*drive-left"):
        table.by_role(ROLE_ARM)


def test_spec_and_table_validate_on_construction(table):
    spec = table.by_name("joint1")
    with pytest.raises(
        ActuatorError, match=r"actuator 'joint1': k_t = -1\.0 is not accepted; accepted: .*> 0"
    ):
        dataclasses.replace(spec, k_t=-1.0)
    with pytest.raises(ActuatorError, match=r"rotor_inertia = 'big' is not accepted; .* >= 0"):
        dataclasses.replace(spec, rotor_inertia="big")
    with pytest.raises(
        ActuatorError, match=r"drive_efficiency = 1\.2 is not accepted; accepted: .*\(0, 1\]"
    ):
        dataclasses.replace(table, drive_efficiency=1.2)
    with pytest.raises(ActuatorError, match=r"two actuators have name 'joint1'"):
        dataclasses.replace(table, actuators=(spec, spec))
    with pytest.raises(ActuatorError, match=r"accepted: a non-empty sequence of ActuatorSpec"):
        dataclasses.replace(table, actuators=())
    assert issubclass(ActuatorError, MmqpError)


# --- every error message of the loader --------------------------------------------------


def _edit(text: str, section: str | None, key: str, new: str | None) -> str:
    """Replace (or, with ``new=None``, delete) the line ``key = ...`` of ``[section]``."""
    lines = text.splitlines()
    current = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("["):
            current = stripped.strip("[]")
        elif current == section and stripped.startswith(f"{key} ="):
            if new is None:
                del lines[i]
            else:
                lines[i] = new
            return "\n".join(lines) + "\n"
    raise AssertionError(f"no key {key} in [{section}]")


def _add(text: str, section: str, line: str) -> str:
    header = f"[{section}]\n"
    assert header in text
    return text.replace(header, header + line + "\n", 1)


def _drop_section(text: str, section: str) -> str:
    kept, current = [], None
    for line in text.splitlines():
        if line.strip().startswith("["):
            current = line.strip().strip("[]")
        if current != section:
            kept.append(line)
    return "\n".join(kept) + "\n"


BAD_TABLES = {
    "missing key": (
        lambda t: _edit(t, "actuators.joint3", "k_t", None),
        ["[actuators.joint3]", "missing key 'k_t'", "required keys: model, joint, gear_ratio"],
    ),
    "unknown key": (
        lambda t: _add(t, "actuators.joint3", "kt = 5.8"),
        ["[actuators.joint3]", "key 'kt' is not accepted", "accepted: model, joint"],
    ),
    "unknown top-level key": (
        lambda t: "voltage = 29.0\n" + t,
        ["key 'voltage' is not accepted", "accepted: actuators, bus_voltage, drive, platform"],
    ),
    "missing table": (
        lambda t: _drop_section(t, "drive"),
        ["missing key 'drive'", "required keys"],
    ),
    "table of the wrong type": (
        lambda t: _drop_section(t, "drive").replace("bus_voltage", "drive = 0.9\nbus_voltage"),
        ["drive = 0.9 is not accepted", "accepted: a table [drive]"],
    ),
    "wrong type string": (
        lambda t: _edit(t, "actuators.joint3", "k_t", 'k_t = "fast"'),
        ["[actuators.joint3] k_t = 'fast' is not accepted", "accepted: a number > 0 [N·m/A]"],
    ),
    "wrong type bool": (
        lambda t: _edit(t, "actuators.joint5", "k_e", "k_e = true"),
        ["[actuators.joint5] k_e = True is not accepted", "accepted: a number > 0"],
    ),
    "wrong type model": (
        lambda t: _edit(t, "actuators.left", "model", "model = 42"),
        ["[actuators.left] model = 42 is not accepted", "accepted: a non-empty string"],
    ),
    "empty model": (
        lambda t: _edit(t, "actuators.left", "model", 'model = ""'),
        ["[actuators.left] model = '' is not accepted", "accepted: a non-empty string"],
    ),
    "zero k_t": (
        lambda t: _edit(t, "actuators.joint1", "k_t", "k_t = 0.0"),
        ["[actuators.joint1] k_t = 0.0 is not accepted", "accepted: a number > 0"],
    ),
    "negative k_t": (
        lambda t: _edit(t, "actuators.joint1", "k_t", "k_t = -5.8"),
        ["[actuators.joint1] k_t = -5.8 is not accepted", "> 0 [N·m/A]"],
    ),
    "infinite k_t": (
        lambda t: _edit(t, "actuators.joint1", "k_t", "k_t = inf"),
        ["[actuators.joint1] k_t = inf is not accepted", "a number > 0"],
    ),
    "nan k_e": (
        lambda t: _edit(t, "actuators.joint2", "k_e", "k_e = nan"),
        ["[actuators.joint2] k_e = nan is not accepted", "> 0 [V·s/rad]"],
    ),
    "zero resistance": (
        lambda t: _edit(t, "actuators.joint6", "resistance", "resistance = 0.0"),
        ["[actuators.joint6] resistance = 0.0 is not accepted", "> 0 [Ω]"],
    ),
    "negative gear ratio": (
        lambda t: _edit(t, "actuators.right", "gear_ratio", "gear_ratio = -501.923"),
        ["[actuators.right] gear_ratio = -501.923 is not accepted", "> 0"],
    ),
    "zero torque limit": (
        lambda t: _edit(t, "actuators.joint4", "torque_limit", "torque_limit = 0.0"),
        ["[actuators.joint4] torque_limit = 0.0 is not accepted", "> 0 [N·m]"],
    ),
    "negative speed limit": (
        lambda t: _edit(t, "actuators.joint4", "speed_limit", "speed_limit = -4.2"),
        ["[actuators.joint4] speed_limit = -4.2 is not accepted", "> 0 [rad/s]"],
    ),
    "zero bus voltage": (
        lambda t: _edit(t, None, "bus_voltage", "bus_voltage = 0.0"),
        ["bus_voltage = 0.0 is not accepted", "accepted: a number > 0 [V]"],
    ),
    "bus voltage as text": (
        lambda t: _edit(t, None, "bus_voltage", 'bus_voltage = "29 V"'),
        ["bus_voltage = '29 V' is not accepted", "accepted: a number > 0 [V]"],
    ),
    "negative viscous friction": (
        lambda t: _edit(t, "actuators.joint2", "viscous_friction", "viscous_friction = -0.1"),
        ["[actuators.joint2] viscous_friction = -0.1 is not accepted", ">= 0 [N·m·s/rad]"],
    ),
    "negative coulomb friction": (
        lambda t: _edit(t, "actuators.joint2", "coulomb_friction", "coulomb_friction = -1.0"),
        ["[actuators.joint2] coulomb_friction = -1.0 is not accepted", ">= 0 [N·m]"],
    ),
    "negative rotor inertia": (
        lambda t: _edit(t, "actuators.joint5", "rotor_inertia", "rotor_inertia = -0.5"),
        ["[actuators.joint5] rotor_inertia = -0.5 is not accepted", ">= 0 [kg·m²]"],
    ),
    "negative standby current": (
        lambda t: _edit(t, "actuators.left", "standby_current", "standby_current = -0.08"),
        ["[actuators.left] standby_current = -0.08 is not accepted", ">= 0 [A]"],
    ),
    "negative mass": (
        lambda t: _edit(t, "actuators.left", "mass", "mass = -0.855"),
        ["[actuators.left] mass = -0.855 is not accepted", ">= 0 [kg]"],
    ),
    "zero efficiency": (
        lambda t: _edit(t, "drive", "efficiency", "efficiency = 0.0"),
        ["[drive] efficiency = 0.0 is not accepted", "accepted: a number in (0, 1]"],
    ),
    "efficiency above one": (
        lambda t: _edit(t, "drive", "efficiency", "efficiency = 1.5"),
        ["[drive] efficiency = 1.5 is not accepted", "accepted: a number in (0, 1]"],
    ),
    "negative electronics power": (
        lambda t: _edit(t, "drive", "electronics_power", "electronics_power = -5.0"),
        ["[drive] electronics_power = -5.0 is not accepted", ">= 0 [W]"],
    ),
    "zero chain ratio": (
        lambda t: _edit(t, "platform", "chain_ratio", "chain_ratio = 0"),
        ["[platform] chain_ratio = 0 is not accepted", "> 0"],
    ),
    "negative lateral friction": (
        lambda t: _edit(t, "platform", "lateral_friction", "lateral_friction = -0.6"),
        ["[platform] lateral_friction = -0.6 is not accepted", ">= 0"],
    ),
    "platform without source": (
        lambda t: _edit(t, "platform", "source", None),
        ["[platform]", "missing key 'source'"],
    ),
    "two actuators on one joint": (
        lambda t: _edit(t, "actuators.joint4", "joint", 'joint = "joint3"'),
        [
            "[actuators.joint4] joint = 'joint3' is not accepted",
            "accepted: a joint no other actuator drives ([actuators.joint3] does)",
        ],
    ),
    "no actuators": (
        lambda t: t.split("# --- platform motors")[0] + "[actuators]\n",
        ["[actuators] is empty", "one [actuators.<name>] table per motor"],
    ),
    "unknown role": (
        lambda t: _edit(t, "actuators.joint2", "role", 'role = "wheel"'),
        [
            "[actuators.joint2] role = 'wheel' is not accepted",
            "accepted: one of drive-left, drive-right, arm",
        ],
    ),
    "role of the wrong type": (
        lambda t: _edit(t, "actuators.left", "role", "role = 1"),
        ["[actuators.left] role = 1 is not accepted", "accepted: one of drive-left"],
    ),
    "two left drive motors": (
        lambda t: _edit(t, "actuators.joint1", "role", 'role = "drive-left"'),
        [
            "[actuators.joint1] role = 'drive-left' is not accepted",
            "each drive role once ([actuators.left] has it)",
        ],
    ),
    "malformed TOML": (
        lambda t: t + "\n[broken\n",
        ["is not valid TOML"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_TABLES))
def test_error_messages_name_file_key_value_and_accepted(tmp_path, case):
    mutate, fragments = BAD_TABLES[case]
    path = tmp_path / "bad_actuators.toml"
    path.write_text(mutate(SHIPPED.read_text(encoding="utf-8")), encoding="utf-8")
    with pytest.raises(ActuatorError) as info:
        load_actuator_table(path)
    message = str(info.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(ActuatorError) as info:
        load_actuator_table(path)
    message = str(info.value)
    assert str(path) in message
    assert "does not exist" in message
    assert "the path of a TOML file, or None for the shipped table" in message


def test_directory_is_not_a_table(tmp_path):
    with pytest.raises(ActuatorError, match="is not a file"):
        load_actuator_table(tmp_path)


def test_not_utf8(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"bus_voltage = \xff\xfe\n")
    with pytest.raises(ActuatorError) as info:
        load_actuator_table(path)
    assert str(path) in str(info.value)
    assert "is not UTF-8 text" in str(info.value)
