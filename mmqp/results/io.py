"""Saving and loading Runs, with atomic writes (:mod:`mmqp.files.atomic`).

A Run saved to a folder is three files:

* ``run.npz``: every per-tick array, plus ``__meta__`` (JSON text: format
  version, scenario, summary, metadata). Loading needs only this file.
* ``summary.json``: the scenario, summary and metadata, for people and scripts.
* ``run.csv``: the main per-tick columns (time, progress, positions, error,
  speeds, solve time), for spreadsheets.

Every file is written to a temporary file and moved into place with
``os.replace``, so a reader never sees half a file; a Run's three files are
written as a set into a temporary sibling folder that then replaces the Run
folder by renames, so an interrupted save leaves the previous Run intact.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import os
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path as FilePath
from tokenize import TokenError
from typing import IO, Any

import numpy as np

from ..energy.summary import EnergySummary
from ..errors import RunFileError
from ..files.atomic import atomic_write, write_json
from ..files.outputs import check_output_folder
from .columns import COLUMNS, RUN_ARRAYS, csv_table
from .run import Run, RunSummary
from .ticklog import column_layout, iter_chunks

__all__ = [
    "RUN_FORMAT",
    "RUN_FORMAT_VERSION",
    "load_run",
    "save_run",
]

#: Identifies mmqp Run files.
RUN_FORMAT = "mmqp-run"

#: Version of the Run file layout; a file of another version is refused.
RUN_FORMAT_VERSION = 1

#: The fields of a Run file's header (others, from a newer mmqp, are ignored).
HEADER_FIELDS = ("format", "version", "scenario", "summary", "meta")

logger = logging.getLogger(__name__)

#: The arrays the columns of ``run.csv`` are made from (:func:`mmqp.results.columns.csv_table`).
CSV_ARRAYS = ("t", "s_d", "h", "h_d", "curvature", "v_d", "base", "v_c", "w", "solve_time")

#: What reading a damaged ``.npz`` can raise: zip and zlib errors, and (numpy parses
#: each member's header with tokenize and ast) TokenError or SyntaxError; a header
#: announcing a huge shape raises MemoryError.
CORRUPT_FILE_ERRORS = (
    zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError, KeyError,
    SyntaxError, TokenError, MemoryError, UnicodeError,
)  # fmt: skip

#: The figures of a Run's energy summary that readers need (the run summary table,
#: the viewer's legend); other figures are checked when present.
REQUIRED_ENERGY_FIELDS = (
    "energy", "energy_regen_bound", "charge", "mean_current", "mean_power", "peak_power",
)  # fmt: skip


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

    The three files are written as a set: into a temporary sibling folder, which
    then replaces ``folder`` by renames, so a reader (or a crash) sees the old Run
    or the new one, never a mix. ``folder`` must be new, empty or a Run folder
    (:func:`mmqp.files.outputs.check_output_folder`); the old Run's plots go with it.

    Returns:
        The path of ``run.npz``.

    Raises:
        RunFileError: ``folder`` is a file or holds files that are not a Run's.
        OSError: A write failed (the old Run, if any, is left intact).
    """
    folder = FilePath(folder)
    check_output_folder(folder, "folder")
    folder.parent.mkdir(parents=True, exist_ok=True)
    header = _header(run)
    staging = FilePath(tempfile.mkdtemp(prefix=f".{folder.name}.new-", dir=folder.parent))
    try:
        os.chmod(staging, 0o755)
        with atomic_write(staging / "run.npz", "wb") as f:
            _write_npz(f, header, run.arrays)
        write_json(staging / "summary.json", header)
        with atomic_write(staging / "run.csv") as f:
            _write_csv(run, f)
        _swap_in(staging, folder)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return folder / "run.npz"


