"""Atomic writes: a reader never sees half a file.

:func:`atomic_write` writes to a temporary file beside the destination and moves
it into place with ``os.replace`` once it is complete and flushed to disk;
:func:`write_json` writes indented JSON that way. Runs, caches, tables, figures
and reports are all written through it.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import IO, Any

__all__ = ["NEW_FILE_MODE", "atomic_write", "write_json"]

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
