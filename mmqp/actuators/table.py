"""The actuator table: servo constants for the energy meter and the plant.

The table is a TOML file (the shipped one is ``urdf/actuators.toml``, installed as the
package resource ``mmqp.urdf/actuators.toml``) with this layout::

    bus_voltage = 29.0                 # [V] (an optional top-level source = "..." says why)

    [drive]
    efficiency = 0.9                   # servo electronics efficiency, in (0, 1]
    electronics_power = 20.0           # [W] computer, boards; drawn whenever the robot is on
    source = "..."                     # where the figures come from (any table may say)

    [platform]
    chain_ratio = 1.75                 # wheel speed / motor output speed
    wheel_radius = 0.10                # [m]
    track = 0.45                       # [m] between left and right wheel centres
    wheelbase = 0.40                   # [m] between front and rear wheel centres
    rolling_resistance = 0.02          # rolling-resistance coefficient
    lateral_friction = 0.6             # lateral (sliding) friction coefficient

    [actuators.<name>]                 # one table per motor
    model = "H54-200-S500-R"
    role = "arm"                       # optional: "drive-left", "drive-right" or "arm"
    joint = "joint1"                   # the URDF joint it drives (role "arm")
    gear_ratio = 501.923
    k_t = 5.843                        # ... every key of ActuatorSpec, see there
    source = "..."

    [estimated]                        # optional: constants no source gives (.estimates)
    "drive.efficiency" = { range = [0.80, 0.95], reason = "..." }

Roles. Each actuator has a role (:data:`ACTUATOR_ROLES`): ``"drive-left"`` and
``"drive-right"`` are the platform's side motors (one of each; each drives the wheels of
its side through the chain), ``"arm"`` a motor turning the URDF joint ``joint`` 1:1.
A side motor's ``joint`` is only its label (``"left"``, ...). The key ``role`` may be
left out: it then follows from ``joint`` (:func:`default_role`: ``"left"`` → ``"drive-left"``,
``"right"`` → ``"drive-right"``, anything else → ``"arm"``), so older tables load unchanged.
The plant, the energy weighting and the acceleration limits find the side motors by
role, never by name.

Every figure is referred to the output shaft, after the servo's gearbox. The electrical
model they parameterise (steady state) is ``i = (tau + b*w + tau_c) / k_t`` and
``u = R*i + k_e*w``; see :class:`ActuatorSpec`.
"""

from __future__ import annotations

import importlib.resources
import os
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..checks import check_choice, check_number, check_string, one_of, reject
from ..errors import ActuatorError
from .estimates import Estimate, parse_estimates

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "ACTUATOR_ROLES",
    "DRIVE_ROLES",
    "ROLE_ARM",
    "ROLE_DRIVE_LEFT",
    "ROLE_DRIVE_RIGHT",
    "ActuatorSpec",
    "ActuatorTable",
    "default_role",
    "load_actuator_table",
]

#: Role of the platform's left side motor.
ROLE_DRIVE_LEFT = "drive-left"

#: Role of the platform's right side motor.
ROLE_DRIVE_RIGHT = "drive-right"

#: Role of a motor that turns one arm joint.
ROLE_ARM = "arm"

#: The platform's side motors' roles, left then right (one actuator each at most).
DRIVE_ROLES = (ROLE_DRIVE_LEFT, ROLE_DRIVE_RIGHT)

#: Every role an actuator may have.
ACTUATOR_ROLES = (*DRIVE_ROLES, ROLE_ARM)

#: ``joint`` values that imply a drive role when ``role`` is left out (the old layout).
_LEGACY_SIDES = {"left": ROLE_DRIVE_LEFT, "right": ROLE_DRIVE_RIGHT}

#: rule -> the range check_number applies (low, high, low_open).
_RULES: dict[str, tuple[float, float | None, bool]] = {
    "positive": (0.0, None, True),
    "non_negative": (0.0, None, False),
    "efficiency": (0.0, 1.0, True),
}

