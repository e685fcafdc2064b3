"""The point set of a path: read from a file, checked, repeated points dropped.

:func:`read_points` returns the (N, 3) points x, y, z [m] of a ``.npy`` file or
a CSV / whitespace-separated text file as they are written;
:func:`checked_points` checks an array of them (shape, finite numbers) and
:func:`drop_repeats` drops repeated consecutive points and a last point that
repeats the first, and :func:`measure` decides whether the polyline through
them is a loop and measures it. :class:`mmqp.path.Path` builds on them (and logs what was
dropped). Every failure is a :class:`~mmqp.errors.PathError`, naming the file
(and the line, for text) or the offending row.
"""

from __future__ import annotations

import logging
import mmap
from array import array
from pathlib import Path as FilePath
from tokenize import TokenError
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import PathError

logger = logging.getLogger(__name__)

__all__ = [
    "CLOSED_GAP_FACTOR",
    "DUPLICATE_TOLERANCE",
    "END_CHORDS",
    "MIN_POINTS",
    "NEAR_DUPLICATE_FRACTION",
    "NPY_SUFFIX",
    "Repeats",
    "checked_points",
    "chord_lengths",
    "distinct_points",
    "drop_repeats",
    "measure",
    "merge_near_duplicates",
    "read_points",
]

MIN_POINTS = 3
"""Fewest distinct points a path may have (three are needed for a curvature)."""

DUPLICATE_TOLERANCE = 1e-12
"""Relative tolerance for repeated points: two consecutive points closer than
``DUPLICATE_TOLERANCE × max(1 m, largest |coordinate|)`` are one point (so
1e-12 m for a path within a metre of the origin)."""

CLOSED_GAP_FACTOR = 2.0
"""``closed=None`` treats a path as closed when the gap from its last point back
to its first is at most this many local chords (:data:`END_CHORDS`)."""

END_CHORDS = 10
"""Chords at each end of a point set whose median is its local chord there; the
closing gap is compared with the larger of the two, so that a loop sampled
densely in one place and sparsely in another is still found closed."""

NEAR_DUPLICATE_FRACTION = 1e-3
"""Two consecutive points whose chord is shorter than this fraction of the
longer chord next to it are one measured point given twice (e.g. by a CSV's
rounding): they are merged into their mean, since a chord that short makes
the curvature meaningless. Graded sampling (chords that change gradually, by
any total ratio) is kept."""

#: File suffix read as a NumPy array (any other file is read as text).
NPY_SUFFIX = ".npy"

#: Columns of a point file: x, y, z [m].
COLUMNS = 3

#: Chords :func:`chord_lengths` measures at a time (its temporaries: about 64 bytes a chord).
CHORD_BLOCK = 65_536


