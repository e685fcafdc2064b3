"""The ``mpc`` resolver's defaults and ranges (no heavy import: the Scenario reads them)."""

from __future__ import annotations

__all__ = [
    "DEFAULT_HORIZON",
    "DEFAULT_PROXIMAL",
    "DEFAULT_SPEED",
    "DEFAULT_STEPS",
    "MAX_STEPS",
    "SPEED_CHOICES",
]

#: Default horizon of the ``mpc`` resolver [s].
DEFAULT_HORIZON = 1.5

#: Default number of steps over the horizon.
DEFAULT_STEPS = 10

#: Most steps accepted (the QP grows with N; see docs/mpc.md for the tick time).
MAX_STEPS = 40

#: Default weight μ of the pull of each step towards the shifted previous plan (N > 1).
#: Chosen by the chatter it removes, not by energy: without it the energy weighting's
#: first moves alternate tick to tick on the flower (a wrist joint's mean |Δv| 1.06 rad/s
#: against 0.04 for the per-tick QP); of 0.1, 1 and 10 only 10 brought every joint below
#: the per-tick QP's (0.026 rad/s). docs/mpc.md gives what it costs with W = I.
DEFAULT_PROXIMAL = 10.0

#: How the ``mpc`` resolver times its plan (``mpc_speed``): ``law``, the speed law's
#: v_d at every step; ``slower``, a progress speed per later step in [0, the law's v_d];
#: ``vmax``, a progress speed per later step in [0, v_max] (docs/mpc.md).
SPEED_CHOICES = ("law", "slower", "vmax")

#: Default ``mpc_speed``: the speed law's timing (docs/mpc.md gives the measurements).
DEFAULT_SPEED = "law"
