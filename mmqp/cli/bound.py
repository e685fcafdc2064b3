"""``mmqp bound PATH``: the optimal-control lower bound of a path, saved as a Run."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from ._shared import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, _DefaultsFormatter
from ._shared import add_option as add_scenario_option
from .commands import COMMANDS

if TYPE_CHECKING:
    from ..results.run import Run

#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []

#: Scenario options ``mmqp bound`` takes (the rest are the controllers' own).
BOUND_SCENARIO_OPTIONS = ("robot", "v_max", "T0", "gains", "ground", "params", "regeneration")

BOUND_DESCRIPTION = (
    "Compute the least energy the robot needs to traverse PATH (one lap of a closed path, "
    "the whole of an open one, or --distance) with its end effector within --tolerance of "
    "the path, the progress speed within --v-max and the wheel, joint and acceleration "
    "limits: direct multiple shooting by Ipopt (CasADi, `pip install mmqp[bound]`) on a "
    "reduced model (unicycle base + arm joints) whose cost is the energy meter's own "
    "per-actuator model, warm-started from a pinv + constant run. Prints the bound's "
    "energy (bus scope), time, mean speed and platform distance; saves it as a Run that "
    "`mmqp view` overlays on any other Run. --replay also replays the motion on the "
    "dynamic plant and meter and prints the model's error. Ctrl-C stops the solve and "
    "saves the last iterate. docs/bound.md."
)


def _add_bound_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..bound.problem import DEFAULT_MAX_ITER, DEFAULT_TOLERANCE

    p = sub.add_parser(
        "bound",
        help=COMMANDS["bound"].help,
        description=BOUND_DESCRIPTION,
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument("path", metavar="PATH", help="a path preset (mmqp presets) or a path file")
    p.add_argument(
        "--distance",
        type=float,
        default=None,
        help="progress along the path [m] (default: one lap, or an open path's length)",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE,
        help="largest end-effector distance from its path point [m]",
    )
    p.add_argument(
        "--intervals",
        type=int,
        default=None,
        help="shooting intervals (default: 20 per metre, at least 20)",
    )
    p.add_argument("--max-iter", type=int, default=DEFAULT_MAX_ITER, help="Ipopt iteration limit")
    p.add_argument(
        "--replay",
        action="store_true",
        help="replay the bound on the dynamic plant and meter; print the model's error",
    )
    p.add_argument(
        "--out", type=FilePath, default=None, help="output folder (default: runs/bound-PATH-...)"
    )
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    g = p.add_argument_group("robot, cap and plant (as mmqp run)")
    for name in BOUND_SCENARIO_OPTIONS:
        add_scenario_option(g, name)
    p.set_defaults(func=_cmd_bound)


def _settings(args: argparse.Namespace, overrides: dict[str, Any]) -> Any:
    """The scenario and bound settings the flags give (bad values: exit 2)."""
    from ..bound.problem import BoundSettings
    from ..checks import check_number
    from ..path.presets import load_path
    from ..scenario import Scenario

    scenario = Scenario(path=args.path, **overrides)
    path = load_path(scenario.path, noise=scenario.path_noise, closed=scenario.path_closed)
    distance = path.length if args.distance is None else args.distance
    longest = None if path.closed else path.length  # an open path ends
    check_number("--distance", distance, 0.0, longest, low_open=True, unit="m")
    check_number("--tolerance", args.tolerance, 0.0, low_open=True, unit="m")
    if args.intervals is not None:
        check_number("--intervals", args.intervals, 2, unit="intervals")
    check_number("--max-iter", args.max_iter, 1)
    settings = BoundSettings(
        distance=float(distance),
        v_max=scenario.v_max,
        tolerance=float(args.tolerance),
        intervals=args.intervals,
        max_iter=int(args.max_iter),
    )
    return scenario, settings


def _report(run: Run) -> str:
    import numpy as np

    info = run.meta["bound"]
    energy = run.summary.energy or {}
    duration = float(info["duration"])
    speeds = np.percentile(np.asarray(run["v_d"], dtype=float), (0, 50, 100))
    rows = [
        ("Ipopt status", f"{info['ipopt_status']} ({info['iterations']} iterations)", ""),
        ("solve time", f"{info['solve_time']:.1f}", "s"),
        ("energy (bus scope: every term)", f"{energy.get('energy', float('nan')):.1f}", "J"),
        ("energy per metre", f"{energy.get('energy', 0.0) / info['distance']:.2f}", "J/m"),
        ("time", f"{duration:.2f}", "s"),
        ("mean speed", f"{info['distance'] / duration:.3f}", "m/s"),
        ("progress speed min / median / max", " / ".join(f"{x:.3f}" for x in speeds), "m/s"),
        ("platform distance", f"{run.summary.platform_distance:.3f}", "m"),
        ("max tracking error", f"{run.summary.max_error * 1e3:.2f}", "mm"),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"  {name:<{width}}  {value} {unit}".rstrip() for name, value, unit in rows)


def _cmd_bound(args: argparse.Namespace) -> int:
    from ..bound import BoundSolveError, compute_bound, require_casadi
    from ..bound.compute import INFEASIBLE_STATUSES
    from ..files.outputs import check_output_folder
    from ..results.io import save_run

    require_casadi()  # the install hint before any work (exit 2)
    out = args.out or FilePath("runs") / time.strftime(f"bound-{FilePath(args.path).stem}-%H%M%S")
    check_output_folder(out)
    overrides = {
        name: getattr(args, name) for name in BOUND_SCENARIO_OPTIONS if hasattr(args, name)
    }
    scenario, settings = _settings(args, overrides)
    bar = _Bar(args.progress, settings.max_iter)
    try:
        result = compute_bound(scenario, settings, progress=bar.update_to)
    except BoundSolveError as exc:
        bar.close()  # before the messages (closing twice is harmless)
        if exc.run is not None:
            save_run(exc.run, out)
            print(f"saved the last iterate in {out}", file=sys.stderr)
        print(f"mmqp bound: error: {exc}", file=sys.stderr)
        status = exc.run.meta["bound"]["ipopt_status"] if exc.run is not None else ""
        if status == "interrupted":
            return EXIT_INTERRUPTED
        return EXIT_BAD_INPUT if status in INFEASIBLE_STATUSES else EXIT_FAILED
    finally:
        bar.close()  # on any other error or Ctrl-C too, so the one-line error stands alone
    save_run(result.run, out)
    title = f"bound of {scenario.robot} on {args.path}: {settings.distance:g} m, v_max "
    title += f"{settings.v_max:g} m/s, tolerance {settings.tolerance * 1e3:g} mm"
    print(title)
    print(_report(result.run))
    if args.replay:
        from ..bound import replay_bound
        from ..robot.file import open_robot

        replay = replay_bound(result.run, scenario, open_robot(scenario.robot))
        print(
            f"  replay on the dynamic plant: {replay.metered:.1f} J metered, model error "
            f"{100 * replay.relative_error:+.2f} %, end effector off the bound's by at most "
            f"{replay.max_deviation * 1e3:.1f} mm (open loop)"
        )
    print(f"\nbound saved in {out}/ (run.npz, summary.json, run.csv); its columns v_d and base")
    print("are the speed profile and the platform line; `mmqp view` overlays it on another Run")
    return EXIT_OK


class _Bar:
    """A tqdm bar over Ipopt's iterations (or nothing)."""

    def __init__(self, enabled: bool, total: int) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=total, unit="it", desc="Ipopt", disable=not enabled or None)

    def update_to(self, iteration: int) -> None:
        self._bar.update(max(0, iteration - self._bar.n))

    def close(self) -> None:
        self._bar.close()
