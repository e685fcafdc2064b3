"""Where mmqp keeps what it can recompute: one cache folder, one sub-folder per kind.

The folder is ``$MMQP_CACHE_DIR`` if that is set, else ``$XDG_CACHE_HOME/mmqp`` (default
``~/.cache/mmqp``); ``MMQP_CACHE_DIR=off`` turns every cache off. Deleting the folder
is always safe: each entry is recomputed on its next use.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path as FilePath

__all__ = ["CACHE_ENVIRONMENT", "CACHE_OFF", "cache_folder"]

#: Environment variable naming mmqp's cache folder (or :data:`CACHE_OFF`).
CACHE_ENVIRONMENT = "MMQP_CACHE_DIR"

#: Value of :data:`CACHE_ENVIRONMENT` that turns the cache off.
CACHE_OFF = "off"


def cache_folder(kind: str, environ: Mapping[str, str] | None = None) -> FilePath | None:
    """Return the folder of one kind of cache entry, or None if caching is off.

    Args:
        kind: The sub-folder (``"postures"``, ``"energy-law"``).
        environ: The environment to read (default ``os.environ``).
    """
    env = os.environ if environ is None else environ
    chosen = env.get(CACHE_ENVIRONMENT, "")
    if chosen == CACHE_OFF:
        return None
    if chosen:
        return FilePath(chosen) / kind
    xdg = env.get("XDG_CACHE_HOME", "") or str(FilePath.home() / ".cache")
    return FilePath(xdg) / "mmqp" / kind
