"""The results table of a sweep folder: resumable JSON lines, a CSV view and the manifest.

In the sweep's output folder:

* ``results.jsonl``: one JSON object per finished cell, appended as one line
  with a single write and ``fsync``. A finished cell is on disk before the next
  result is handled; a line cut short by a kill (the only damage a crash can do)
  is the last line, and is dropped on the next start (the rows before it are kept
  byte for byte). Rows are never rewritten.
* ``results.csv``: the table in spec order, rewritten atomically (temporary file
  + ``os.replace``) as results arrive.
* ``sweep.json``: the spec and its cells (index, key, swept values).
* ``.lock``: an exclusive ``flock`` while a sweep runs (a second sweep on the same
  folder is refused; the kernel releases it if the process is killed).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path as FilePath
from typing import Any

from ..files.atomic import atomic_write, write_json
from ..files.provenance import versions
from .keys import KEY_VERSION
from .runner import METRIC_KEYS, RESULTS_FORMAT, SweepError
from .sweep_spec import Cell, SweepSpec, jsonable
from .tabular import write_csv

__all__ = [
    "CSV_FILE",
    "CSV_REFRESH_SECONDS",
    "LOCK_FILE",
    "MANIFEST_FILE",
    "RESULTS_FILE",
    "TIMING_COLUMNS",
    "ResultsTable",
    "csv_columns",
    "varied_keys",
]

logger = logging.getLogger(__name__)

#: The rows, one JSON object a line.
RESULTS_FILE = "results.jsonl"

#: The rows as a table, in spec order.
CSV_FILE = "results.csv"

#: The spec and its cells.
MANIFEST_FILE = "sweep.json"

#: The lock a running sweep holds.
LOCK_FILE = ".lock"

#: Columns that measure wall time (they differ between runs of the same cell).
TIMING_COLUMNS = ("wall_time", "solve_time_median", "solve_time_p99")

#: Least time between two rewrites of results.csv while a sweep runs [s].
CSV_REFRESH_SECONDS = 2.0


class ResultsTable:
    """The results of a sweep folder: append-only JSON lines, one per finished cell.

    Args:
        folder: The sweep's output folder (created if needed).
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = FilePath(folder)
        self.path = self.folder / RESULTS_FILE

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's exclusive lock (refuse a second sweep on the same folder).

        Raises:
            SweepError: Another process holds the lock.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            yield
            return
        with open(self.folder / LOCK_FILE, "a+") as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                raise SweepError(
                    f"another sweep is running in {self.folder} (its lock is held); wait for "
                    "it or give another --out folder"
                ) from exc
            try:
                yield
            finally:
                fcntl.flock(f.fileno(), fcntl.LOCK_UN)

    def load(self) -> dict[str, dict[str, Any]]:
        """Return the finished rows by key, dropping a torn last line (see the module docstring).

        Raises:
            SweepError: A line other than the last is not valid JSON (the file was edited
                or damaged otherwise): its number is given.
        """
        if not self.path.is_file():
            return {}
        raw = self.path.read_bytes()
        lines = raw.split(b"\n")
        tail = lines.pop()  # bytes after the last newline: empty unless the write was cut
        rows: dict[str, dict[str, Any]] = {}
        good = 0
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                good += len(line) + 1
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError as exc:
                if number == len(lines) and not tail:
                    tail = line
                    break
                raise SweepError(
                    f"{self.path}:{number}: not a JSON row ({exc}); the table is damaged "
                    "beyond a cut last line; move the file away to start afresh"
                ) from exc
            good += len(line) + 1
            key = row.get("key")
            if key in rows:
                logger.warning(
                    "%s:%d: cell %s is there twice; keeping the first", self.path, number, key
                )
                continue
            rows[key] = row
        if tail:
            logger.warning(
                "%s: dropping a cut last line (%d bytes) left by an interrupted write",
                self.path,
                len(tail),
            )
            with atomic_write(self.path, "wb") as f:
                f.write(raw[:good])
        return rows

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row as one line (single write, then fsync)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        data = (json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n").encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                written = os.write(fd, view)
                view = view[written:]
            os.fsync(fd)
        finally:
            os.close(fd)

    def write_csv(self, cells: Sequence[Cell], rows: Mapping[str, Mapping[str, Any]]) -> FilePath:
        """Rewrite results.csv atomically: the finished ``rows`` (by key) in the cells' order."""
        varied = varied_keys(cells)
        body = (_csv_row(cell, rows[cell.key], varied) for cell in cells if cell.key in rows)
        return write_csv(self.folder / CSV_FILE, csv_columns(varied), body)

    def write_manifest(self, spec: SweepSpec, cells: Sequence[Cell]) -> None:
        """Write sweep.json: the spec, its cells (index, key, swept values) and the versions."""
        write_json(
            self.folder / MANIFEST_FILE,
            {
                "format": RESULTS_FORMAT,
                "version": KEY_VERSION,
                "spec": spec.to_dict(),
                "cells": [
                    {"index": c.index, "key": c.key, "values": dict(jsonable(list(c.values)))}
                    for c in cells
                ],
                "versions": versions(),
            },
        )

    def manifest(self) -> dict[str, Any]:
        """Return sweep.json.

        Raises:
            SweepError: The folder holds no sweep (no sweep.json).
        """
        path = self.folder / MANIFEST_FILE
        if not path.is_file():
            raise SweepError(
                f"{self.folder} holds no sweep ({MANIFEST_FILE} is missing); run `mmqp sweep "
                f"SPEC.toml --out {self.folder}` first"
            )
        return json.loads(path.read_text(encoding="utf-8"))


def csv_columns(varied: Sequence[str]) -> list[str]:
    """Return the columns of results.csv: index, key, status, the varied keys, the metrics."""
    return ["index", "key", "status", *varied, *METRIC_KEYS, "wall_time", "error"]


def _csv_row(cell: Cell, row: Mapping[str, Any], varied: Sequence[str]) -> list[Any]:
    metrics = row.get("metrics") or {}
    values = dict(cell.values)
    out = [cell.index, cell.key, str(row.get("status", ""))]
    out += [values.get(k) for k in varied]
    out += [metrics.get(k) for k in METRIC_KEYS]
    out += [row.get("wall_time"), row.get("error")]
    return out


def varied_keys(cells: Sequence[Cell]) -> list[str]:
    """Return the keys the cells vary, in order of first appearance."""
    keys: list[str] = []
    for cell in cells:
        for key, _ in cell.values:
            if key not in keys:
                keys.append(key)
    return keys
