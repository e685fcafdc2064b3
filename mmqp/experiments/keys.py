"""Stable keys of scenarios: the same scenario has the same key everywhere.

A cell's key is 16 hex digits of SHA-256 of the canonical JSON of its scenario
(every field) and :data:`KEY_VERSION`, so it does not depend on the process,
the machine, hash seeds or dict order. A scenario whose path is a file (CSV/NPY)
is keyed by what it reads: the file's suffix and the SHA-256 of its bytes, not
the name as typed, so the same spec run from another folder finds its cells and
an edited file is a new cell (key version 2; version 1 hashed the name). It does
not hold mmqp's version: rows kept from an older version keep their keys (each
row records the versions that produced it).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from typing import Any

from ..scenario import Scenario

__all__ = ["KEY_LENGTH", "KEY_VERSION", "canonical_json", "cell_key", "file_digest"]

#: Version of the cell key; bumping it changes every key (forces a re-run).
#: 2: a path file is keyed by its bytes, not by its name.
KEY_VERSION = 2

#: (real path, size, mtime) -> SHA-256 of the file: each file is read once per process.
_DIGESTS: dict[tuple[str, int, int], str] = {}

#: Hex digits of a key.
KEY_LENGTH = 16


def canonical_json(data: Any) -> str:
    """Return ``data`` as canonical JSON (sorted keys, no spaces, floats by repr)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)


def cell_key(scenario: Scenario | Mapping[str, Any]) -> str:
    """Return the stable key of a scenario: 16 hex digits of SHA-256 of its canonical JSON.

    A path that names a file (not a preset) is replaced by the file's suffix and
    the SHA-256 of its bytes (:func:`file_digest`).

    Args:
        scenario: A Scenario, or its ``to_dict()``.
    """
    data = scenario.to_dict() if isinstance(scenario, Scenario) else dict(scenario)
    path = data.get("path")
    if isinstance(path, str) and _is_file(path):
        suffix = os.path.splitext(path)[1].lower()
        data["path"] = {"file": suffix, "sha256": file_digest(path)}
    payload = canonical_json({"key_version": KEY_VERSION, "scenario": data})
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:KEY_LENGTH]


def _is_file(path: str) -> bool:
    from ..path.presets import PRESET_NAMES

    return path not in PRESET_NAMES and os.path.isfile(path)


def file_digest(path: str | os.PathLike[str]) -> str:
    """Return the SHA-256 (hex) of a file's bytes, read once per process per version."""
    real = os.path.realpath(path)
    stat = os.stat(real)
    ident = (real, stat.st_size, stat.st_mtime_ns)
    if ident not in _DIGESTS:
        digest = hashlib.sha256()
        with open(real, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
        _DIGESTS[ident] = digest.hexdigest()
    return _DIGESTS[ident]
