"""The per-tick log of a simulation: bounded memory, however long the run.

A run logs one row of every column of :data:`mmqp.results.columns.COLUMNS` per control
tick (about 430 bytes for the paper robot on the kinematic plant). :class:`TickLog`
keeps at most :data:`CHUNK_TICKS` rows in memory; when a run grows past that, each
full chunk is appended to one raw file per column in a private folder
(``mmqp-log-<pid>-…``, :mod:`mmqp.files.tempdirs`), so the memory a run needs stays
flat with its distance. A run that fits in one chunk never touches the disk.

:meth:`TickLog.arrays` returns the columns: a plain dict of read-only arrays for
a run held in memory, or :class:`SpilledArrays` for a spilled one, a read-only
mapping that reads a column from disk when asked for it and whose
:meth:`~SpilledArrays.chunks` walk the columns chunk by chunk (the summary and
:func:`mmqp.results.io.save_run` use :func:`iter_chunks`, so neither holds a whole long
run in memory). The folder is removed when the mapping is garbage-collected or
the interpreter exits; the next spill into the same parent folder removes the
folders of processes that were killed.
"""

from __future__ import annotations

import os
import shutil
import weakref
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np

__all__ = [
    "CHUNK_TICKS",
    "SPILL_PREFIX",
    "SpilledArrays",
    "TickLog",
    "column_layout",
    "iter_chunks",
]

#: Rows of the log held in memory at most; also the chunk size of :func:`iter_chunks`.
CHUNK_TICKS = 16384

#: Name prefix of the folders a spilled log lives in (followed by the owner's pid).
SPILL_PREFIX = "mmqp-log-"

#: Suffix of a spilled column's raw file (C order, no header).
RAW_SUFFIX = ".bin"

#: Smallest buffer a log starts with [rows].
MIN_ROWS = 64

Shapes = dict[str, tuple[tuple[int, ...], Any]]


class SpilledArrays(Mapping[str, np.ndarray]):
    """The columns of a spilled log: read from disk on demand, read-only.

    Args:
        folder: The folder of the raw column files (removed with this object).
        shapes: name -> (row shape, dtype) of every column.
        ticks: Number of rows K.
    """

    def __init__(self, folder: FilePath, shapes: Shapes, ticks: int) -> None:
        self._folder = folder
        self._shapes = {k: (tuple(s), np.dtype(d)) for k, (s, d) in shapes.items()}
        self._ticks = ticks
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(folder), True)

    @property
    def ticks(self) -> int:
        """Number of rows K of every column."""
        return self._ticks

    def _file(self, key: str) -> FilePath:
        return self._folder / f"{key}{RAW_SUFFIX}"

    def __getitem__(self, key: str) -> np.ndarray:
        """Return column ``key`` as a (K, …) read-only array read from disk."""
        shape, dtype = self._shapes[key]
        data = np.fromfile(self._file(key), dtype=dtype).reshape(self._ticks, *shape)
        data.flags.writeable = False
        return data

    def __iter__(self) -> Iterator[str]:
        return iter(self._shapes)

    def __len__(self) -> int:
        return len(self._shapes)

    def layout(self, key: str) -> tuple[tuple[int, ...], np.dtype[Any]]:
        """Return the row shape and dtype of column ``key`` (without reading it)."""
        return self._shapes[key]

    def chunks(
        self, keys: Iterable[str] | None = None, size: int = CHUNK_TICKS
    ) -> Iterator[dict[str, np.ndarray]]:
        """Yield dicts of consecutive row blocks of ``keys`` (all columns by default).

        Args:
            keys: The columns to read.
            size: Rows per block (the last block may be shorter).
        """
        names = list(self._shapes) if keys is None else list(keys)
        files = {k: open(self._file(k), "rb") for k in names}  # noqa: SIM115 (closed below)
        try:
            for start in range(0, self._ticks, size):
                rows = min(size, self._ticks - start)
                block = {}
                for key, f in files.items():
                    shape, dtype = self._shapes[key]
                    count = rows * int(np.prod(shape, dtype=np.int64))
                    block[key] = np.fromfile(f, dtype=dtype, count=count).reshape(rows, *shape)
                yield block
        finally:
            for f in files.values():
                f.close()

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle as a plain dict of arrays (the folder stays with this process)."""
        return (dict, ([(key, self[key]) for key in self],))

    def close(self) -> None:
        """Remove the folder now (the mapping is unusable afterwards)."""
        self._finalizer()


def column_layout(
    arrays: Mapping[str, np.ndarray], key: str
) -> tuple[tuple[int, ...], np.dtype[Any]]:
    """Return the row shape and dtype of a Run's array ``key`` (a spilled one is not read)."""
    if isinstance(arrays, SpilledArrays):
        return arrays.layout(key)
    array = arrays[key]
    return tuple(array.shape[1:]), array.dtype