# key -> (rule, unit); rule is "positive" or "non_negative".
_SPEC_NUMBERS: dict[str, tuple[str, str]] = {
    "gear_ratio": ("positive", "[-]"),
    "k_t": ("positive", "[N·m/A]"),
    "resistance": ("positive", "[Ω]"),
    "k_e": ("positive", "[V·s/rad]"),
    "standby_current": ("non_negative", "[A]"),
    "viscous_friction": ("non_negative", "[N·m·s/rad]"),
    "coulomb_friction": ("non_negative", "[N·m]"),
    "rotor_inertia": ("non_negative", "[kg·m²]"),
    "torque_limit": ("positive", "[N·m]"),
    "speed_limit": ("positive", "[rad/s]"),
    "mass": ("non_negative", "[kg]"),
}
_SPEC_STRINGS = ("model", "joint", "source")
_SPEC_OPTIONAL = ("role",)

_PLATFORM_NUMBERS: dict[str, tuple[str, str]] = {
    "chain_ratio": ("positive", "[-]"),
    "wheel_radius": ("positive", "[m]"),
    "track": ("positive", "[m]"),
    "wheelbase": ("positive", "[m]"),
    "rolling_resistance": ("non_negative", "[-]"),
    "lateral_friction": ("non_negative", "[-]"),
}

_TOP_KEYS = ("actuators", "bus_voltage", "drive", "platform", "source", "estimated")
_TOP_OPTIONAL = ("source", "estimated")
_DRIVE_KEYS = ("efficiency", "electronics_power", "source")
_PLATFORM_KEYS = (*_PLATFORM_NUMBERS, "source")
_SPEC_KEYS = ("model", "joint", *_SPEC_NUMBERS, "source", *_SPEC_OPTIONAL)


def _prefix(where: str) -> str:
    """The message prefix of a place: ``"file: [drive] "`` or ``"actuator 'left': "``."""
    return f"{where} " if where.endswith("]") else f"{where}: "


def _check_number(value: Any, key: str, rule: str, unit: str, where: str) -> float:
    """Return ``value`` as a float, or raise naming ``where``, the key, the value and the rule.

    Args:
        value: The raw value (from TOML or a constructor).
        key: Its key, for the message.
        rule: ``"positive"``, ``"non_negative"`` or ``"efficiency"`` (in (0, 1]).
        unit: Its unit (``"[V]"``), for the message.
        where: The file and table (or the object) holding it, for the message.

    Returns:
        The value as a float.

    Raises:
        ActuatorError: If the value is not a finite real number or breaks the rule.
    """
    low, high, low_open = _RULES[rule]
    return check_number(
        key,
        value,
        low,
        high,
        low_open=low_open,
        unit=unit.strip("[]"),
        error=ActuatorError,
        where=_prefix(where),
    )


def _check_string(value: Any, key: str, where: str, *, allow_empty: bool = True) -> str:
    """Return ``value`` if it is a string (non-blank unless ``allow_empty``), or raise."""
    if allow_empty:
        if not isinstance(value, str):
            raise reject(key, value, "a string", error=ActuatorError, where=_prefix(where))
        return value
    if isinstance(value, str) and not value.strip():
        raise reject(key, value, "a non-empty string", error=ActuatorError, where=_prefix(where))
    return check_string(key, value, error=ActuatorError, where=_prefix(where))


def default_role(joint: str) -> str:
    """Return the role an actuator has when its table gives none: from its ``joint``.

    Args:
        joint: The actuator's ``joint``.

    Returns:
        ``"drive-left"`` for ``"left"``, ``"drive-right"`` for ``"right"``, else ``"arm"``.
    """
    return _LEGACY_SIDES.get(joint, ROLE_ARM)


def _check_role(value: Any, where: str) -> str:
    return check_choice("role", value, ACTUATOR_ROLES, error=ActuatorError, where=_prefix(where))


