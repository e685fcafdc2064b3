"""``mmqp bench``: solve times per backend, the control tick, Pink, throughput."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path as FilePath
from typing import TYPE_CHECKING

from ._shared import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    _DefaultsFormatter,
    _name_list,
    _positive_float,
    _positive_int,
)
from .commands import COMMANDS

if TYPE_CHECKING:
    from ..benchmarks.suite import BenchSettings

#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []


def _add_bench_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..benchmarks.suite import QUICK, ROBOTS, SECTIONS, BenchSettings

    full = BenchSettings()
    p = sub.add_parser(
        "bench",
        help=COMMANDS["bench"].help,
        description=(
            "Measure, on the states of real runs of the paper robot and TIAGo: the cost of "
            "each stage of a control tick (Pinocchio fk + J, v0, eq. 11 and its "
            "np.linalg.pinv form, the limits, QP build and solve, the controller, eq. 24, "
            "the plant and the energy meter); every installed QP backend's solve time "
            "through qpsolvers and through its own API, with its accuracy (distance to "
            "eq. 11 with no bound, equality residual and bound violation with bounds "
            "active); Pink's solve_ik against mmqp's QP tick per backend; and the "
            "throughput of the kinematic and dynamic simulation of experiment 1 and of the "
            "default `mmqp compare`; the memory one controller tick allocates (tracemalloc). "
            "Every performance target (tick ratios, Pink per backend, real time, compare "
            "wall time) is printed with its value and met / not met, and the machine, CPU "
            "count and load average are recorded. Methods are interleaved state by state so "
            "that machine drift hits all alike; the targets are ratios within this one run. Writes "
            "bench.txt, bench.json (with versions, CPU and settings), bench.csv and bench.md. "
            "Exits with 1 if a backend returned a wrong solution (timing never fails it); "
            "Ctrl-C writes the sections finished so far and exits with 130."
        ),
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=(
            f"a smoke test of seconds: {QUICK.states} states from a {QUICK.run_distance:g} m "
            f"run, {QUICK.backend_problems} problems per backend, no compare matrix"
        ),
    )
    p.add_argument("--robots", type=_name_list, default=None, metavar="LIST",
                   help=f"comma-separated robots (default: {','.join(ROBOTS)})")  # fmt: skip
    p.add_argument(
        "--sections",
        type=_name_list,
        default=None,
        metavar="LIST",
        help=f"comma-separated sections of {','.join(SECTIONS)} (default: all; --quick: "
        "all but compare and rss)",
    )
    p.add_argument("--states", type=_positive_int, default=None,
                   help=f"tick states per robot (default: {full.states:,})")  # fmt: skip
    p.add_argument(
        "--backend-problems",
        type=_positive_int,
        default=None,
        metavar="N",
        help=f"problems per backend, robot and set (default: {full.backend_problems})",
    )
    p.add_argument("--pink-states", type=_positive_int, default=None, metavar="N",
                   help=f"states per backend for Pink (default: {full.pink_states})")  # fmt: skip
    p.add_argument("--memory-ticks", type=_positive_int, default=None, metavar="N",
                   help=f"ticks traced per controller (default: {full.memory_ticks:,}; "
                   f"--quick: {QUICK.memory_ticks})")  # fmt: skip
    p.add_argument("--run-distance", type=_positive_float, default=None, metavar="M",
                   help="length of the run the states come from [m] (default: "
                   f"{full.run_distance:g}; --quick: {QUICK.run_distance:g})")  # fmt: skip
    p.add_argument("--sim-distance", type=_positive_float, default=None, metavar="M",
                   help="distance of the throughput simulations [m] (default: "
                   f"{full.sim_distance:g}; --quick: {QUICK.sim_distance:g})")  # fmt: skip
    p.add_argument(
        "--compare-quick",
        action="store_true",
        help="time `mmqp compare --quick` instead of the full default matrix",
    )
    p.add_argument("--out", type=FilePath, default=None,
                   help="output folder (default: runs/bench-YYYYmmdd-HHMMSS)")  # fmt: skip
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    p.set_defaults(func=_cmd_bench)


def _settings(args: argparse.Namespace) -> BenchSettings:
    from ..benchmarks.suite import QUICK, BenchSettings

    base = QUICK if args.quick else BenchSettings()
    changes = {
        key: value
        for key, value in (
            ("robots", args.robots),
            ("sections", args.sections),
            ("states", args.states),
            ("backend_problems", args.backend_problems),
            ("pink_states", args.pink_states),
            ("memory_ticks", args.memory_ticks),
            ("run_distance", args.run_distance),
            ("sim_distance", args.sim_distance),
        )
        if value is not None
    }
    if args.compare_quick:
        changes["compare_quick"] = True
    return dataclasses.replace(base, **changes)


def _left_out(sections: tuple[str, ...]) -> str | None:
    """Return one line naming what a missing extra leaves out of ``sections``, or None."""
    from ..benchmarks.backends import backend_names
    from ..benchmarks.natives import NATIVE_BACKENDS
    from ..benchmarks.pink_baseline import pink_available

    parts, extras = [], []
    if "pink" in sections and not pink_available():
        parts.append("the pink section (pin-pink)")
        extras.append("bench")
    missing = [b for b in NATIVE_BACKENDS if b not in backend_names()]
    if {"backends", "pink"} & set(sections) and missing:
        parts.append(f"the backends {', '.join(missing)}")
        extras.append("solvers")
    if not parts:
        return None
    return (
        f"mmqp bench: not installed, so left out: {'; '.join(parts)}; "
        f'install with `pip install "mmqp[{",".join(extras)}]"`'
    )


def _cmd_bench(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..benchmarks.suite import run_bench
    from ..benchmarks.tables import format_bench, write_bench

    settings = _settings(args)  # ConfigError names a bad robot, section or count
    note = _left_out(settings.sections)
    if note is not None:
        print(note, file=sys.stderr)
    out = args.out or FilePath("runs") / time.strftime("bench-%Y%m%d-%H%M%S")
    n_robot = len({"stages", "memory", "backends", "pink"} & set(settings.sections))
    steps = len(settings.robots) * (n_robot + 1 if n_robot else 0)
    steps += sum(s in settings.sections for s in ("throughput", "compare", "rss"))
    bar = tqdm(total=steps, unit="step", disable=not args.progress, file=sys.stderr)
    seen: list[str] = []

    def progress(step: str) -> None:
        if seen:
            bar.update(1)
        seen.append(step)
        bar.set_description(step)

    try:
        report = run_bench(settings, progress=progress)
    finally:
        bar.update(steps - bar.n)
        bar.close()
    files = write_bench(report, out)
    print(format_bench(report))
    print(f"\nwrote {', '.join(str(p) for p in files.values())}")
    if report["error"] is not None:
        print(f"mmqp bench: stopped by an error: {report['error']}", file=sys.stderr)
        return EXIT_FAILED
    if report["interrupted"]:
        print("mmqp bench: interrupted; the finished sections are saved", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not report["correct"]:
        print("mmqp bench: a backend returned a wrong solution (see the table)", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