def iter_chunks(
    arrays: Mapping[str, np.ndarray],
    keys: Iterable[str] | None = None,
    size: int = CHUNK_TICKS,
) -> Iterator[dict[str, np.ndarray]]:
    """Yield dicts of consecutive row blocks of a Run's arrays (views when in memory).

    A run of at most ``size`` ticks comes as one block holding the whole arrays.

    Args:
        arrays: A Run's arrays (a dict or :class:`SpilledArrays`).
        keys: The columns wanted (default: all).
        size: Rows per block.
    """
    if isinstance(arrays, SpilledArrays):
        yield from arrays.chunks(keys, size)
        return
    names = list(arrays) if keys is None else list(keys)
    ticks = int(arrays["t"].shape[0])
    for start in range(0, ticks, size):
        yield {key: arrays[key][start : start + size] for key in names}


class TickLog:
    """A per-tick log holding at most ``chunk`` rows in memory (see the module docstring).

    Args:
        shapes: name -> (row shape, dtype) of every column
            (:func:`mmqp.results.columns.log_shapes`).
        capacity: Expected number of ticks (the first buffer's size, up to ``chunk``).
        chunk: Rows held in memory before a chunk is spilled.
        where: Parent folder of the spill folder (default: the system's temporary
            directory).
    """

    def __init__(
        self,
        shapes: Shapes,
        capacity: int,
        *,
        chunk: int = CHUNK_TICKS,
        where: str | os.PathLike[str] | None = None,
    ) -> None:
        rows = int(min(max(capacity, MIN_ROWS), chunk))
        self._shapes = shapes
        self._chunk = chunk
        self._where = where
        self._data: dict[str, np.ndarray] = {
            k: np.zeros((rows, *s), dtype=d) for k, (s, d) in shapes.items()
        }
        self._rows = 0  # rows in the buffer
        self._folder: FilePath | None = None
        self._cleanup: weakref.finalize[Any, Any] | None = None
        self.size = 0

    def append(self, **row: object) -> None:
        """Log one tick: a value for every column."""
        if self._rows == next(iter(self._data.values())).shape[0]:
            self._make_room()
        k = self._rows
        for key, value in row.items():
            self._data[key][k] = value
        self._rows += 1
        self.size += 1

    def _make_room(self) -> None:
        held = self._rows
        if held < self._chunk:  # grow the buffer by doubling, up to one chunk
            rows = min(2 * held, self._chunk)
            for key, array in self._data.items():
                grown = np.zeros((rows, *array.shape[1:]), dtype=array.dtype)
                grown[:held] = array
                self._data[key] = grown
            return
        self._spill()

    def _spill(self) -> None:
        """Append the buffered rows to the raw column files; empty the buffer."""
        if self._folder is None:
            from ..files.tempdirs import private_folder  # only a long run spills

            self._folder = private_folder(SPILL_PREFIX, self._where)
            # removed if the run ends without handing its arrays on (an exception)
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(self._folder), True)
        for key, array in self._data.items():
            with open(self._folder / f"{key}{RAW_SUFFIX}", "ab") as f:
                array[: self._rows].tofile(f)
        self._rows = 0

    def last(self, key: str) -> float:
        """Return the last logged value of a scalar column."""
        return float(self._data[key][self._rows - 1])

    def arrays(self) -> Mapping[str, np.ndarray]:
        """Return every column with one row per logged tick (read-only).

        A log that never spilled returns a dict of arrays; a spilled one flushes its
        buffer and returns a :class:`SpilledArrays` (the log must not be appended to
        afterwards).
        """
        if self._folder is None:
            out = {}
            for key, array in self._data.items():
                a = array[: self._rows].copy()
                a.flags.writeable = False
                out[key] = a
            return out
        self._spill()
        self._data = {}
        folder, self._folder = self._folder, None
        if self._cleanup is not None:
            self._cleanup.detach()  # the mapping owns the folder from here
        return SpilledArrays(folder, self._shapes, self.size)
