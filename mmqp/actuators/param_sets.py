"""Named parameter sets: values for an actuator table's estimated constants.

A parameter set changes only **estimated** constants (:mod:`mmqp.actuators.estimates`), each within
its stated range; sourced constants (datasheet, paper, derivation) never change. Sets:

``default``
    The table's own values (no change).
``paper-fit``
    The values fitted to the paper's Table 1 (``urdf/paper_fit.toml``, written by
    ``tools/fit_paper.py``; docs/energy.md describes the fit and its validation).
a file
    A TOML file laid out as ``urdf/paper_fit.toml``::

        [values]
        "drive.electronics_power" = 12.0
        "actuators.*.coulomb_friction" = 0.5     # a pattern: a position in its range

    A dotted constant name takes an absolute value; a pattern of the table's
    ``[estimated]`` entries (one containing ``*``) takes the **position** in each matched
    constant's range, 0 = low, 1 = high (so one number moves every actuator's constant by
    the same share of its own range).

The set applies to the dynamic plant and the energy meter (what the robot physically
is); the controller's model (energy weights, acceleration limits) keeps the table's
values, as a controller designed from the datasheet would.
"""

from __future__ import annotations

import importlib.resources
import os
import sys
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..checks import one_of, reject
from ..errors import ConfigError
from .estimates import Estimate
from .table import ActuatorTable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "DEFAULT_SET",
    "PAPER_FIT_SET",
    "PARAMETER_SETS",
    "apply_values",
    "check_parameter_set",
    "load_parameter_set",
    "parameter_table",
    "resolve_values",
]

#: The table's own values.
DEFAULT_SET = "default"

#: The values fitted to the paper's Table 1.
PAPER_FIT_SET = "paper-fit"

#: Parameter sets known by name → their shipped file (None: no change).
PARAMETER_SETS: Mapping[str, str | None] = {DEFAULT_SET: None, PAPER_FIT_SET: "paper_fit.toml"}

_ACCEPTED = f"{one_of(tuple(PARAMETER_SETS))}, or a parameter-set TOML file"

#: Table attribute of each drive constant and the bus voltage.
_TOP_ATTRS = {
    "bus_voltage": "bus_voltage",
    "drive.efficiency": "drive_efficiency",
    "drive.electronics_power": "electronics_power",
}


def check_parameter_set(name: str) -> str:
    """Return ``name`` if it is a known set or an existing file (nothing is read yet).

    Raises:
        ConfigError: Neither (one line).
    """
    if name in PARAMETER_SETS or Path(os.fspath(name)).is_file():
        return name
    raise reject("params", name, _ACCEPTED, error=ConfigError)


def _read(name: str) -> tuple[str, bytes]:
    shipped = PARAMETER_SETS.get(name)
    if shipped is not None:
        resource = importlib.resources.files("mmqp.urdf").joinpath(shipped)
        return str(resource), resource.read_bytes()
    file = Path(os.fspath(name))
    if not file.is_file():
        raise reject("params", name, _ACCEPTED, error=ConfigError)
    try:
        return str(file), file.read_bytes()
    except OSError as exc:
        raise ConfigError(f"parameter set {file} cannot be read: {exc}") from exc


def load_parameter_set(name: str) -> dict[str, float]:
    """Return a parameter set's ``[values]`` (dotted name or pattern → number).

    Args:
        name: A name of :data:`PARAMETER_SETS` or the path of a TOML file.

    Raises:
        ConfigError: An unknown name, a missing or unreadable file, bad TOML, or a
            ``[values]`` entry that is not a finite number (one line each).
    """
    if name == DEFAULT_SET:
        return {}
    origin, raw = _read(name)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"parameter set {origin} is not valid TOML: {exc}") from exc
    extra = [key for key in data if key not in ("values", "fit")]
    if extra or not isinstance(data.get("values"), dict):
        shown = extra[0] if extra else "values"
        accepted = "a [values] table (and an optional [fit] record)"
        raise reject("key", shown, accepted, error=ConfigError, where=f"{origin}: ")
    values = {}
    for key, value in data["values"].items():
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or value != value or abs(value) == float("inf"):
            where = f"{origin}: [values] "
            raise reject(f'"{key}"', value, "a finite number", error=ConfigError, where=where)
        values[key] = float(value)
    return values


def resolve_values(
    table: ActuatorTable, values: Mapping[str, float], origin: str = "parameter set"
) -> dict[str, float]:
    """Return dotted constant name → absolute value for a set's ``values``.

    Raises:
        ConfigError: A name that is not an estimated constant (or ``[estimated]`` entry)
            of the table, a value outside its stated range, or a position outside [0, 1].
    """
    by_name = {e.name: e for e in table.estimates}
    by_entry: dict[str, list[Estimate]] = {}
    for e in table.estimates:
        by_entry.setdefault(e.entry, []).append(e)
    where = f"{origin}: [values] "
    out: dict[str, float] = {}
    for key, value in values.items():
        if key in by_name and "*" not in key:
            e = by_name[key]
            if not e.low <= value <= e.high:
                accepted = f"a value within its stated range [{e.low:g}, {e.high:g}]"
                raise reject(key, value, accepted, error=ConfigError, where=where)
            out[key] = value
        elif key in by_entry and "*" in key:
            if not 0.0 <= value <= 1.0:
                accepted = "a position in [0, 1] within each matched constant's range"
                raise reject(key, value, accepted, error=ConfigError, where=where)
            for e in by_entry[key]:
                out[e.name] = e.low + value * e.width
        else:
            accepted = "an estimated constant of the table (mmqp params lists them)"
            raise reject("constant", key, accepted, error=ConfigError, where=where)
    return out


def apply_values(table: ActuatorTable, values: Mapping[str, float]) -> ActuatorTable:
    """Return ``table`` with absolute values (from :func:`resolve_values`) put in.

    The estimates keep their ranges and record the new values.
    """
    if not values:
        return table
    top: dict[str, Any] = {}
    specs: dict[str, dict[str, Any]] = {spec.name: {} for spec in table.actuators}
    for name, value in values.items():
        section, _, rest = name.partition(".")
        if name in _TOP_ATTRS:
            top[_TOP_ATTRS[name]] = value
        elif section == "platform":
            top[rest] = value
        else:
            actuator, _, key = rest.rpartition(".")
            specs[actuator][key] = value
    actuators = tuple(
        replace(spec, **specs[spec.name]) if specs[spec.name] else spec for spec in table.actuators
    )
    estimates = tuple(replace(e, value=values.get(e.name, e.value)) for e in table.estimates)
    return replace(table, actuators=actuators, estimates=estimates, **top)


def parameter_table(table: ActuatorTable, name: str) -> ActuatorTable:
    """Return ``table`` under parameter set ``name`` (``default``: unchanged).

    Raises:
        ConfigError: An unknown set or file, or a value the table does not accept.
    """
    if name == DEFAULT_SET:
        return table
    origin = PARAMETER_SETS.get(name) or name
    return apply_values(table, resolve_values(table, load_parameter_set(name), origin))