@dataclass(frozen=True)
class ActuatorSpec:
    """One servo, all figures referred to its output shaft (after the gearbox).

    Steady-state electrical model (the energy meter adds inertia and the bus limit)::

        i = (tau + viscous_friction*w + coulomb_friction*sign(w)) / k_t      [A]
        u = resistance*i + k_e*w                                             [V]

    Attributes:
        name: Key of the actuator in the table (``"left"``, ``"joint1"``, ...).
        model: Servo model, e.g. ``"H54-200-S500-R"``.
        joint: For role ``"arm"`` the URDF joint it drives; for a drive role the label
            of its platform side (``"left"``, ``"left_track"``, ...).
        gear_ratio: Servo gearbox reduction, motor speed / output speed [-].
        k_t: Torque constant at the output shaft [N·m/A].
        resistance: Winding (terminal) resistance [Ω].
        k_e: Back-EMF constant at the output shaft [V·s/rad].
        standby_current: Current drawn with the motor idle, at the bus [A].
        viscous_friction: Viscous friction coefficient at the output [N·m·s/rad].
        coulomb_friction: Coulomb friction torque at the output [N·m].
        rotor_inertia: Rotor inertia reflected to the output, J_rotor·gear_ratio² [kg·m²].
        torque_limit: Largest output torque the servo is allowed to apply [N·m].
        speed_limit: Largest output speed at the table's bus voltage [rad/s].
        mass: Mass of the servo [kg].
        source: Where each figure comes from, and how derived ones were derived.
        role: One of :data:`ACTUATOR_ROLES`; None (the default) for
            :func:`default_role` of ``joint``. Always a role after construction.

    Raises:
        ActuatorError: On construction, if a figure is not a finite number, or is not
            positive (gear ratio, k_t, resistance, k_e, limits) or is negative (friction,
            inertia, standby current, mass), a name is empty, or the role is not one of
            :data:`ACTUATOR_ROLES`.
    """

    name: str
    model: str
    joint: str
    gear_ratio: float
    k_t: float
    resistance: float
    k_e: float
    standby_current: float
    viscous_friction: float
    coulomb_friction: float
    rotor_inertia: float
    torque_limit: float
    speed_limit: float
    mass: float
    source: str = ""
    role: str | None = None

    def __post_init__(self) -> None:
        where = f"actuator {self.name!r}"
        _check_string(self.name, "name", "actuator", allow_empty=False)
        _check_string(self.model, "model", where, allow_empty=False)
        _check_string(self.joint, "joint", where, allow_empty=False)
        _check_string(self.source, "source", where)
        role = default_role(self.joint) if self.role is None else self.role
        object.__setattr__(self, "role", _check_role(role, where))
        for key, (rule, unit) in _SPEC_NUMBERS.items():
            object.__setattr__(self, key, _check_number(getattr(self, key), key, rule, unit, where))

    def stall_torque(self, voltage: float) -> float:
        """Output torque at zero speed with ``voltage`` across the winding.

        Args:
            voltage: Motor voltage [V].

        Returns:
            ``k_t·voltage/resistance − coulomb_friction`` [N·m] (the model's value; the
            servo's own current limit usually stops it well below).
        """
        return self.k_t * voltage / self.resistance - self.coulomb_friction

    def no_load_speed(self, voltage: float) -> float:
        """Output speed with no load and ``voltage`` across the winding.

        Args:
            voltage: Motor voltage [V].

        Returns:
            The steady speed at which the friction current balances the back-EMF [rad/s]:
            ``(voltage − R·tau_c/k_t) / (k_e + R·b/k_t)``.
        """
        r_over_kt = self.resistance / self.k_t
        return (voltage - r_over_kt * self.coulomb_friction) / (
            self.k_e + r_over_kt * self.viscous_friction
        )


