"""Private temporary folders that are cleaned on every exit path, even after SIGKILL.

mmqp makes temporary folders for the live viewer's page (``mmqp-view-``) and
for the per-tick log of a long run spilled to disk (``mmqp-log-``). Their owner
removes them when it ends normally, on an exception, on Ctrl-C or on SIGTERM.
A process killed by SIGKILL cannot clean up, so every folder carries its
owner's process id in its name (``mmqp-view-12345-abcd1234``):
:func:`private_folder` first removes the folders of the same kind whose owner
is no longer running (and that belong to the current user), then makes a new
one.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from pathlib import Path as FilePath

__all__ = ["owner_alive", "private_folder", "remove_stale"]

logger = logging.getLogger(__name__)


def owner_alive(pid: int) -> bool:
    """Return whether process ``pid`` exists (a process of another user counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _owner(entry: FilePath, prefix: str) -> int | None:
    """Return the owner pid written in a folder name ``<prefix><pid>-<random>``."""
    head = entry.name[len(prefix) :].split("-", 1)[0]
    return int(head) if head.isdigit() else None


def remove_stale(prefix: str, where: str | os.PathLike[str] | None = None) -> list[FilePath]:
    """Remove the current user's ``<prefix><pid>-*`` folders whose owner has ended.

    Args:
        prefix: Kind of folder, e.g. ``"mmqp-view-"``.
        where: Parent folder (default: the system's temporary directory).

    Returns:
        The folders removed.
    """
    parent = FilePath(where if where is not None else tempfile.gettempdir())
    removed = []
    uid = os.getuid() if hasattr(os, "getuid") else None
    try:
        entries = list(parent.glob(f"{prefix}*"))
    except OSError:
        return []
    for entry in entries:
        pid = _owner(entry, prefix)
        if pid is None or pid == os.getpid() or owner_alive(pid):
            continue
        try:
            if not entry.is_dir() or entry.is_symlink():
                continue
            if uid is not None and entry.stat().st_uid != uid:
                continue
        except OSError:
            continue
        shutil.rmtree(entry, ignore_errors=True)
        logger.info("removed %s, left by process %d which has ended", entry, pid)
        removed.append(entry)
    return removed


def private_folder(prefix: str, where: str | os.PathLike[str] | None = None) -> FilePath:
    """Remove stale folders of this kind (:func:`remove_stale`); make and return a new one.

    The new folder is ``<where>/<prefix><this pid>-<random>``, readable by its owner only.
    """
    remove_stale(prefix, where)
    return FilePath(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-", dir=where))
