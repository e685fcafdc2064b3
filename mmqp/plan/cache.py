"""A disk cache of plans, keyed by everything a plan depends on.

* **Where**: the ``plans`` kind of :mod:`mmqp.files.cache` (``$MMQP_CACHE_DIR/plans/``;
  ``MMQP_CACHE_DIR=off`` turns it off).
* **Key**: the SHA-256 of the robot's mounted URDF text and spec, the path's points
  (exact, as bytes), its closure, the scenario's fields that shape the plan (distance,
  v_max, T0, the plant's constants: parameter set, ground, regeneration...), the start
  configuration, the planner's settings, the cache format and the versions of mmqp,
  CasADi, Pinocchio and NumPy. A change to any of them gives a new key: a plan that no
  longer matches its path or robot is never reused, it is re-planned.
* **Values**: one ``.npz`` per plan (the arrays bit for bit, the window reports as
  JSON text), written atomically (a temporary file, then ``os.replace``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np

from ..files.cache import cache_folder
from ..files.provenance import package_versions
from .windows import Plan, PlanSettings, WindowReport

if TYPE_CHECKING:
    from ..build import Simulation

__all__ = ["PLAN_CACHE_FORMAT", "PLAN_FIELDS", "plan_key", "read_plan", "write_plan"]

logger = logging.getLogger(__name__)

#: Version of the entry layout and of the planner's procedure; part of every key.
PLAN_CACHE_FORMAT = 3

#: Sub-folder of the cache folder.
_PLANS = "plans"

#: Packages whose versions enter the key.
_KEY_PACKAGES = ("mmqp", "casadi", "pin", "numpy")

#: The arrays of a plan, as stored.
PLAN_FIELDS = ("t", "pose", "q_arm", "v", "a", "s", "pieces")


def plan_key(sim: Simulation, settings: PlanSettings) -> str:
    """Return the hexadecimal SHA-256 naming the plan of a built simulation."""
    robot, path = sim.robot, sim.path
    spec = dataclasses.replace(robot.spec, urdf_text=None, robot_file=None)
    # The planner's own scenario (mmqp.plan.windows.plan_scenario): its controller
    # fields are the defaults, every field enters the key.
    fields = {name: repr(value) for name, value in sorted(sim.scenario.to_dict().items())}
    material = {
        "format": PLAN_CACHE_FORMAT,
        "versions": package_versions(_KEY_PACKAGES),
        "urdf": robot.urdf_xml,
        "spec": repr(spec),
        "path": hashlib.sha256(
            np.ascontiguousarray(path.points, dtype=float).tobytes()
        ).hexdigest(),
        "closed": bool(path.closed),
        "scenario": fields,
        "q0": [float(x).hex() for x in sim.q0],
        "settings": repr(settings),
    }
    text = json.dumps(material, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _entry(key: str) -> FilePath | None:
    folder = cache_folder(_PLANS)
    return None if folder is None else folder / f"{key}.npz"


def read_plan(key: str) -> Plan | None:
    """Return the stored plan of ``key``, or None if absent, off or unreadable."""
    entry = _entry(key)
    if entry is None or not entry.is_file():
        return None
    try:
        with np.load(entry, allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in PLAN_FIELDS}
            meta = json.loads(str(data["meta"]))
        windows = tuple(WindowReport(*row) for row in meta["windows"])
        return Plan(
            **arrays,
            windows=windows,
            energy=float(meta["energy"]),
            converged=bool(meta["converged"]),
            plan_time=float(meta["plan_time"]),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        logger.debug("plan cache entry %s not read (%s)", entry, exc)
        return None


def write_plan(key: str, plan: Plan) -> None:
    """Store ``plan`` under ``key`` atomically; a folder that cannot be written is skipped."""
    entry = _entry(key)
    if entry is None:
        return
    meta = {
        "windows": [list(w) for w in plan.windows],
        "energy": plan.energy,
        "converged": plan.converged,
        "plan_time": plan.plan_time,
    }
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=entry.parent, prefix=".tmp-", suffix=".npz")
    except OSError as exc:
        logger.debug("plan cache not written (%s)", exc)
        return
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez(
                stream,
                meta=np.array(json.dumps(meta)),
                **{name: getattr(plan, name) for name in PLAN_FIELDS},
            )
        os.replace(temporary, entry)
    except OSError as exc:
        logger.debug("plan cache not written (%s)", exc)
        with contextlib.suppress(OSError):
            os.unlink(temporary)
