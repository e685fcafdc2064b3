"""A cell's warnings, counted: one line per cell and kind instead of one per tick.

A QP cell can warn on many ticks (``QP backend 'daqp' failed (... infeasible);
solving this tick again with the task slack``): printed as they come, hundreds of
them interleave with the progress bars and say nothing a count would not.
:func:`tally_warnings` collects the warnings mmqp's loggers emit while a cell runs,
grouped by logger and message template (the first message of each kept whole), and
by default keeps them from the log; with :data:`LOG_EACH` set in the environment
(``mmqp -v`` sets it, and worker processes inherit it) each is logged as well.
:func:`warning_lines` gives the one line per cell and kind that the commands print
once after the run, with the cause :func:`fallback_cause` reads from the Run: which
velocities of v = [u, ω, q̇_arm] were at a bound in most of the ticks where the QP fell
back (``150 fallback ticks, most with joint 3, joint 4 at a bound``).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from ..results.run import Run

__all__ = [
    "LOG_EACH",
    "WarningTally",
    "fallback_cause",
    "run_cause",
    "tally_warnings",
    "warning_lines",
]

#: Share of the fallback ticks a bound must hold a velocity in to be named as a cause.
CAUSE_SHARE = 0.5

#: Environment variable: when set (not empty), every warning of a cell is logged too.
LOG_EACH = "MMQP_LOG_EACH_WARNING"

#: The logger whose warnings are counted (mmqp's root logger).
PACKAGE_LOGGER = "mmqp"


class WarningTally(logging.Handler):
    """Counts warnings by (logger, message template); keeps the first message of each."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.counts: dict[tuple[str, str], int] = {}
        self.first: dict[tuple[str, str], str] = {}

    def emit(self, record: logging.LogRecord) -> None:
        """Count one record under its logger and message template."""
        key = (record.name, str(record.msg))
        self.counts[key] = self.counts.get(key, 0) + 1
        if key not in self.first:
            self.first[key] = record.getMessage()

    def records(self) -> list[dict[str, Any]]:
        """Return ``{"logger", "message", "count"}`` per kind, most frequent first."""
        kinds = sorted(self.counts, key=lambda k: -self.counts[k])
        return [{"logger": k[0], "message": self.first[k], "count": self.counts[k]} for k in kinds]


@contextlib.contextmanager
def tally_warnings() -> Iterator[WarningTally]:
    """Count mmqp's warnings inside the block; log them only with :data:`LOG_EACH` set."""
    package = logging.getLogger(PACKAGE_LOGGER)
    tally = WarningTally()
    propagate = package.propagate
    package.addHandler(tally)
    if not os.environ.get(LOG_EACH):
        package.propagate = False  # the tally is the only handler: nothing printed
    try:
        yield tally
    finally:
        package.removeHandler(tally)
        package.propagate = propagate


def _velocity_name(i: int) -> str:
    """V = [u, ω, q̇_arm]: the platform's two velocities, then the arm joints from 1."""
    return ("u", "ω")[i] if i < 2 else f"joint {i - 1}"


def fallback_cause(active: np.ndarray, fallback: np.ndarray) -> str | None:
    """Say which bounds held at the ticks where the QP fell back (None: no such tick).

    Args:
        active: (K, n) whether a bound held each velocity of v = [u, ω, q̇_arm].
        fallback: (K,) whether the tick fell back (slack retry or pseudo-inverse).
    """
    import numpy as np

    ticks = int(np.count_nonzero(fallback))
    if not ticks:
        return None
    share = active[fallback].mean(axis=0)
    held = [_velocity_name(int(i)) for i in np.flatnonzero(share >= CAUSE_SHARE)]
    if not held:
        return f"{ticks} fallback ticks, no bound held in most of them"
    return f"{ticks} fallback ticks, most with {', '.join(held)} at a bound"


def run_cause(run: Run) -> str | None:
    """:func:`fallback_cause` of a Run's logged ``active`` and ``status`` arrays."""
    import numpy as np

    from ..results.run import FALLBACK_CODES

    return fallback_cause(run["active"], np.isin(run["status"], FALLBACK_CODES))


def warning_lines(cells: Sequence[tuple[str, Sequence[Mapping[str, Any]], str]]) -> list[str]:
    """Return one line per cell and kind of warning: ``<cell>: <n>× <first message>``.

    Args:
        cells: (cell id, its tallied warnings, what its counters say, e.g. ``slack
            ticks 150, max slack 2.1e-03 m/s``, or "") per cell.
    """
    lines = []
    for cell, warnings, counters in cells:
        for w in warnings:
            notes = [n for n in (w.get("cause"), counters) if n]
            tail = f" [{'; '.join(notes)}]" if notes else ""
            lines.append(f"  {cell}: {w['count']}× {w['message']}{tail}")
    if lines:
        total = sum(w["count"] for _, ws, _ in cells for w in ws)
        lines.insert(
            0, f"warnings: {total} while the cells ran, once per kind (mmqp -v logs each):"
        )
    return lines
