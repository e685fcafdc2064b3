"""Estimated constants of an actuator table: their ranges and the reasoning for them.

Every constant of an actuator table (:mod:`mmqp.actuators`) is either **sourced** (its
table's ``source`` string names the datasheet, the paper or the derivation) or
**estimated**: no datasheet or measurement gives it, so the table states a range
[low, high] that the value is believed to lie in, and why. The ranges are what the
uncertainty of a saving is computed over.

A table declares its estimates in one ``[estimated]`` table, one entry per constant,
keyed by the constant's dotted name (:func:`table_constants` lists the names)::

    [estimated]
    "drive.efficiency" = { range = [0.80, 0.95], reason = "typical small BLDC drives" }
    "actuators.*.rotor_inertia" = { range = [0.5, 2.0], relative = true, reason = "..." }

``relative = true`` states the range as multiples of each value (``*`` stands for
every actuator; a range relative to the value must contain 1). ``opposes = "<entry>"``
ties two entries that share one uncertainty: when this one sits at position u of its
range the other sits at 1 − u (the Coulomb/viscous split of a datasheet's no-load
friction: more of one is less of the other, the total stays). The checks, each one
line naming the file and the entry: the name is a constant of the table; ``range`` is
two finite numbers with low ≤ high; an efficiency's range lies in (0, 1]; a
non-negative constant's range is ≥ 0; the table's value lies in its range; ``reason``
is a non-empty string.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..checks import reject
from ..errors import ActuatorError

__all__ = [
    "ESTIMATE_KEYS",
    "Estimate",
    "parse_estimates",
]

#: Keys of one ``[estimated]`` entry (``relative`` and ``opposes`` are optional).
ESTIMATE_KEYS = ("range", "reason", "relative", "opposes")

#: Relative tolerance of the value-in-range check (TOML decimals are not exact).
_RANGE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class Estimate:
    """The stated range of one estimated constant.

    Attributes:
        name: Dotted name of the constant (``drive.efficiency``,
            ``actuators.left.rotor_inertia``); never a pattern.
        value: The table's value, in the constant's unit.
        low: Lowest plausible value, in the constant's unit.
        high: Highest plausible value (≥ ``low``).
        reason: Why the constant is estimated and why this range.
        entry: The ``[estimated]`` key that stated it (a pattern such as
            ``actuators.*.rotor_inertia`` states one uncertainty for several constants).
        opposes: The entry tied to this one (position 1 − u), or ``""``.
    """

    name: str
    value: float
    low: float
    high: float
    reason: str
    entry: str = ""
    opposes: str = ""

    @property
    def width(self) -> float:
        """High − low, in the constant's unit."""
        return self.high - self.low


def _fail(origin: str, key: str, field: str, value: Any, accepted: str) -> ActuatorError:
    """The one-line error of entry ``key``'s ``field`` (``""`` for the entry itself)."""
    name = f'"{key}".{field}' if field else f'"{key}"'
    error = reject(name, value, accepted, error=ActuatorError, where=f"{origin}: [estimated] ")
    assert isinstance(error, ActuatorError)
    return error


def _bounds(origin: str, key: str, entry: Mapping[str, Any]) -> tuple[float, float]:
    raw = entry["range"]
    ok = isinstance(raw, list) and len(raw) == 2
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
    if not ok or not all(math.isfinite(float(v)) for v in raw):
        raise _fail(origin, key, "range", raw, "[low, high], two finite numbers")
    low, high = float(raw[0]), float(raw[1])
    if low > high:
        raise _fail(origin, key, "range", raw, "[low, high] with low ≤ high")
    return low, high


