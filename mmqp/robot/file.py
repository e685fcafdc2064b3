"""Robot files: a ``robot.toml`` beside a URDF, read into a :class:`~mmqp.robot.RobotSpec`.

Layout (docs/own-robot.md explains each key)::

    name = "ur5_skid"                    # optional (default: the file's stem)
    urdf = "ur5.urdf"                    # relative to this file, or "example-robot-data:
                                         # robots/ur_description/urdf/ur5_robot.urdf"
    ee_frame = "tool0"
    arm_joints = ["shoulder_pan_joint", ...]
    locked_joints = { finger_joint = 0.0 }   # optional, [rad or m]
    actuators = "estimated"              # or an actuator table file (relative); optional
    package_dirs = ["meshes"]            # optional, relative: where package:// meshes are

    [mount]                              # optional: the arm's root on the base frame
    xyz = [0.1, 0.0, 0.45]               # [m]
    rpy = [0.0, 0.0, 0.0]                # [rad]

    [base]
    kind = "skid-steer"                  # or "unicycle" (kinematic: speed_limit, turn_rate_limit)
    wheel_radius = 0.1                   # [m]
    track = 0.45                         # [m]
    chain_ratio = 1.0                    # wheel speed / drive motor output speed
    speed_limit = 0.7                    # [m/s]
    wheelbase = 0.4                      # optional [m]
    left_wheels = []                     # optional: wheel joints of the URDF
    right_wheels = []

    [base.chassis]                       # optional: the platform's lumped body
    mass = 40.0                          # [kg]
    size = [0.6, 0.45, 0.25]             # [m] box length, width, height (bottom at the axle)

Every key is checked; an unknown key is refused. Errors are
:class:`~mmqp.errors.RobotModelError` with one line naming the file, the key,
the bad value and what is accepted.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from ..checks import check_choice, check_number, check_string, reject
from ..errors import RobotModelError
from .model import ESTIMATED
from .robot import Robot, load_robot
from .spec import RobotSpec, _example_robot_data_dir
from .urdf_mount import Chassis

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "BASE_KINDS",
    "EXAMPLE_ROBOT_DATA",
    "is_robot_file",
    "open_robot",
    "parse_robot_file",
    "read_robot_file",
    "robot_from_meta",
    "robot_meta",
]

#: Prefix of a ``urdf`` value naming a file of the installed example-robot-data.
EXAMPLE_ROBOT_DATA = "example-robot-data:"

#: The base kinds a robot file accepts.
BASE_KINDS = ("skid-steer", "unicycle")

_TOP_KEYS = (
    "name", "urdf", "ee_frame", "arm_joints", "locked_joints", "actuators", "package_dirs",
    "mount", "base",
)  # fmt: skip
_REQUIRED = ("urdf", "ee_frame", "arm_joints", "base")
_MOUNT_KEYS = ("xyz", "rpy")
_SKID_KEYS = (
    "kind", "wheel_radius", "track", "chain_ratio", "speed_limit", "wheelbase", "left_wheels",
    "right_wheels", "chassis",
)  # fmt: skip
_SKID_REQUIRED = ("wheel_radius", "track", "chain_ratio", "speed_limit")
_UNICYCLE_KEYS = ("kind", "speed_limit", "turn_rate_limit", "chassis")
_CHASSIS_KEYS = ("mass", "size")


def is_robot_file(name: str) -> bool:
    """Whether a ``--robot`` value names a robot file rather than a registered robot."""
    return name.endswith(".toml")


def _keys(
    table: dict[str, Any], accepted: tuple[str, ...], required: tuple[str, ...], where: str
) -> None:
    for key in table:
        if key not in accepted:
            raise RobotModelError(
                f"{where}key {key!r} is not accepted; accepted: {', '.join(accepted)}"
            )
    for key in required:
        if key not in table:
            raise RobotModelError(f"{where}key {key!r} is missing; it is required")


def _names(value: Any, key: str, where: str) -> tuple[str, ...]:
    accepted = "a list of joint names"
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise reject(key, value, accepted, error=RobotModelError, where=where)
    return tuple(value)


def _triple(
    value: Any, key: str, where: str, unit: str, positive: bool = False
) -> tuple[float, float, float]:
    accepted = f"3 {'numbers > 0' if positive else 'numbers'} [{unit}]"
    if not isinstance(value, list) or len(value) != 3:
        raise reject(key, value, accepted, error=RobotModelError, where=where)
    low = 0.0 if positive else None
    try:
        x, y, z = (
            check_number(key, v, low, low_open=positive, error=RobotModelError, where=where)
            for v in value
        )
    except RobotModelError:
        raise reject(key, value, accepted, error=RobotModelError, where=where) from None
    return x, y, z


def _positive(table: dict[str, Any], key: str, unit: str, where: str) -> float:
    return check_number(
        key, table[key], 0.0, low_open=True, unit=unit, error=RobotModelError, where=where
    )


def _resolve(value: str, base_dir: Path, key: str, where: str) -> Path:
    if value.startswith(EXAMPLE_ROBOT_DATA):
        return _example_robot_data_dir() / value[len(EXAMPLE_ROBOT_DATA) :]
    path = Path(value)
    return path if path.is_absolute() else base_dir / path


def _chassis(base: dict[str, Any], wheel_radius: float, origin: str) -> Chassis | None:
    if "chassis" not in base:
        return None
    where = f"{origin}: [base.chassis] "
    raw = base["chassis"]
    if not isinstance(raw, dict):
        raise reject("chassis", raw, "a table [base.chassis]", error=RobotModelError, where=where)
    _keys(raw, _CHASSIS_KEYS, _CHASSIS_KEYS, where)
    size = _triple(raw["size"], "size", where, "m", positive=True)
    return Chassis(_positive(raw, "mass", "kg", where), size, wheel_radius + size[2] / 2.0)


def _base(base: Any, origin: str) -> dict[str, Any]:
    """The RobotSpec fields the [base] table sets."""
    where = f"{origin}: [base] "
    if not isinstance(base, dict):
        raise reject("base", base, "a table [base]", error=RobotModelError, where=f"{origin}: ")
    if "kind" not in base:
        raise RobotModelError(
            f"{where}key 'kind' is missing; it is required ({', '.join(BASE_KINDS)})"
        )
    kind = check_choice("kind", base["kind"], BASE_KINDS, error=RobotModelError, where=where)
    if kind == "unicycle":
        _keys(base, _UNICYCLE_KEYS, ("speed_limit", "turn_rate_limit"), where)
        limits = (_positive(base, "speed_limit", "m/s", where),
                  _positive(base, "turn_rate_limit", "rad/s", where))  # fmt: skip
        return {"base_limits": limits, "chassis": _chassis(base, 0.0, origin)}
    _keys(base, _SKID_KEYS, _SKID_REQUIRED, where)
    radius = _positive(base, "wheel_radius", "m", where)
    fields: dict[str, Any] = {
        "wheel_radius": radius,
        "track": _positive(base, "track", "m", where),
        "chain_ratio": _positive(base, "chain_ratio", "-", where),
        "wheel_speed_limit": _positive(base, "speed_limit", "m/s", where) / radius,
        "chassis": _chassis(base, radius, origin),
    }
    if "wheelbase" in base:
        fields["wheelbase"] = _positive(base, "wheelbase", "m", where)
    for key in ("left_wheels", "right_wheels"):
        if key in base:
            fields[key] = _names(base[key], key, where)
    return fields


def _mount(raw: Any, origin: str) -> tuple[float, ...]:
    where = f"{origin}: [mount] "
    if not isinstance(raw, dict):
        raise reject("mount", raw, "a table [mount]", error=RobotModelError, where=f"{origin}: ")
    _keys(raw, _MOUNT_KEYS, (), where)
    xyz = _triple(raw.get("xyz", [0.0, 0.0, 0.0]), "xyz", where, "m")
    rpy = _triple(raw.get("rpy", [0.0, 0.0, 0.0]), "rpy", where, "rad")
    return xyz + rpy


def _locked(raw: Any, origin: str) -> tuple[tuple[str, float], ...]:
    where = f"{origin}: "
    if not isinstance(raw, dict):
        accepted = "a table of joint = value [rad or m]"
        raise reject("locked_joints", raw, accepted, error=RobotModelError, where=where)
    return tuple(
        (name, check_number(f"locked_joints.{name}", value, error=RobotModelError, where=where))
        for name, value in raw.items()
    )


def parse_robot_file(
    text: str, origin: str, base_dir: str | os.PathLike[str], urdf_text: str | None = None
) -> RobotSpec:
    """Read a robot file's text into a :class:`RobotSpec` (see the module for the layout).

    Args:
        text: The TOML text.
        origin: The file's name, for messages.
        base_dir: Folder that relative paths (urdf, actuators, package_dirs) are resolved in.
        urdf_text: The URDF's XML to use instead of reading the file (a reopened Run).

    Raises:
        RobotModelError: Malformed TOML, an unknown or missing key, or a bad value.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotModelError(f"{origin}: is not valid TOML: {exc}") from exc
    where = f"{origin}: "
    _keys(data, _TOP_KEYS, _REQUIRED, where)
    folder = Path(base_dir)
    urdf_value = check_string(
        "urdf", data["urdf"], "a URDF file name", error=RobotModelError, where=where
    )
    urdf = _resolve(urdf_value, folder, "urdf", where)
    if urdf_text is None and not urdf.is_file():
        accepted = f"a URDF file (relative to {folder}) or {EXAMPLE_ROBOT_DATA}<path>"
        raise reject("urdf", urdf_value, accepted, error=RobotModelError, where=where)
    fields: dict[str, Any] = _base(data["base"], origin)
    unicycle = "base_limits" in fields
    actuators = data.get("actuators", None if unicycle else ESTIMATED)
    if actuators is not None:
        if unicycle:
            accepted = "no actuators for a unicycle base (it runs on the kinematic plant only)"
            raise reject("actuators", actuators, accepted, error=RobotModelError, where=where)
        actuators = check_string("actuators", actuators, f"{ESTIMATED!r} or an actuator table file",
                                 error=RobotModelError, where=where)  # fmt: skip
        if actuators != ESTIMATED:
            table = _resolve(actuators, folder, "actuators", where)
            if not table.is_file() and urdf_text is None:
                accepted = f"{ESTIMATED!r} or an actuator table file (relative to {folder})"
                raise reject("actuators", actuators, accepted, error=RobotModelError, where=where)
            actuators = str(table)
    package_dirs = [str(urdf.parent), str(urdf.parent.parent)]
    if urdf_value.startswith(EXAMPLE_ROBOT_DATA):
        package_dirs.append(str(_example_robot_data_dir().parent))
    if "package_dirs" in data:
        extra = _names(data["package_dirs"], "package_dirs", where)
        package_dirs += [str(_resolve(p, folder, "package_dirs", where)) for p in extra]
    name = data.get("name", Path(origin).stem)
    return RobotSpec(
        name=check_string("name", name, error=RobotModelError, where=where),
        urdf=str(urdf),
        ee_frame=check_string(
            "ee_frame", data["ee_frame"], "a frame name", error=RobotModelError, where=where
        ),
        arm_joints=_names(data["arm_joints"], "arm_joints", where),
        locked_joints=_locked(data.get("locked_joints", {}), origin),
        package_dirs=tuple(package_dirs),
        actuator_table=actuators,
        mount=_mount(data.get("mount", {}), origin),
        urdf_text=urdf_text,
        robot_file=text,
        **fields,
    )  # fmt: skip


