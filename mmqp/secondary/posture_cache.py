"""A disk cache of searched arm postures (q_dm), shared by processes and runs.

The maximum-manipulability posture (:func:`mmqp.secondary.max_manipulability_posture`)
costs a few hundred milliseconds to seconds of CPU per search (12 L-BFGS-B
restarts), more than a 30 m dynamic run; ``mmqp compare`` and ``mmqp sweep`` build
dozens of cells on the same robot and height. The search is deterministic, so its
result is stored once, on disk, and read back bit for bit by every later build.

* **Where**: ``$MMQP_CACHE_DIR/postures/`` if :data:`CACHE_ENVIRONMENT` is set, else
  ``$XDG_CACHE_HOME/mmqp/postures/`` (default ``~/.cache/mmqp/postures/``). The
  value :data:`CACHE_OFF` (``off``) turns the cache off.
* **Key**: the SHA-256 of everything the search reads: the robot's mounted URDF
  text, its spec (joints, frames, mount, chassis), its arm joint ranges, the
  height (exact, as a hexadecimal float), the seed, the search's constants, and
  the versions of mmqp, Pinocchio, NumPy and SciPy. Any change gives a new key, so
  a stale entry is never read (invalidation by key); deleting the folder is
  always safe.
* **Writes** are atomic: a temporary file in the same folder, then
  ``os.replace``, so concurrent workers never read half a file. A folder that
  cannot be written only costs the search again (logged at debug level).
* **Values** are stored as JSON lists of floats (``repr`` round-trips float64
  exactly), so a cached posture equals the searched one bit for bit.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np

from ..files.cache import CACHE_ENVIRONMENT, CACHE_OFF
from ..files.cache import cache_folder as shared_cache_folder
from ..files.provenance import package_versions

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "CACHE_ENVIRONMENT",
    "CACHE_FORMAT",
    "CACHE_OFF",
    "cache_folder",
    "cached_posture",
    "posture_key",
]

logger = logging.getLogger(__name__)

#: Version of the entry layout; part of every key.
CACHE_FORMAT = 1

#: Packages whose versions enter the key (the search's arithmetic depends on them).
_KEY_PACKAGES = ("mmqp", "pin", "numpy", "scipy")

#: Sub-folder of the cache folder holding posture entries.
_POSTURES = "postures"


def cache_folder(environ: Mapping[str, str] | None = None) -> FilePath | None:
    """Return the folder of posture entries, or None if the cache is off (:mod:`mmqp.files.cache`).

    Args:
        environ: The environment to read (default ``os.environ``).
    """
    return shared_cache_folder(_POSTURES, environ)


def posture_key(robot: Robot, height: float, seed: int, settings: Mapping[str, Any]) -> str:
    """Return the hexadecimal SHA-256 naming one search's entry.

    Args:
        robot: The robot searched.
        height: End-effector height [m] (hashed exactly, as ``float.hex``).
        seed: Seed of the search's starting points.
        settings: The search's constants (name -> number), e.g. its weights.
    """
    spec = dataclasses.replace(robot.spec, urdf_text=None, robot_file=None)
    material = {
        "format": CACHE_FORMAT,
        "versions": package_versions(_KEY_PACKAGES),
        "urdf": robot.urdf_xml,
        "spec": repr(spec),
        "lower": [float(x).hex() for x in robot.arm_lower],
        "upper": [float(x).hex() for x in robot.arm_upper],
        "height": float(height).hex(),
        "seed": int(seed),
        "settings": {name: repr(value) for name, value in sorted(settings.items())},
    }
    text = json.dumps(material, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _read(entry: FilePath, size: int) -> np.ndarray | None:
    """Return the posture stored in ``entry``, or None if absent or unreadable."""
    try:
        values = json.loads(entry.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(values, list) or len(values) != size:
        return None
    posture = np.array(values, dtype=float)
    return posture if np.all(np.isfinite(posture)) else None


def _write(entry: FilePath, posture: np.ndarray) -> None:
    """Store ``posture`` in ``entry`` atomically (temporary file, then os.replace)."""
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=entry.parent, prefix=".tmp-", suffix=".json")
    except OSError as exc:
        logger.debug("posture cache not written (%s)", exc)
        return
    try:
        with os.fdopen(handle, "w") as stream:
            json.dump([float(x) for x in posture], stream)
        os.replace(temporary, entry)
    except OSError as exc:
        logger.debug("posture cache not written (%s)", exc)
        with contextlib.suppress(OSError):
            os.unlink(temporary)


def cached_posture(
    robot: Robot,
    height: float,
    seed: int,
    settings: Mapping[str, Any],
    search: Callable[[], np.ndarray],
    environ: Mapping[str, str] | None = None,
) -> np.ndarray:
    """Return the stored posture (n_arm,) [rad] for this search, or run ``search`` and store it.

    Args:
        robot: The robot searched.
        height: End-effector height [m].
        seed: Seed of the search's starting points.
        settings: The search's constants (part of the key).
        search: Runs the search and returns its posture (n_arm,) [rad]; its errors
            propagate and nothing is stored.
        environ: The environment to read the folder from (default ``os.environ``).
    """
    folder = cache_folder(environ)
    if folder is None:
        return search()
    entry = folder / f"{posture_key(robot, height, seed, settings)}.json"
    found = _read(entry, robot.arm_dofs)
    if found is not None:
        logger.debug("q_dm read from %s", entry)
        return found
    posture = np.asarray(search(), dtype=float)
    _write(entry, posture)
    return posture
