"""Saving and loading Runs, with atomic writes.

A Run saved to a folder is three files:

* ``run.npz``: every per-tick array, plus ``__meta__`` (JSON text: format
  version, scenario, summary, metadata). Loading needs only this file.
* ``summary.json``: the scenario, summary and metadata, for people and scripts.
* ``run.csv``: the main per-tick columns (time, progress, positions, error,
  speeds, solve time), for spreadsheets.

Every file is written to a temporary file in the same folder and moved into
place with ``os.replace``, so a reader never sees half a file and an
interrupted write leaves the previous version intact.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import IO, Any

import numpy as np

from .columns import RUN_ARRAYS, csv_table
from .errors import RunFileError
from .run import Run, RunSummary

__all__ = [
    "RUN_FORMAT",
    "RUN_FORMAT_VERSION",
    "atomic_write",
    "load_run",
    "save_run",
    "write_json",
]

#: Identifies mmqp Run files.
RUN_FORMAT = "mmqp-run"

#: Version of the Run file layout; a file of another version is refused.
RUN_FORMAT_VERSION = 1

#: Permissions of a new file (a replaced file keeps its own).
NEW_FILE_MODE = 0o644


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success move it onto ``path``.

    Args:
        path: Destination file.
        mode: ``"w"`` (text, UTF-8) or ``"wb"`` (binary).
    """
    path = FilePath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else NEW_FILE_MODE)
        text: dict[str, Any] = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **text) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically."""
    with atomic_write(path) as f:
        json.dump(data, f, indent=2, sort_keys=False)
        f.write("\n")


def _header(run: Run) -> dict[str, Any]:
    return {
        "format": RUN_FORMAT,
        "version": RUN_FORMAT_VERSION,
        "scenario": run.scenario,
        "summary": run.summary.to_dict(),
        "meta": run.meta,
    }


def save_run(run: Run, folder: str | os.PathLike[str]) -> FilePath:
    """Save a Run into ``folder`` (created if needed) as run.npz, summary.json and run.csv.

    Returns:
        The path of ``run.npz``.
    """
    folder = FilePath(folder)
    header = _header(run)
    buffer = io.BytesIO()
    # Any: numpy's stubs would match a **dict of arrays against allow_pickle: bool too.
    arrays: dict[str, Any] = run.arrays
    np.savez_compressed(buffer, __meta__=np.array(json.dumps(header)), **arrays)
    with atomic_write(folder / "run.npz", "wb") as f:
        f.write(buffer.getvalue())
    write_json(folder / "summary.json", header)
    with atomic_write(folder / "run.csv") as f:
        _write_csv(run, f)
    return folder / "run.npz"


def _write_csv(run: Run, f: IO[str]) -> None:
    headers, table = csv_table(run.arrays)
    writer = csv.writer(f)
    writer.writerow(headers)
    writer.writerows(table.tolist())


def load_run(path: str | os.PathLike[str]) -> Run:
    """Load a Run from its ``run.npz`` (or from the folder holding it).

    Raises:
        RunFileError: The file is missing, truncated, not a Run, or of another version.
    """
    path = FilePath(path)
    if path.is_dir():
        path = path / "run.npz"
    if not path.is_file():
        raise RunFileError(f"Run file {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            if "__meta__" not in data.files:
                raise RunFileError(
                    f"{str(path)!r} is not an mmqp Run (no __meta__ entry); "
                    "save Runs with mmqp.io.save_run or `mmqp run`"
                )
            header = json.loads(str(data["__meta__"]))
            arrays = {key: data[key] for key in data.files if key != "__meta__"}
    except RunFileError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise RunFileError(
            f"Run file {str(path)!r} is truncated or corrupt ({type(exc).__name__}: {exc})"
        ) from exc
    if header.get("format") != RUN_FORMAT:
        raise RunFileError(f"{str(path)!r} is not an mmqp Run (format {header.get('format')!r})")
    if header.get("version") != RUN_FORMAT_VERSION:
        raise RunFileError(
            f"Run file {str(path)!r} has format version {header.get('version')!r}; this mmqp "
            f"reads version {RUN_FORMAT_VERSION} (re-run the scenario to regenerate it)"
        )
    missing = [key for key in RUN_ARRAYS if key not in arrays]
    if missing:
        raise RunFileError(f"Run file {str(path)!r} lacks the arrays {', '.join(missing)}")
    for array in arrays.values():
        array.flags.writeable = False
    return Run(header["scenario"], arrays, RunSummary(**header["summary"]), header["meta"])
