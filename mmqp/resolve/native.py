"""The native path of the default backend: one ``daqp.Model`` per problem shape.

The model is set up on the first tick of a :class:`~mmqp.resolve.workspace.Workspace`
and then only ``update``-d (f, A, bounds; H = P never changes) from the
workspace's buffers, warm-started from the previous tick's working set unless
the workspace asks for a reset (after a failure, or every tick with
``warm_start=False``). daqp's exit flag is reliable: an active-set method solves
the KKT system of its final working set, so a flag of 1 means J v = b and the
bounds hold to ``primal_tol``; dependent or inconsistent rows give −6 or −1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

try:  # the default backend's native path; qpsolvers reports it missing otherwise
    import daqp
except ImportError:  # pragma: no cover - daqp is installed with mmqp[solvers]
    daqp = None

from .workspace import Workspace

__all__ = ["DAQP_EXITFLAGS", "solve_daqp"]

#: daqp exit flags (daqp's api constants).
DAQP_EXITFLAGS = {
    2: "soft-optimal",
    1: "optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration-limit",
    -5: "nonconvex",
    -6: "overdetermined-initial-working-set",
    -7: "time-limit",
}


def solve_daqp(ws: Workspace, settings: Mapping[str, Any]) -> tuple[np.ndarray | None, str]:
    """Solve the workspace's problem with its ``daqp.Model`` (set up on first use).

    Args:
        ws: The tick's problem data; its ``reset`` flag empties the working set.
        settings: daqp settings (given once, when the model is set up).

    Returns:
        ``(x, "ok")`` with x (N,) daqp's own array, or ``(None, status)`` with the
        exit flag.
    """
    sense = ws.sense.copy() if ws.reset else None
    if ws.model is None:
        ws.model = daqp.Model()
        ws.model.settings = {**settings}
        flag, _ = ws.model.setup(ws.P, ws.q, ws.A, ws.upper, ws.lower, sense)
        if flag < 0:
            ws.model = None
            return None, f"daqp setup exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})"
    elif sense is None:
        ws.model.update(f=ws.q, A=ws.A, bupper=ws.upper, blower=ws.lower)
    else:
        ws.model.update(f=ws.q, A=ws.A, bupper=ws.upper, blower=ws.lower, sense=sense)
    x, _, flag, _ = ws.model.solve()
    if flag <= 0:
        return None, f"daqp exitflag {flag} ({DAQP_EXITFLAGS.get(flag, 'unknown')})"
    return x, "ok"