@dataclass(frozen=True)
class ActuatorTable:
    """All the robot's servos, the bus they share, and the platform's drive constants.

    Attributes:
        bus_voltage: Battery bus voltage [V].
        drive_efficiency: Servo electronics efficiency, in (0, 1] [-].
        electronics_power: Power drawn by the computer and boards whenever on [W].
        actuators: The servos, in table order.
        chain_ratio: Platform chain ratio, wheel speed / motor output speed [-].
        wheel_radius: Platform wheel radius [m].
        track: Distance between left and right wheel centres [m].
        wheelbase: Distance between front and rear wheel centres [m].
        rolling_resistance: Rolling-resistance coefficient of the wheels [-].
        lateral_friction: Lateral (sliding) friction coefficient of the wheels [-].
        drive_source: Where the drive figures come from.
        platform_source: Where the platform figures come from.
        estimated: Estimated from a URDF (:mod:`mmqp.robot.actuator_estimate`); summaries flag it.
        source: Where the bus voltage comes from.
        estimates: The estimated constants' ranges (:mod:`mmqp.actuators.estimates`); the others
            are sourced by their table's ``source``.

    Raises:
        ActuatorError: On construction, if a figure is out of range, there is no
            actuator, or two actuators share a name or a joint.
    """

    bus_voltage: float
    drive_efficiency: float
    electronics_power: float
    actuators: tuple[ActuatorSpec, ...]
    chain_ratio: float
    wheel_radius: float
    track: float
    wheelbase: float
    rolling_resistance: float
    lateral_friction: float
    drive_source: str = ""
    platform_source: str = ""
    estimated: bool = False
    source: str = ""
    estimates: tuple[Estimate, ...] = ()

    def __post_init__(self) -> None:
        where = "actuator table"
        checks = {
            "bus_voltage": ("positive", "[V]"),
            "drive_efficiency": ("efficiency", "[-]"),
            "electronics_power": ("non_negative", "[W]"),
            **_PLATFORM_NUMBERS,
        }
        for key, (rule, unit) in checks.items():
            object.__setattr__(self, key, _check_number(getattr(self, key), key, rule, unit, where))
        actuators = tuple(self.actuators)
        if not actuators or not all(isinstance(a, ActuatorSpec) for a in actuators):
            accepted = "a non-empty sequence of ActuatorSpec"
            raise reject(
                "actuators", self.actuators, accepted, error=ActuatorError, where=_prefix(where)
            )
        object.__setattr__(self, "actuators", actuators)
        for attr in ("name", "joint"):
            seen: set[str] = set()
            for spec in actuators:
                value = getattr(spec, attr)
                if value in seen:
                    raise ActuatorError(
                        f"{where}: two actuators have {attr} {value!r}; accepted: a "
                        f"distinct {attr} per actuator"
                    )
                seen.add(value)
        for role in DRIVE_ROLES:
            holders = [spec.name for spec in actuators if spec.role == role]
            if len(holders) > 1:
                raise ActuatorError(
                    f"{where}: actuators {', '.join(holders)} all have role {role!r}; "
                    "accepted: at most one actuator per drive role"
                )

    @property
    def names(self) -> tuple[str, ...]:
        """Actuator names, in table order."""
        return tuple(spec.name for spec in self.actuators)

    def constants(self) -> dict[str, tuple[float, str, str]]:
        """Return dotted name → (value, rule, unit) of every numeric constant, file order."""
        out = {
            "bus_voltage": (self.bus_voltage, "positive", "V"),
            "drive.efficiency": (self.drive_efficiency, "efficiency", "-"),
            "drive.electronics_power": (self.electronics_power, "non_negative", "W"),
        }
        for key, (rule, unit) in _PLATFORM_NUMBERS.items():
            out[f"platform.{key}"] = (getattr(self, key), rule, unit.strip("[]"))
        for spec in self.actuators:
            for key, (rule, unit) in _SPEC_NUMBERS.items():
                out[f"actuators.{spec.name}.{key}"] = (getattr(spec, key), rule, unit.strip("[]"))
        return out

    def by_name(self, name: str) -> ActuatorSpec:
        """The actuator called ``name``.

        Args:
            name: An actuator name, one of :attr:`names`.

        Returns:
            Its spec.

        Raises:
            ActuatorError: If no actuator has that name (the message lists the names).
        """
        for spec in self.actuators:
            if spec.name == name:
                return spec
        accepted = f"the name of an actuator of the table, {one_of(self.names)}"
        raise reject("name", name, accepted, error=ActuatorError)

    def by_role(self, role: str) -> ActuatorSpec:
        """The platform side motor of ``role``.

        Args:
            role: One of :data:`DRIVE_ROLES`.

        Returns:
            Its spec.

        Raises:
            ActuatorError: If ``role`` is not a drive role, or no actuator has it.
        """
        check_choice("role", role, DRIVE_ROLES, error=ActuatorError)
        for spec in self.actuators:
            if spec.role == role:
                return spec
        roles = ", ".join(f"{spec.name}: {spec.role}" for spec in self.actuators)
        accepted = f"a role an actuator of the table has ({roles})"
        raise reject("role", role, accepted, error=ActuatorError)

    def by_joint(self, joint: str) -> ActuatorSpec:
        """The actuator whose ``joint`` is ``joint`` (a URDF joint, or a side's label).

        Args:
            joint: The joint name.

        Returns:
            Its spec.

        Raises:
            ActuatorError: If no actuator drives that joint (the message lists the joints).
        """
        for spec in self.actuators:
            if spec.joint == joint:
                return spec
        joints = [spec.joint for spec in self.actuators]
        accepted = f"the joint of an actuator of the table, {one_of(joints)}"
        raise reject("joint", joint, accepted, error=ActuatorError)


