"""The ``mmqp`` command line: thin wrappers over the library, no logic of their own.

Each subcommand lives in its own module (``run``, ``paper``, ``compare``, ``params``,
``view``, ``bench``, ``bound``);
this module assembles the parser and runs the chosen command.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence

from .._version import __version__
from ..errors import MmqpError, SimulationError
from ._shared import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED
from .commands import add_commands, command_in

DESCRIPTION = """\
mmqp: energy-aware redundancy resolution for mobile manipulators.

A skid-steer platform carrying a 6-DOF arm keeps its end effector on a 3D path
(not parameterised in time) with the closed-form law of Acosta Nunez et al.
(2019), eq. (11): minimum norm plus a null-space term that favours arm motion
and high manipulability, with the speed lowered in curves. mmqp mirrors it with a
weighted QP under velocity, joint-range and acceleration limits, simulates the
robot's dynamics and meters the energy its eight motors draw.
"""


EPILOG = """\
examples:
  mmqp compare                          the main job: 6 resolvers x 3 speed laws on 4 paths
  mmqp compare --quick                  a compact subset (under a minute)
  mmqp paper                            the paper's experiments 1-3 beside its tables
  mmqp bound ellipse --distance 30      the least energy to cover 30 m of the ellipse
  mmqp run                              the paper's experiment-1 path, 100 m, ROC law
  mmqp run --path flower --speed-law constant --v-max 0.3
  mmqp run --robot tiago --path circle --distance 20 --out runs/tiago
  mmqp run --weights platform           platform motion 4x costlier than arm motion
  mmqp run --config examples/ellipse_energy_qp.toml
  mmqp sweep examples/sweep_gains.toml  a parallel sweep (resumes if interrupted)
  mmqp view runs/compare-*/runs/ellipse-roc-pinv --html view.html
  mmqp presets                          list the path presets and their formulas
  mmqp params                           the energy model's constants, sources and ranges
  mmqp bench --quick                    benchmark smoke test (seconds); full: mmqp bench

exit status:
  0    done (a Run is complete)
  1    the simulation failed (the partial Run is saved)
  2    bad input: a flag, file or value not accepted (nothing was computed)
  3    the run stalled: no progress along the path (the Run is saved)
  130  interrupted by Ctrl-C (what was computed is saved)
"""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Return the argument parser of the ``mmqp`` command.

    Args:
        command: Build only this command's sub-parser in full, importing its module
            (the others are listed by name and help); None builds every command.
    """
    parser = argparse.ArgumentParser(
        prog="mmqp",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--version",
        action="store_true",
        help="print the version and exit (with --verbose: also the packages, CPU, BLAS "
        "kernel and threads that figures depend on)",
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    add_commands(sub, command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``mmqp`` command; return its exit code."""
    command = "mmqp"
    try:
        parser = build_parser(command_in(sys.argv[1:] if argv is None else argv))
        args = parser.parse_args(argv)
        command = f"mmqp {args.command}" if args.command else command
        if args.version:
            print(version_text(verbose=args.verbose > 0))
            return 0
        level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
        logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
        if args.verbose:  # each cell's warnings logged, in worker processes too
            from ..experiments.cell_warnings import LOG_EACH

            os.environ.setdefault(LOG_EACH, "1")
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_BAD_INPUT
        return args.func(args)
    except MmqpError as exc:
        print(f"{command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED if isinstance(exc, SimulationError) else EXIT_BAD_INPUT
    except KeyboardInterrupt:
        # Ctrl-C wherever it lands (imports, building, saving): one line, no traceback.
        print(f"{command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def version_text(verbose: bool = False) -> str:
    """The text of ``mmqp --version``; with ``verbose``, what produced this machine's figures."""
    lines = [f"mmqp {__version__}"]
    if verbose:
        import json

        import numpy  # noqa: F401 - loads the BLAS library the record reports
        import scipy.linalg  # noqa: F401

        from ..files.provenance import machine, numerics, versions

        record = {"versions": versions(), "machine": machine()._asdict(), "numerics": numerics()}
        lines.append(json.dumps(record, indent=1))
    return "\n".join(lines)


__all__ = ["build_parser", "main", "version_text"]

logger = logging.getLogger("mmqp.cli")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