def _entry(origin: str, key: str, entry: Any) -> tuple[float, float, bool, str, str]:
    if not isinstance(entry, dict):
        raise _fail(origin, key, "", entry, "an inline table {range = [low, high], reason}")
    for name in entry:
        if name not in ESTIMATE_KEYS:
            raise _fail(origin, key, name, entry[name], f"a key of {', '.join(ESTIMATE_KEYS)}")
    for name in ("range", "reason"):
        if name not in entry:
            raise _fail(origin, key, "", entry, f"an entry with {name}")
    reason = entry["reason"]
    if not isinstance(reason, str) or not reason.strip():
        raise _fail(origin, key, "reason", reason, "a non-empty string")
    relative = entry.get("relative", False)
    if not isinstance(relative, bool):
        raise _fail(origin, key, "relative", relative, "true or false")
    opposes = entry.get("opposes", "")
    if not isinstance(opposes, str) or opposes == key:
        raise _fail(origin, key, "opposes", opposes, "the key of another [estimated] entry")
    low, high = _bounds(origin, key, entry)
    return low, high, relative, reason, opposes


def _check_range(origin: str, key: str, estimate: Estimate, rule: str) -> None:
    low, high, value = estimate.low, estimate.high, estimate.value
    shown = [low, high]
    if rule == "efficiency" and not (low > 0.0 and high <= 1.0):
        raise _fail(origin, key, "range", shown, "an efficiency range within (0, 1]")
    if rule in ("positive", "non_negative") and low < 0.0:
        accepted = f"a range ≥ 0 ({estimate.name} is never negative)"
        raise _fail(origin, key, "range", shown, accepted)
    slack = _RANGE_TOLERANCE * max(abs(low), abs(high), abs(value))
    if not low - slack <= value <= high + slack:
        raise reject(
            estimate.name,
            value,
            f'a value within its stated range [{low:g}, {high:g}] ([estimated] "{key}")',
            error=ActuatorError,
            where=f"{origin}: ",
        )


def parse_estimates(
    raw: Any, origin: str, constants: Mapping[str, tuple[float, str]]
) -> tuple[Estimate, ...]:
    """Parse and check an ``[estimated]`` table against the table's constants.

    Args:
        raw: The TOML ``[estimated]`` table (dotted name or pattern → entry).
        origin: The file, for messages.
        constants: Dotted name → (value, rule) of every constant of the table; the
            rule is ``positive``, ``non_negative`` or ``efficiency``.

    Returns:
        One :class:`Estimate` per matched constant, in ``constants`` order (a pattern
        expands to every constant it matches; a later entry may not repeat one).

    Raises:
        ActuatorError: An unknown constant name, a malformed entry, low > high, an
            efficiency range outside (0, 1], a negative range of a non-negative
            constant, or a value outside its range (one line each).
    """
    if not isinstance(raw, dict):
        raise ActuatorError(
            f"{origin}: [estimated] = {raw!r} is not accepted; accepted: a table of "
            "dotted constant names"
        )
    found: dict[str, Estimate] = {}
    for key, entry in raw.items():
        low, high, relative, reason, opposes = _entry(origin, key, entry)
        if opposes and opposes not in raw:
            accepted = "the key of another [estimated] entry"
            raise _fail(origin, key, "opposes", opposes, accepted)
        if relative and not low <= 1.0 <= high:
            raise _fail(origin, key, "range", [low, high], "a relative range containing 1")
        names = [name for name in constants if fnmatch.fnmatchcase(name, key)]
        if not names:
            examples = ", ".join(list(constants)[:3])
            accepted = f"a constant of the table ({examples}, ...; mmqp params lists them)"
            raise reject(
                "[estimated] constant", key, accepted, error=ActuatorError, where=f"{origin}: "
            )
        for name in names:
            if name in found:
                accepted = f"one entry per constant ({name} is matched twice)"
                raise reject(
                    "[estimated] constant", key, accepted, error=ActuatorError, where=f"{origin}: "
                )
            value, rule = constants[name]
            scale = value if relative else 1.0
            estimate = Estimate(name, value, low * scale, high * scale, reason, key, opposes)
            _check_range(origin, key, estimate, rule)
            found[name] = estimate
    return tuple(found[name] for name in constants if name in found)
