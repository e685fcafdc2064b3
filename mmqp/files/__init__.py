"""Where mmqp reads and writes on disk: caches, temporary and output folders, provenance.

The package's modules, each one idea:

* ``cache`` — the cache folder, one sub-folder per kind (``MMQP_CACHE``);
* ``tempdirs`` — private temporary folders, cleaned on every exit path;
* ``outputs`` — output folders checked before any work starts, and the fallback folder;
* ``provenance`` — package versions and the machine a result was produced on;
* ``atomic`` — atomic writes: a temporary file moved into place, JSON written that way.

The foundation's file helpers: nothing here knows a robot, a path or a Run.

The names below are loaded lazily (PEP 562): ``from mmqp.files import CACHE_ENVIRONMENT``
imports :mod:`mmqp.files.cache` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .atomic import atomic_write, write_json
    from .cache import CACHE_ENVIRONMENT, CACHE_OFF, cache_folder
    from .outputs import (
        check_output_file,
        check_output_folder,
        check_results_folder,
        fallback_folder,
    )
    from .provenance import Machine, machine, package_versions, versions
    from .tempdirs import private_folder, remove_stale

__all__ = [
    "CACHE_ENVIRONMENT",
    "CACHE_OFF",
    "Machine",
    "atomic_write",
    "cache_folder",
    "check_output_file",
    "check_output_folder",
    "check_results_folder",
    "fallback_folder",
    "machine",
    "package_versions",
    "private_folder",
    "remove_stale",
    "versions",
    "write_json",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "CACHE_ENVIRONMENT": "cache",
    "CACHE_OFF": "cache",
    "Machine": "provenance",
    "atomic_write": "atomic",
    "cache_folder": "cache",
    "check_output_file": "outputs",
    "check_output_folder": "outputs",
    "check_results_folder": "outputs",
    "fallback_folder": "outputs",
    "machine": "provenance",
    "package_versions": "provenance",
    "private_folder": "tempdirs",
    "remove_stale": "tempdirs",
    "versions": "provenance",
    "write_json": "atomic",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
