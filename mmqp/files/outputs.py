"""Output locations, checked before any work starts, and a fallback when a write fails.

``mmqp run --out``, ``mmqp compare --out``, ``mmqp paper --out`` and ``mmqp
view --html`` name where their result goes. The commands call
:func:`check_output_folder` (a Run folder), :func:`check_results_folder` (a
folder of tables, figures and Runs) or :func:`check_output_file` before they
simulate or build anything, so a file in the way or an unwritable folder
stops them in one line (exit 2) instead of after the work. If a write still
fails at the end (disk full, a folder removed meanwhile), :func:`fallback_folder`
gives a fresh folder under the system's temporary directory to save the result
in, and the message names it.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path as FilePath

from ..checks import reject
from ..errors import RunFileError

__all__ = [
    "RUN_FOLDER_FILES",
    "RUN_FOLDER_SUFFIXES",
    "check_output_file",
    "check_output_folder",
    "check_results_folder",
    "fallback_folder",
    "foreign_files",
]

#: The files a Run folder holds (:func:`mmqp.results.io.save_run`).
RUN_FOLDER_FILES = ("run.npz", "summary.json", "run.csv")

#: Other files a Run folder may hold: the plots of ``mmqp run --plots``. A folder
#: holding anything else is not replaced as a whole (it is not a Run folder).
RUN_FOLDER_SUFFIXES = (".png",)

#: Prefix of the fallback folders under the system's temporary directory.
FALLBACK_PREFIX = "mmqp-unsaved-"


def foreign_files(folder: FilePath) -> list[str]:
    """Return the names in ``folder`` that are not part of a Run (hidden temp files aside)."""
    if not folder.is_dir():
        return []
    return sorted(
        entry.name
        for entry in folder.iterdir()
        if entry.name not in RUN_FOLDER_FILES
        and not entry.name.startswith(".")
        and not (entry.is_file() and entry.suffix.lower() in RUN_FOLDER_SUFFIXES)
    )


def _writable_ancestor(path: FilePath, name: str) -> None:
    """Raise unless the nearest existing ancestor of ``path`` is a writable folder."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise reject(
            name, str(path), f"a location under a folder ({str(parent)!r} is a file)",
            error=RunFileError,
        )  # fmt: skip
    if not os.access(parent, os.W_OK | os.X_OK):
        raise reject(
            name, str(path), f"a location you can write ({str(parent)!r} is not writable)",
            error=RunFileError,
        )  # fmt: skip


def check_output_folder(folder: str | os.PathLike[str], name: str = "--out") -> FilePath:
    """Check, before any work, that a Run can be saved in ``folder``.

    Accepted: a folder that does not exist yet (under a writable folder), an
    empty folder, or a Run folder (which the new Run replaces as a whole).

    Raises:
        RunFileError: A file is in the way, the folder is not writable, or it
            holds files that are not a Run's (they are listed).
    """
    folder = FilePath(folder)
    if folder.exists() and not folder.is_dir():
        raise reject(name, str(folder), "a folder (this is a file)", error=RunFileError)
    _writable_ancestor(folder, name)
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        raise reject(name, str(folder), "a folder you can write", error=RunFileError)
    others = foreign_files(folder)
    if others:
        shown = ", ".join(others[:5]) + (", ..." if len(others) > 5 else "")
        raise reject(
            name, str(folder),
            f"a new, empty or Run folder (this one holds other files: {shown})",
            error=RunFileError,
        )  # fmt: skip
    return folder


def check_results_folder(folder: str | os.PathLike[str], name: str = "--out") -> FilePath:
    """Check, before any work, that results can be written into ``folder``.

    Accepted: a folder that does not exist yet (under a writable folder) or a
    writable folder (files of the same names in it are replaced).

    Raises:
        RunFileError: A file is in the way or the folder is not writable.
    """
    folder = FilePath(folder)
    if folder.exists() and not folder.is_dir():
        raise reject(
            name, str(folder), "a folder, not a file (it is created if needed)",
            error=RunFileError,
        )  # fmt: skip
    _writable_ancestor(folder, name)
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        raise reject(name, str(folder), "a folder you can write", error=RunFileError)
    return folder


def check_output_file(path: str | os.PathLike[str], name: str) -> FilePath:
    """Check, before any work, that a file can be written at ``path``.

    Raises:
        RunFileError: ``path`` is a folder, sits under a file, or is not writable.
    """
    path = FilePath(path)
    if path.is_dir():
        raise reject(name, str(path), "a file name (this is a folder)", error=RunFileError)
    _writable_ancestor(path, name)
    if path.exists() and not os.access(path, os.W_OK):
        raise reject(name, str(path), "a file you can write", error=RunFileError)
    return path


def fallback_folder(what: str = "run") -> FilePath:
    """Return a new, empty folder under the system's temporary directory."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return FilePath(tempfile.mkdtemp(prefix=f"{FALLBACK_PREFIX}{what}-{stamp}-"))
