"""Which ticks of a Run are drawn: decimated traces and playback, stroboscopic ghosts.

A Run of any length is drawn, never refused: :func:`decimate` keeps at most a
given number of evenly spaced ticks, the first and last included. The ghosts
stand at even arc-length spacing: :func:`strobe_targets` spreads the targets
s_j over the progress range shared by every Run, and :func:`strobe_ticks`
finds the first tick of each Run whose running maximum of s_d reaches them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mmqp.errors import ParameterError

__all__ = ["decimate", "strobe_targets", "strobe_ticks"]


def decimate(n_ticks: int, max_points: int) -> np.ndarray:
    """Return at most ``max_points`` tick indices of ``n_ticks``, evenly spaced, ends included.

    Args:
        n_ticks: Number of ticks (≥ 0).
        max_points: Largest number of indices (≥ 2).
    """
    if n_ticks <= max_points:
        return np.arange(n_ticks)
    return np.unique(np.round(np.linspace(0, n_ticks - 1, max_points)).astype(np.int64))


def strobe_targets(progress: Sequence[np.ndarray], n: int) -> np.ndarray:
    """Return ``n`` evenly spaced progress values s_j shared by every Run [m].

    Args:
        progress: Per Run, its (K,) progress s_d [m].
        n: Number of targets (0 gives none, 1 the start of the shared range).
    """
    if n == 0:
        return np.zeros(0)
    starts = [float(s[0]) for s in progress]
    ends = [float(np.max(s)) for s in progress]
    lo, hi = max(starts), min(ends)
    if hi < lo:
        raise ParameterError(
            f"the Runs share no progress range (starts {starts}, ends {ends} m); "
            "draw their ghosts separately"
        )
    if n == 1:
        return np.array([lo])
    return np.linspace(lo, hi, n)


def strobe_ticks(s_d: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Return, for each target s_j, the first tick whose running max of ``s_d`` reaches it.

    Args:
        s_d: (K,) progress along the path [m] (unwrapped; may dip back a little).
        targets: (n,) progress values [m].
    """
    reached = np.maximum.accumulate(np.asarray(s_d, dtype=float))
    ticks = np.searchsorted(reached, np.asarray(targets, dtype=float), side="left")
    return np.minimum(ticks, reached.shape[0] - 1).astype(np.int64)