def read_robot_file(path: str | os.PathLike[str]) -> RobotSpec:
    """Read the robot file at ``path`` (relative paths inside resolve beside it).

    Raises:
        RobotModelError: The file is missing or unreadable, or :func:`parse_robot_file` fails.
    """
    file = Path(os.fspath(path))
    if not file.is_file():
        raise RobotModelError(
            f"robot file {str(file)!r} does not exist; accepted: a robot name "
            "(`mmqp robots`) or the path of a robot.toml"
        )
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"robot file {str(file)!r} cannot be read: {exc}") from exc
    return parse_robot_file(text, str(file), file.resolve().parent)


def open_robot(robot: str | RobotSpec) -> Robot:
    """Load a robot by registered name, from a robot file (``*.toml``), or from a spec.

    Raises:
        RobotModelError: An unknown name, a bad robot file, or a model that cannot be built.
    """
    if isinstance(robot, str) and is_robot_file(robot):
        return Robot(read_robot_file(robot))
    return load_robot(robot)


def robot_meta(robot: Robot) -> dict[str, Any]:
    """What a Run stores to reopen ``robot`` anywhere: a robot file's text and its URDF's.

    Returns:
        ``{}`` for a robot without a robot file (a registered name reopens it), else
        ``robot_file`` (the TOML text), ``robot_file_dir`` (its folder) and
        ``urdf_text`` (the URDF's XML as the file holds it, before the mount); with
        estimated actuators also ``actuator_ranges`` (constant -> [low, high]).
    """
    spec = robot.spec
    if spec.robot_file is None:
        return {}
    raw = spec.urdf_text
    if raw is None:
        raw = Path(spec.urdf).read_text(encoding="utf-8")
    meta: dict[str, Any] = {
        "robot_file": spec.robot_file,
        "robot_file_dir": str(Path(spec.urdf).parent),
        "urdf_text": raw,
    }
    if spec.actuator_table == ESTIMATED and spec.wheeled:
        from .actuator_estimate import estimate_actuators  # only robots without a table

        ranges = estimate_actuators(robot).ranges
        meta["actuator_ranges"] = {key: list(pair) for key, pair in ranges.items()}
    return meta


def robot_from_meta(meta: dict[str, Any], fallback: str = "paper") -> Robot:
    """Reopen the robot of a Run from its metadata (stored robot file, else its name).

    Args:
        meta: ``Run.meta``.
        fallback: Name used when the metadata names no robot.

    Raises:
        RobotModelError: The stored robot file or URDF no longer builds a model.
    """
    text, urdf_text = meta.get("robot_file"), meta.get("urdf_text")
    if isinstance(text, str) and isinstance(urdf_text, str):
        folder = str(meta.get("robot_file_dir", "."))
        origin = f"the robot file stored in the Run ({meta.get('robot', '?')})"
        return Robot(parse_robot_file(text, origin, folder, urdf_text=urdf_text))
    return load_robot(str(meta.get("robot", fallback)))
