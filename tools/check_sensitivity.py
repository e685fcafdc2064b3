"""Check that every cell of the quick comparison is well-posed: a 1e-12 m nudge moves nothing.

Each cell of ``mmqp compare --quick`` is simulated three times: as it is,
with its path raised by :data:`NUDGE`, and with the platform's start moved by
:data:`NUDGE` along x. A well-posed closed loop (a continuous control law,
solved exactly) moves its figures by about the nudge's size; a law that jumps
(a solver that flips between active sets on round-off, a threshold that a
tick's round-off crosses) moves them by percent. The check reports, per cell,
the largest relative change of the energy, the RMS and the max error, and
fails when one exceeds :data:`TOLERANCE`::

    python tools/check_sensitivity.py             # all 36 quick cells
    python tools/check_sensitivity.py --cells ellipse-constant-mpc sine-roc-qp

``tests/test_sensitivity.py`` runs it in CI.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence

import numpy as np

#: How far the platform's start is moved [m].
NUDGE = 1e-12

#: Largest relative change of a cell's energy, RMS and max error.
TOLERANCE = 1e-6

#: The figures compared.
FIGURES = ("energy", "rms_error", "max_error")


def figures(run) -> dict[str, float]:
    """The compared figures of a Run: bus energy [J], RMS and max error [m]."""
    s = run.summary
    energy = s.energy["energy"] if s.energy else float("nan")
    return {"energy": float(energy), "rms_error": s.rms_error, "max_error": s.max_error}


def nudged_path(path):
    """The same path with every point raised by :data:`NUDGE`."""
    from mmqp.path import Path

    return Path(path.points + np.array([0.0, 0.0, NUDGE]), closed=path.closed, name=path.name)


def sensitivity(scenario) -> dict[str, float]:
    """The largest relative change of each figure of one cell under either nudge.

    The two nudges: the path raised by :data:`NUDGE` (it moves everything built
    from the path, the posture search's target height among them), and the
    platform's start moved by :data:`NUDGE` along x.
    """
    from mmqp.build import build
    from mmqp.sim import simulate

    sim = build(scenario)
    base = figures(simulate(sim))
    q0 = sim.q0.copy()
    q0[0] += NUDGE
    moved = [
        figures(simulate(dataclasses.replace(build(scenario), q0=q0))),
        figures(simulate(build(scenario, path=nudged_path(sim.path)))),
    ]
    return {k: max(abs(m[k] - base[k]) / max(abs(base[k]), 1e-300) for m in moved) for k in FIGURES}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the check; print one line per cell; exit 1 if a cell moves too much."""
    from mmqp.experiments.compare_plan import compare_plan

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cells", nargs="*", help="cell ids (default: every quick cell)")
    parser.add_argument("--json", help="write the per-cell changes to this JSON file")
    args = parser.parse_args(argv)
    cells = [c for c in compare_plan(quick=True) if not args.cells or c.id in args.cells]
    report, worst = {}, 0.0
    for cell in cells:
        change = sensitivity(cell.scenario)
        report[cell.id] = change
        top = max(change.values())
        worst = max(worst, top)
        flag = "ok" if top < TOLERANCE else "MOVES"
        figures_text = " ".join(f"{k} {v:8.1e}" for k, v in change.items())
        print(f"{cell.id:32s} {figures_text}  {flag}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1, sort_keys=True)
    print(f"worst relative change {worst:.1e} (tolerance {TOLERANCE:g})")
    return 0 if worst < TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main())
