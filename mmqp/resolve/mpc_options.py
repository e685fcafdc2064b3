"""The ``mpc`` resolver's defaults and ranges (no heavy import: the Scenario reads them)."""

from __future__ import annotations

__all__ = ["DEFAULT_HORIZON", "DEFAULT_STEPS", "MAX_STEPS"]

#: Default horizon of the ``mpc`` resolver [s].
DEFAULT_HORIZON = 1.5

#: Default number of steps over the horizon.
DEFAULT_STEPS = 10

#: Most steps accepted (the QP grows with N; see docs/mpc.md for the tick time).
MAX_STEPS = 40
