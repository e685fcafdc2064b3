"""Stable keys of scenarios: the same scenario has the same key everywhere.

A cell's key is 16 hex digits of SHA-256 of the canonical JSON of its scenario
(every field) and :data:`KEY_VERSION`, so it does not depend on the process,
the machine, hash seeds or dict order. It does not hold mmqp's version: rows
kept from an older version keep their keys (each row records the versions that
produced it).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

from ..scenario import Scenario

__all__ = ["KEY_LENGTH", "KEY_VERSION", "canonical_json", "cell_key"]

#: Version of the cell key; bumping it changes every key (forces a re-run).
KEY_VERSION = 1

#: Hex digits of a key.
KEY_LENGTH = 16


def canonical_json(data: Any) -> str:
    """Return ``data`` as canonical JSON (sorted keys, no spaces, floats by repr)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)


def cell_key(scenario: Scenario | Mapping[str, Any]) -> str:
    """Return the stable key of a scenario: 16 hex digits of SHA-256 of its canonical JSON.

    Args:
        scenario: A Scenario, or its ``to_dict()``.
    """
    data = scenario.to_dict() if isinstance(scenario, Scenario) else dict(scenario)
    payload = canonical_json({"key_version": KEY_VERSION, "scenario": data})
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:KEY_LENGTH]
