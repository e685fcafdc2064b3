"""Scenario files: TOML in, a validated :class:`~mmqp.scenario.Scenario` out.

A scenario file sets any of the Scenario's fields; what it leaves out keeps its
default. Two layouts are accepted, and may be mixed (each field once):

**Flat**: the Scenario's own field names at the top level::

    robot = "paper"
    path = "flower"
    speed_law = "roc"
    v_max = 0.4
    resolver = "qp"
    weights = "energy"
    distance = 30.0

**Tables**: the same settings grouped by what they configure (the key on the
left of each line is the TOML key, the name after the arrow the Scenario field)::

    [robot]
    name = "paper"                # -> robot: paper | tiago | a robot.toml (beside this file)

    [path]
    preset = "ellipse"            # -> path: a preset name (`mmqp presets`), or
    # file = "points.csv"         #    a CSV/NPY file, relative to this TOML file
    noise = "auto"                # -> path_noise [m]: "auto" (a file: estimated), or 0 (off)
    closed = "auto"               # -> path_closed: true | false | "auto" (detected)

    [run]
    distance = 30.0               # [m] stop after this progress; "none": no limit
    duration = "none"             # [s] stop after this time;     "none": no limit

    [speed]
    law = "roc"                   # -> speed_law: roc | constant
    v_max = 0.5                   # [m/s]
    k = 1.0                       # ROC slow-down gain

    [controller]
    T0 = 0.05                     # [s] control period
    gains = [0.5, 0.5, 0.5]       # W_m, each in (0, 1)
    secondary = "paper"           # paper | gradient | none
    damping = 0.0
    saturate = true

    [resolver]
    kind = "qp"                   # -> resolver: pinv | qp
    solver = "daqp"
    weights = "energy"            # identity | platform | energy
    platform_weight = 4.0
    limits = ["velocity", "position"]   # any of velocity, position, acceleration; or "none"
    slack = false
    fallback = "raise"            # raise | slack | pinv

    [plant]
    kind = "dynamic"              # -> plant: dynamic | kinematic
    compensation = false
    W_v = 0.5
    ground = "combined-slip"      # combined-slip | kozlowski | slip | none
    regeneration = 0.0
    mass_scale = 1.0
    disturbance = 0.0
    seed = 0

Errors (:class:`~mmqp.errors.ConfigError`) name the file, the line where it can
be found, the table and key, the bad value and what is accepted: malformed TOML
(with tomllib's line and column), unknown keys (with the accepted keys of that
table), wrong types, and out-of-range values (the Scenario's own checks).
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path as FilePath
from types import MappingProxyType
from typing import Any

from .errors import ConfigError
from .options import NONE_VALUE, convert
from .scenario import OPTIONS, Scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "NONE_VALUE",
    "SCENARIO_KEYS",
    "SECTIONS",
    "check_value",
    "compose_scenario",
    "load_scenario",
    "load_scenario_fields",
    "parse_scenario_fields",
    "read_toml",
    "resolve_path",
    "scenario_from_toml",
]

#: The Scenario's field names (the flat layout's keys).
SCENARIO_KEYS = tuple(OPTIONS)


def _sections() -> dict[str, dict[str, str]]:
    sections: dict[str, dict[str, str]] = {}
    for field, option in OPTIONS.items():
        table = sections.setdefault(option.section, {})
        for key in (option.key, *option.also):
            table[key] = field
    return sections


#: Table layout: table name -> (TOML key -> Scenario field), read-only; generated
#: from each field's :class:`~mmqp.options.Option`.
SECTIONS: Mapping[str, Mapping[str, str]] = MappingProxyType(
    {name: MappingProxyType(keys) for name, keys in _sections().items()}
)


def check_value(field: str, value: Any, where: str = "", name: str | None = None) -> Any:
    """Check one Scenario field's value; return it as the Scenario takes it.

    Args:
        field: A Scenario field name (one of :data:`SCENARIO_KEYS`).
        value: The value as parsed from TOML (or given in Python).
        where: Prefix of the error message (file, line and table).
        name: The key as written in the file (default: ``field``).

    Returns:
        The value, converted (``"none"`` → None, lists → tuples).

    Raises:
        ConfigError: The field is unknown, or the value has the wrong type or is
            outside what the field accepts.
    """
    if field not in OPTIONS:
        raise ConfigError(
            f"{where}scenario key {field!r} is not accepted; accepted: {', '.join(SCENARIO_KEYS)}"
        )
    return convert(OPTIONS[field], name or field, value, where)


def read_toml(path: str | os.PathLike[str]) -> tuple[dict[str, Any], str]:
    """Read a TOML file; return its data and its text.

    Raises:
        ConfigError: The file is missing, unreadable, not UTF-8, or malformed TOML
            (the message gives ``file:line:column`` and tomllib's reason).
    """
    file = FilePath(os.fspath(path))
    if file.is_dir():
        raise ConfigError(f"{file}: is a directory; give the path of a TOML file")
    if not file.is_file():
        raise ConfigError(f"{file}: no such file; give the path of a TOML file")
    try:
        text = file.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"{file}: cannot be read ({exc})") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{file}: is not UTF-8 text ({exc})") from exc
    return _loads(text, str(file)), text


def _loads(text: str, origin: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)
        col = getattr(exc, "colno", None)
        reason = getattr(exc, "msg", None) or str(exc)
        if line is None:  # Python < 3.14: "... (at line L, column C)" in the message
            match = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
            if match:
                line, col = int(match.group(1)), int(match.group(2))
                reason = str(exc)[: match.start()].strip()
        place = f"{origin}:{line}:{col}" if line is not None else origin
        raise ConfigError(f"{place}: malformed TOML: {reason}") from exc


def _line_of(text: str, table: str | None, key: str) -> int | None:
    """Return the 1-based line where ``key = ...`` is written in ``[table]`` (None: top level)."""
    if not text:
        return None
    current: str | None = None
    pattern = re.compile(rf"^\s*(?:\"{re.escape(key)}\"|'{re.escape(key)}'|{re.escape(key)})\s*=")
    header = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
    for number, line in enumerate(text.splitlines(), start=1):
        found = header.match(line)
        if found:
            current = found.group(1).strip().strip('"')
            continue
        if current == table and pattern.match(line):
            return number
    return None


def _header_line(text: str, table: str) -> int | None:
    """Return the 1-based line of the header ``[table]``, or None."""
    header = re.compile(rf"^\s*\[\s*{re.escape(table)}\s*\]")
    for number, line in enumerate(text.splitlines(), start=1):
        if header.match(line):
            return number
    return None


def _where(origin: str, text: str, table: str | None, key: str) -> str:
    line = _line_of(text, table, key)
    place = f"{origin}:{line}" if line is not None else origin
    label = f"[{table}] " if table else ""
    return f"{place}: {label}"


def parse_scenario_fields(
    data: Mapping[str, Any],
    *,
    origin: str = "<scenario>",
    text: str = "",
    base_dir: str | os.PathLike[str] | None = None,
    table: str | None = None,
) -> dict[str, Any]:
    """Turn a parsed scenario table (flat, sectioned or mixed) into Scenario fields.

    Only the fields the table sets are returned, type-checked and converted; a
    relative path file is resolved against ``base_dir`` when it exists there.

    Args:
        data: The parsed TOML (or the ``[base]`` table of a sweep spec).
        origin: File name for messages.
        text: The TOML text, to find line numbers for messages.
        base_dir: Folder that relative path files are resolved against.
        table: Name of the enclosing table in the file (for messages), or None.

    Returns:
        Field name -> value, as :class:`~mmqp.scenario.Scenario` takes it.

    Raises:
        ConfigError: An unknown key or table, a field given twice, or a wrong type.
    """
    fields: dict[str, Any] = {}
    given_at: dict[str, str] = {}
    prefix = f"{table}." if table else ""
    for key, value in data.items():
        if isinstance(value, dict):
            section = f"{prefix}{key}"
            if key not in SECTIONS:
                line = _header_line(text, section)
                where = f"{origin}:{line}: " if line is not None else f"{origin}: "
                raise ConfigError(
                    f"{where}table [{section}] is not accepted; accepted: the tables "
                    f"{', '.join(SECTIONS)} (or the flat keys {', '.join(SCENARIO_KEYS)})"
                )
            mapping = SECTIONS[key]
            for sub, sub_value in value.items():
                where = _where(origin, text, section, sub)
                if sub not in mapping:
                    raise ConfigError(
                        f"{where}key {sub!r} is not accepted; accepted in [{section}]: "
                        f"{', '.join(mapping)}"
                    )
                field = mapping[sub]
                _set(fields, given_at, field, sub_value, f"[{section}] {sub}", where)
                if (key == "path" and sub == "file") or field == "robot":
                    fields[field] = resolve_path(fields[field], base_dir)
        else:
            where = _where(origin, text, table, key)
            if key not in SCENARIO_KEYS:
                raise ConfigError(
                    f"{where}key {key!r} is not accepted; accepted: {', '.join(SCENARIO_KEYS)} "
                    f"(flat), or the tables {', '.join(f'[{s}]' for s in SECTIONS)}"
                )
            _set(fields, given_at, key, value, key, where)
            if key in ("path", "robot"):  # a path file or a robot file, beside the TOML
                fields[key] = resolve_path(fields[key], base_dir)
    return fields


def _set(
    fields: dict[str, Any], given_at: dict[str, str], field: str, value: Any, label: str, where: str
) -> None:
    if field in fields:
        raise ConfigError(
            f"{where}{label.split()[-1]} sets {field!r}, already set by {given_at[field]}; "
            "give it once"
        )
    fields[field] = check_value(field, value, where, label.split()[-1])
    given_at[field] = label


def resolve_path(spec: str, base_dir: str | os.PathLike[str] | None) -> str:
    """Resolve a relative path file against ``base_dir`` if it exists there.

    Args:
        spec: A path preset name or a file (CSV/NPY).
        base_dir: Folder of the TOML file that names it, or None.

    Returns:
        ``base_dir/spec`` when that file exists, else ``spec`` unchanged (a preset
        name, an absolute file, or a file relative to the working directory).
    """
    from .path.presets import PRESET_NAMES

    if spec in PRESET_NAMES or base_dir is None or os.path.isabs(spec):
        return spec
    candidate = FilePath(base_dir) / spec
    return str(candidate) if candidate.is_file() else spec


def _build(fields: Mapping[str, Any], origin: str, text: str) -> Scenario:
    """Build a Scenario from checked fields, naming the key of a range error."""
    try:
        return Scenario(**fields)
    except ConfigError as exc:
        message = str(exc)
        field = next((name for name in fields if re.match(rf"^{re.escape(name)}\b", message)), None)
        if field is None:
            raise ConfigError(f"{origin}: {message}") from exc
        table, key = _locate(field, text)
        where = _where(origin, text, table, key)
        raise ConfigError(f"{where}{message}") from exc


def _locate(field: str, text: str) -> tuple[str | None, str]:
    """Return the (table, key) under which ``field`` is written in ``text``."""
    if _line_of(text, None, field) is not None:
        return None, field
    for section, mapping in SECTIONS.items():
        for key, target in mapping.items():
            if target == field and _line_of(text, section, key) is not None:
                return section, key
    return None, field


def scenario_from_toml(
    text: str,
    *,
    origin: str = "<string>",
    base_dir: str | os.PathLike[str] | None = None,
    base: Scenario | None = None,
) -> Scenario:
    """Parse scenario TOML text into a validated Scenario.

    Args:
        text: The TOML text.
        origin: Name for messages (the file name).
        base_dir: Folder that relative path files are resolved against.
        base: Scenario whose values the file overrides (default: ``Scenario()``).

    Raises:
        ConfigError: Malformed TOML, an unknown key, a wrong type or a value out of range.
    """
    data = _loads(text, origin)
    fields = parse_scenario_fields(data, origin=origin, text=text, base_dir=base_dir)
    if base is not None:
        fields = {**base.to_dict(), **fields}
    return _build(fields, origin, text)


def load_scenario_fields(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Return the Scenario fields a scenario file sets (checked, not yet combined).

    The fields are also checked together as one Scenario (defaults for the rest),
    so an out-of-range value is reported here with its file and line.

    Raises:
        ConfigError: As :func:`load_scenario`.
    """
    data, text = read_toml(path)
    origin = str(path)
    fields = parse_scenario_fields(
        data, origin=origin, text=text, base_dir=FilePath(os.fspath(path)).parent
    )
    _build(fields, origin, text)
    return fields


def load_scenario(path: str | os.PathLike[str], *, base: Scenario | None = None) -> Scenario:
    """Read a scenario file (flat or table layout, see the module docstring).

    Args:
        path: The TOML file.
        base: Scenario whose values the file overrides (default: ``Scenario()``).

    Returns:
        The validated Scenario.

    Raises:
        ConfigError: The file is missing or malformed, or has an unknown key, a value
            of the wrong type or out of range; the message names the file, line, key
            and the accepted values.
    """
    data, text = read_toml(path)
    origin = str(path)
    fields = parse_scenario_fields(
        data, origin=origin, text=text, base_dir=FilePath(os.fspath(path)).parent
    )
    if base is not None:
        fields = {**base.to_dict(), **fields}
    return _build(fields, origin, text)


def compose_scenario(
    config: str | os.PathLike[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    *,
    base: Scenario | None = None,
) -> Scenario:
    """Return the scenario of defaults < a scenario file < explicit overrides.

    The one place where the precedence of ``mmqp run``, ``mmqp compare`` and
    sweeps is decided.

    Args:
        config: A scenario file (TOML), or None.
        overrides: Fields set explicitly (flags typed on the command line).
        base: The defaults (default: ``Scenario()``).

    Raises:
        ConfigError: A bad file or a bad value (naming the file and line, or the field).
    """
    fields: dict[str, Any] = dict((base or Scenario()).to_dict())
    if config is not None:
        fields.update(load_scenario_fields(config))
    fields.update(overrides or {})
    return Scenario.from_dict(fields)