def _swap_in(staging: FilePath, folder: FilePath) -> None:
    """Move the complete ``staging`` folder onto ``folder`` by renames."""
    if not folder.exists():
        os.rename(staging, folder)
        return
    old = FilePath(tempfile.mkdtemp(prefix=f".{folder.name}.old-", dir=folder.parent))
    os.rmdir(old)
    os.rename(folder, old)  # from here to the next rename, the old Run is in `old`
    try:
        os.rename(staging, folder)
    except BaseException:
        os.rename(old, folder)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _write_npz(f: IO[bytes], header: dict[str, Any], arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``run.npz`` (what ``np.savez_compressed`` writes) one chunk of ticks at a time.

    Each array is one deflated ``.npy`` member, streamed block by block
    (:func:`mmqp.results.ticklog.iter_chunks`), so a long run is never held whole in memory.
    """
    ticks = int(arrays["t"].shape[0])
    with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        with zf.open("__meta__.npy", "w", force_zip64=True) as member:
            np.lib.format.write_array(member, np.array(json.dumps(header)), allow_pickle=False)
        for key in arrays:
            row, dtype = column_layout(arrays, key)
            with zf.open(f"{key}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array_header_1_0(
                    member,
                    {
                        "descr": np.lib.format.dtype_to_descr(dtype),
                        "fortran_order": False,
                        "shape": (ticks, *row),
                    },
                )
                for block in iter_chunks(arrays, [key]):
                    member.write(np.ascontiguousarray(block[key]).data)


def _write_csv(run: Run, f: IO[str]) -> None:
    writer = csv.writer(f)
    for i, block in enumerate(iter_chunks(run.arrays, CSV_ARRAYS)):
        headers, table = csv_table(block)
        if i == 0:
            writer.writerow(headers)
        writer.writerows(table.tolist())
    if not run.ticks:
        writer.writerow(csv_table(run.arrays)[0])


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
                    "save Runs with mmqp.results.io.save_run or `mmqp run`"
                )
            header = json.loads(str(data["__meta__"]))
            arrays = {key: data[key] for key in data.files if key != "__meta__"}
    except RunFileError:
        raise
    except CORRUPT_FILE_ERRORS as exc:
        raise RunFileError(
            f"Run file {str(path)!r} is truncated or corrupt ({type(exc).__name__}: {exc})"
        ) from exc
    return _run_from(str(path), header, arrays)


def _run_from(where: str, header: Any, arrays: dict[str, np.ndarray]) -> Run:
    """Check a loaded header and arrays; return the Run."""
    if not isinstance(header, dict):
        raise RunFileError(
            f"{where!r}: the header is a JSON {type(header).__name__}; an mmqp Run's is an object"
        )
    if header.get("format") != RUN_FORMAT:
        raise RunFileError(f"{where!r} is not an mmqp Run (format {header.get('format')!r})")
    if header.get("version") != RUN_FORMAT_VERSION:
        raise RunFileError(
            f"Run file {where!r} has format version {header.get('version')!r}; this mmqp "
            f"reads version {RUN_FORMAT_VERSION} (re-run the scenario to regenerate it)"
        )
    extra = sorted(set(header) - set(HEADER_FIELDS))
    if extra:
        logger.warning("Run file %r: ignoring unknown header fields %s", where, ", ".join(extra))
    scenario = _object_field(where, header, "scenario")
    meta = _object_field(where, header, "meta")
    summary = _summary(where, _object_field(where, header, "summary"))
    missing = [key for key in RUN_ARRAYS if key not in arrays]
    if missing:
        raise RunFileError(f"Run file {where!r} lacks the arrays {', '.join(missing)}")
    _check_shapes(where, arrays, meta)
    for array in arrays.values():
        array.flags.writeable = False
    return Run(scenario, arrays, summary, meta)


def _object_field(where: str, header: dict[str, Any], key: str) -> dict[str, Any]:
    if key not in header:
        raise RunFileError(f"Run file {where!r}: the header has no {key!r} field")
    value = header[key]
    if not isinstance(value, dict):
        raise RunFileError(
            f"Run file {where!r}: header field {key!r} is a JSON {type(value).__name__}; "
            "accepted: an object"
        )
    return value


def _summary(where: str, data: dict[str, Any]) -> RunSummary:
    """Build the RunSummary: unknown fields ignored, missing optional ones defaulted."""
    fields = {f.name: f for f in dataclasses.fields(RunSummary)}
    extra = sorted(set(data) - set(fields))
    if extra:
        logger.warning("Run file %r: ignoring unknown summary fields %s", where, ", ".join(extra))
    values = {key: value for key, value in data.items() if key in fields}
    for name, field in fields.items():
        if name in values:
            continue
        if field.default is not dataclasses.MISSING:
            continue  # an optional field an older mmqp did not write: its default
        raise RunFileError(f"Run file {where!r}: the summary has no {name!r} field")
    for name, value in values.items():
        _check_summary_type(where, name, str(fields[name].type), value)
    return RunSummary(**values)


#: What each annotation of :class:`~mmqp.results.run.RunSummary` accepts in a Run file's JSON.
_SUMMARY_TYPES: dict[str, tuple[str, tuple[type, ...]]] = {
    "str": ("a string", (str,)),
    "int": ("an integer", (int,)),
    "float": ("a number", (int, float)),
    "float | None": ("a number or null", (int, float, type(None))),
    "dict[str, Any] | None": ("an object or null", (dict, type(None))),
}


def _check_summary_type(where: str, name: str, annotation: str, value: Any) -> None:
    """Raise unless a summary value has the JSON type its field declares."""
    if annotation not in _SUMMARY_TYPES:
        return  # a field type this check does not know: RunSummary takes it as is
    accepted, types = _SUMMARY_TYPES[annotation]
    if isinstance(value, bool) or not isinstance(value, types):
        raise RunFileError(
            f"Run file {where!r}: summary field {name!r} is {json.dumps(value)[:40]}; "
            f"accepted: {accepted}"
        )
    if isinstance(value, dict) and value:  # the energy meter's summary
        _check_energy(where, value)


def _check_energy(where: str, energy: dict[str, Any]) -> None:
    """Raise unless the figures of an energy summary have the types EnergySummary declares."""
    for field in dataclasses.fields(EnergySummary):
        annotation = str(field.type)
        if annotation not in ("float", "float | None"):
            continue
        if field.name not in energy:
            if field.name in REQUIRED_ENERGY_FIELDS:
                raise RunFileError(
                    f"Run file {where!r}: the energy summary has no {field.name!r} field"
                )
            continue  # a figure an older mmqp did not write
        _check_summary_type(where, f"energy.{field.name}", annotation, energy[field.name])


def _check_shapes(where: str, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Check every known array against :data:`mmqp.results.columns.COLUMNS`."""
    K = arrays["t"].shape[0] if arrays["t"].ndim == 1 else None
    if K is None:
        raise RunFileError(
            f"Run file {where!r}: array 't' has shape {arrays['t'].shape}; accepted: (K,)"
        )
    sizes: dict[str, int | None] = {
        "nq": _size(meta.get("nq"), arrays.get("q"), 1),
        "n": _size(meta.get("n"), arrays.get("v_c"), 1),
        "actuators": _size(None, arrays.get("tau_m"), 1),
    }
    for column in COLUMNS:
        array = arrays.get(column.name)
        if array is None:
            continue
        expected = (K, *(sizes.get(d, d) if isinstance(d, str) else d for d in column.shape))
        if array.shape != expected:
            shown = "(" + ", ".join(str(d) for d in expected) + ("," if len(expected) == 1 else "")
            raise RunFileError(
                f"Run file {where!r}: array {column.name!r} has shape {array.shape}; "
                f"accepted: {shown}) (K = {K} ticks, as 't')"
            )


def _size(declared: Any, array: np.ndarray | None, axis: int) -> int | None:
    if isinstance(declared, int) and not isinstance(declared, bool):
        return declared
    if array is not None and array.ndim > axis:
        return int(array.shape[axis])
    return None