def chord_lengths(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N − 1,) lengths of the chords between consecutive points (N, 3) [m].

    The same values as ``np.linalg.norm(np.diff(pts, axis=0), axis=1)``, computed
    :data:`CHORD_BLOCK` chords at a time so that a huge point set needs no
    (N, 3) temporaries.
    """
    n = max(pts.shape[0] - 1, 0)
    chords = np.empty(n)
    for lo in range(0, n, CHORD_BLOCK):
        hi = min(lo + CHORD_BLOCK, n)
        chords[lo:hi] = np.linalg.norm(np.diff(pts[lo : hi + 1], axis=0), axis=1)
    return chords


def _is_number(field: str) -> bool:
    """Whether a text field parses as a float."""
    try:
        float(field)
    except ValueError:
        return False
    return True


#: Lines read ahead for the layout of a text file (blank lines, a header, the first row).
LAYOUT_LINES = 64


def _layout(file: FilePath) -> tuple[int, str | None] | None:
    """Rows to skip (a header) and the column delimiter of a plain text file of numbers.

    Returns:
        ``(skip, delimiter)`` (``","`` or None for whitespace) from the first
        non-blank lines, or None when the file does not start like a plain
        table of three numbers a row (it is left to the line parser).
    """
    skip = 0
    with file.open(encoding="utf-8") as stream:
        for lineno, raw in enumerate(stream, start=1):
            if lineno > LAYOUT_LINES:
                return None
            line = raw.strip()
            if not line:
                continue
            fields = [f.strip() for f in line.split(",")] if "," in line else line.split()
            if len(fields) == COLUMNS and all(_is_number(f) for f in fields):
                return skip, ("," if "," in line else None)
            if skip or any(_is_number(f) for f in fields):
                return None  # a second header, or a malformed row
            skip = lineno
    return None


def _fast_text(file: FilePath) -> NDArray[np.float64] | None:
    """Read a plain table of three numbers a row with NumPy's C reader (no text copy).

    The common case of a large file: an optional header, one delimiter, no
    comments. Anything else (a ``#`` anywhere, mixed delimiters, a bad row, an
    unreadable file) returns None and is left to :func:`_parse_text`'s line
    parser, which accepts the same files and names the line of an error.
    """
    try:
        with file.open("rb") as stream, mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ) as m:
            if m.find(b"#") != -1:
                return None
        layout = _layout(file)
        if layout is None:
            return None
        data = np.loadtxt(
            file, delimiter=layout[1], skiprows=layout[0], ndmin=2, dtype=np.float64,
            encoding="utf-8", comments=None,
        )  # fmt: skip
    except (OSError, ValueError, UnicodeDecodeError):  # mmap of an empty file: ValueError
        return None
    return data if data.shape[1] == COLUMNS and data.shape[0] > 0 else None


def _parse_text(file: FilePath) -> NDArray[np.float64]:
    """Read x, y, z columns from a CSV or whitespace-separated text file.

    Blank lines and lines starting with ``#`` are skipped; the first other line
    may be a header (it is skipped if none of its fields is a number, so that a
    malformed first row of numbers is reported, not taken for a header).

    Args:
        file: text file to read.

    Returns:
        (N, 3) points [m].

    Raises:
        PathError: the file cannot be read or a line is not three numbers.
    """
    fast = _fast_text(file)
    if fast is not None:
        return fast
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(f"cannot read path file '{file}': {exc}") from exc
    values_read = array("d")  # 8 bytes a number: a list of row lists took ~20 times that
    header_allowed = True
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")] if "," in line else line.split()
        try:
            if len(fields) != COLUMNS:
                raise ValueError(f"{len(fields)} columns")
            values = [float(f) for f in fields]
        except ValueError as exc:
            if header_allowed and not any(_is_number(f) for f in fields):
                header_allowed = False
                continue
            raise PathError(
                f"path file '{file}' line {lineno}: cannot parse {line!r} ({exc}); "
                "expected three numbers x, y, z [m] separated by commas or whitespace"
            ) from exc
        header_allowed = False
        values_read.extend(values)
    if not values_read:
        raise PathError(f"path file '{file}' holds no rows of three numbers x, y, z [m]")
    return np.frombuffer(values_read, dtype=float).reshape(-1, COLUMNS).copy()


def _load_npy(file: FilePath) -> NDArray[np.float64]:
    """Read the (N, 3) array of a ``.npy`` file (no pickles)."""
    try:
        data = np.load(file, allow_pickle=False)
    except (OSError, ValueError, EOFError, SyntaxError, TokenError, MemoryError) as exc:
        # a corrupt header: numpy parses it with tokenize/ast (TokenError, SyntaxError)
        raise PathError(f"cannot read path file '{file}' as .npy: {exc}") from exc
    if data.ndim != 2 or data.shape[1] != COLUMNS:
        raise PathError(
            f"path file '{file}' holds an array of shape {data.shape}; "
            "expected an (N, 3) array of x, y, z [m]"
        )
    return data


def read_points(file: FilePath) -> NDArray[np.float64]:
    """Read the points of a ``.npy`` file or a CSV / whitespace-separated text file.

    A ``.npy`` file holds an (N, 3) array. Any other file is text: three
    numeric columns x, y, z [m] separated by commas or whitespace, an optional
    one-line header, blank lines and ``#`` comment lines ignored.

    Args:
        file: The file.

    Returns:
        (N, 3) points x, y, z [m], not yet validated as a path.

    Raises:
        PathError: the file does not exist or cannot be parsed (the message
            names the file and line).
    """
    if not file.is_file():
        raise PathError(
            f"path file '{file}' does not exist or is not a file (expected a .npy file with an "
            "(N, 3) array or a CSV/text file with columns x, y, z [m])"
        )
    if file.suffix.lower() == NPY_SUFFIX:
        return _load_npy(file)
    return _parse_text(file)


def checked_points(points: ArrayLike, *, copy: bool = True) -> NDArray[np.float64]:
    """Return a fresh (N, 3) float copy of ``points`` (N ≥ 1) after checking it.

    Args:
        points: (N, 3) x, y, z [m].
        copy: False to take over ``points`` itself when it is already a float
            array (the caller owns it, e.g. just read from a file).

    Raises:
        PathError: not numeric, not (N, 3), a NaN or inf coordinate (the message
            names the first bad row), or no point at all.
    """
    try:
        pts = np.array(points, dtype=float, copy=True if copy else None)
    except (TypeError, ValueError) as exc:
        raise PathError(
            f"points must be an (N, 3) array of numbers x, y, z [m]; got "
            f"{type(points).__name__} that is not numeric ({exc})"
        ) from exc
    if pts.ndim != 2 or pts.shape[1] != COLUMNS:
        raise PathError(f"points must be an (N, 3) array of x, y, z [m]; got shape {pts.shape}")
    finite = np.isfinite(pts).all(axis=1)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        kind = "NaN" if np.isnan(pts[row]).any() else "inf"
        raise PathError(
            f"points[{row}] = {pts[row].tolist()} contains {kind}; every coordinate "
            "must be a finite number [m]"
        )
    if pts.shape[0] == 0:
        raise PathError(f"a path needs at least {MIN_POINTS} distinct points; got 0")
    return pts


class Repeats(NamedTuple):
    """A point set with its repeated points dropped (see :func:`drop_repeats`).

    Attributes:
        points: (N, 3) distinct consecutive points [m].
        dropped: How many repeated consecutive points were dropped.
        tolerance: Distance under which two points are one [m].
        repeats_first: Whether a last point repeating the first was dropped too
            (the path is then closed); not counted in ``dropped``.
    """

    points: NDArray[np.float64]
    dropped: int
    tolerance: float
    repeats_first: bool


def drop_repeats(pts: NDArray[np.float64], closed: bool | None) -> Repeats:
    """Drop repeated consecutive points, and a last point repeating the first.

    Args:
        pts: (N, 3) checked points [m] (:func:`checked_points`).
        closed: The path's ``closed`` setting: False keeps a last point that
            repeats the first (the path goes back to its start and ends there).

    Returns:
        The distinct points, what was dropped and the tolerance used.
    """
    n_given = pts.shape[0]
    tol = DUPLICATE_TOLERANCE * max(1.0, float(np.max(np.abs(pts))))
    while pts.shape[0] > 1:
        keep = np.concatenate(([True], chord_lengths(pts) >= tol))
        if keep.all():
            break
        pts = pts[keep]
    n_dropped = n_given - pts.shape[0]
    repeats_first = bool(
        closed is not False and pts.shape[0] > 1 and np.linalg.norm(pts[-1] - pts[0]) < tol
    )
    if repeats_first:
        pts = pts[:-1]
    return Repeats(pts, n_dropped, tol, repeats_first)


def merge_near_duplicates(pts: NDArray[np.float64]) -> tuple[NDArray[np.float64], int, float]:
    """Merge runs of near-duplicate consecutive points into their means.

    A chord is a near-duplicate when it is shorter than
    :data:`NEAR_DUPLICATE_FRACTION` of the longer of the chords before and
    after it.

    Args:
        pts: (N, 3) distinct consecutive points [m] (:func:`drop_repeats`), N ≥ 3.

    Returns:
        ``(points, merged, longest)``: the points with each run of points
        joined by near-duplicate chords replaced by their mean, how many points
        were removed that way, and the longest near-duplicate chord [m] (0 if
        none).
    """
    chords = chord_lengths(pts)
    neighbour = np.maximum(
        np.concatenate(([0.0], chords[:-1])), np.concatenate((chords[1:], [0.0]))
    )
    near = chords < NEAR_DUPLICATE_FRACTION * neighbour
    if not near.any():
        return pts, 0, 0.0
    tol = float(chords[near].max())
    new_run = np.concatenate(([True], ~near))
    group = np.cumsum(new_run) - 1
    count = np.bincount(group)
    merged = np.column_stack([np.bincount(group, weights=pts[:, c]) for c in range(3)])
    return merged / count[:, None], int(pts.shape[0] - count.size), tol


def measure(
    pts: NDArray[np.float64], closed: bool | None
) -> tuple[bool, NDArray[np.float64], NDArray[np.float64], float]:
    """Decide whether the polyline through ``pts`` is a loop, and measure it.

    Args:
        pts: (N, 3) distinct consecutive points [m].
        closed: True, False, or None to detect a loop: closed if the gap from the
            last point to the first is at most :data:`CLOSED_GAP_FACTOR` × the
            larger local chord at the two ends (:data:`END_CHORDS`).

    Returns:
        ``(closed, seg, s, length)``: whether the polyline is a loop, the (M,)
        chord lengths (M = N with the closing chord, else N − 1) [m], the (N,)
        arc length at each point [m] and the length [m].
    """
    closing = float(np.linalg.norm(pts[0] - pts[-1]))
    chords = chord_lengths(pts)
    if closed is None:
        local = max(float(np.median(chords[:END_CHORDS])), float(np.median(chords[-END_CHORDS:])))
        closed = bool(closing <= CLOSED_GAP_FACTOR * local)
    closed = bool(closed)
    seg = np.append(chords, closing) if closed else chords
    s = np.concatenate(([0.0], np.cumsum(chords)))
    length = float(s[-1] + closing) if closed else float(s[-1])
    return closed, seg, s, length


def distinct_points(
    points: ArrayLike, closed: bool | None, *, copy: bool = True
) -> tuple[NDArray[np.float64], bool]:
    """Check a point set, drop repeated points and merge near-duplicates (logged).

    Args:
        points: (N, 3) x, y, z [m] in order along the path.
        closed: The path's ``closed`` setting (see :func:`drop_repeats`).
        copy: False to take over ``points`` (see :func:`checked_points`).

    Returns:
        ``(points, repeats_first)``: a fresh (N, 3) array of distinct
        consecutive points, and whether a last point repeating the first was
        dropped (the path is then closed).

    Raises:
        PathError: unusable points, or fewer than :data:`MIN_POINTS` left.
    """
    pts = checked_points(points, copy=copy)
    n_given = pts.shape[0]
    pts, n_dropped, tol, repeats_first = drop_repeats(pts, closed)
    if n_dropped:
        logger.warning(
            "dropped %d repeated consecutive point(s) (closer than %.3g m to the point "
            "before) from a path of %d points",
            n_dropped, tol, n_given,
        )  # fmt: skip
    if repeats_first:
        logger.info("last point repeats the first: dropped it and closed the path")
    n_merged = 0
    if pts.shape[0] >= MIN_POINTS:
        pts, n_merged, near = merge_near_duplicates(pts)
        if n_merged:
            logger.warning(
                "merged %d near-duplicate point(s) (chords up to %.3g m, under %.3g of the "
                "chord next to them) into their means",
                n_merged, near, NEAR_DUPLICATE_FRACTION,
            )  # fmt: skip
    if pts.shape[0] < MIN_POINTS:
        removed = n_dropped + n_merged
        extra = f" after dropping {removed} repeated point(s)" if removed else ""
        raise PathError(
            f"a path needs at least {MIN_POINTS} distinct points; got {pts.shape[0]}{extra}"
        )
    return pts, repeats_first