def _require_table(parent: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    if key not in parent:
        raise ActuatorError(f"{where} is missing table [{key}]; it is required")
    value = parent[key]
    if not isinstance(value, dict):
        raise reject(key, value, f"a table [{key}]", error=ActuatorError, where=_prefix(where))
    return value


def _check_keys(
    table: dict[str, Any],
    accepted: tuple[str, ...],
    where: str,
    optional: tuple[str, ...] = (),
) -> None:
    for key in table:
        if key not in accepted:
            raise ActuatorError(
                f"{where}: key {key!r} is not accepted; accepted: {', '.join(accepted)}"
            )
    required = [key for key in accepted if key not in optional]
    for key in required:
        if key not in table:
            raise ActuatorError(
                f"{where} is missing key {key!r}; required keys: {', '.join(required)}"
            )


def _parse(data: dict[str, Any], origin: str) -> ActuatorTable:
    _check_keys(data, _TOP_KEYS, origin, optional=_TOP_OPTIONAL)
    bus_voltage = _check_number(data["bus_voltage"], "bus_voltage", "positive", "[V]", origin)

    drive_where = f"{origin}: [drive]"
    drive = _require_table(data, "drive", origin)
    _check_keys(drive, _DRIVE_KEYS, drive_where)
    efficiency = _check_number(drive["efficiency"], "efficiency", "efficiency", "[-]", drive_where)
    electronics = _check_number(
        drive["electronics_power"], "electronics_power", "non_negative", "[W]", drive_where
    )
    drive_source = _check_string(drive["source"], "source", drive_where)

    platform_where = f"{origin}: [platform]"
    platform = _require_table(data, "platform", origin)
    _check_keys(platform, _PLATFORM_KEYS, platform_where)
    plat: dict[str, Any] = {
        key: _check_number(platform[key], key, rule, unit, platform_where)
        for key, (rule, unit) in _PLATFORM_NUMBERS.items()
    }
    platform_source = _check_string(platform["source"], "source", platform_where)

    actuators = _parse_actuators(_require_table(data, "actuators", origin), origin)
    table = ActuatorTable(
        bus_voltage=bus_voltage,
        drive_efficiency=efficiency,
        electronics_power=electronics,
        actuators=actuators,
        drive_source=drive_source,
        platform_source=platform_source,
        source=_check_string(data.get("source", ""), "source", origin),
        **plat,
    )
    rules = {name: (value, rule) for name, (value, rule, _) in table.constants().items()}
    estimates = parse_estimates(data.get("estimated", {}), origin, rules)
    return replace(table, estimates=estimates)


def _parse_actuators(raw: dict[str, Any], origin: str) -> tuple[ActuatorSpec, ...]:
    """The [actuators.<name>] tables, in file order; joints and drive roles distinct."""
    if not raw:
        raise ActuatorError(
            f"{origin}: [actuators] is empty; accepted: one [actuators.<name>] table per motor"
        )
    specs = []
    joints: dict[str, str] = {}
    drive_roles: dict[str, str] = {}
    for name, entry in raw.items():
        spec = _parse_actuator(name, entry, origin)
        where = _prefix(f"{origin}: [actuators.{name}]")
        if spec.joint in joints:
            accepted = f"a joint no other actuator drives ([actuators.{joints[spec.joint]}] does)"
            raise reject("joint", spec.joint, accepted, error=ActuatorError, where=where)
        if spec.role in drive_roles:
            accepted = (
                f"{one_of(ACTUATOR_ROLES)}, each drive role once "
                f"([actuators.{drive_roles[spec.role]}] has it)"
            )
            raise reject("role", spec.role, accepted, error=ActuatorError, where=where)
        joints[spec.joint] = name
        if spec.role in DRIVE_ROLES:
            drive_roles[spec.role] = name
        specs.append(spec)
    return tuple(specs)


def _parse_actuator(name: str, entry: Any, origin: str) -> ActuatorSpec:
    """One [actuators.<name>] table, every value checked with the file and table named."""
    where = f"{origin}: [actuators.{name}]"
    if not isinstance(entry, dict):
        accepted = f"a table [actuators.{name}]"
        raise reject(
            f"actuators.{name}", entry, accepted, error=ActuatorError, where=_prefix(origin)
        )
    _check_keys(entry, _SPEC_KEYS, where, optional=_SPEC_OPTIONAL)
    values: dict[str, Any] = {
        key: _check_string(entry[key], key, where, allow_empty=key == "source")
        for key in _SPEC_STRINGS
    }
    values["role"] = _check_role(entry["role"], where) if "role" in entry else None
    for key, (rule, unit) in _SPEC_NUMBERS.items():
        values[key] = _check_number(entry[key], key, rule, unit, where)
    return ActuatorSpec(name=name, **values)


def load_actuator_table(path: str | os.PathLike[str] | None = None) -> ActuatorTable:
    """Read and validate an actuator table.

    Args:
        path: A TOML file laid out as described in this module's docstring, or ``None``
            for the shipped table of the paper's robot (``mmqp.urdf/actuators.toml``).

    Returns:
        The validated table.

    Raises:
        ActuatorError: If the file is missing or unreadable, is not valid TOML, misses
            a key or has an unknown one, or holds a value of the wrong type or outside
            its range. The message names the file, the table, the key, the bad value
            and what is accepted.
    """
    if path is None:
        resource = importlib.resources.files("mmqp.urdf").joinpath("actuators.toml")
        origin = str(resource)
        try:
            raw = resource.read_bytes()
        except OSError as exc:
            raise ActuatorError(
                f"the shipped actuator table {origin} cannot be read ({exc}); reinstall "
                "mmqp or pass the path of a TOML file"
            ) from exc
    else:
        file = Path(os.fspath(path))
        origin = str(file)
        if not file.is_file():
            raise ActuatorError(
                f"actuator table {origin} does not exist or is not a file; accepted: the "
                "path of a TOML file, or None for the shipped table"
            )
        try:
            raw = file.read_bytes()
        except OSError as exc:
            raise ActuatorError(f"actuator table {origin} cannot be read: {exc}") from exc
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ActuatorError(f"actuator table {origin} is not UTF-8 text: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ActuatorError(f"actuator table {origin} is not valid TOML: {exc}") from exc
    return _parse(data, origin)
