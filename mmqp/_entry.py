"""The ``mmqp`` console script: Ctrl-C caught wherever it lands, even during imports.

The script imports :mod:`mmqp.cli` (NumPy and the parser, a few tenths of a
second) inside :func:`main`, so a Ctrl-C typed while it loads prints one line
and exits 130 instead of a ``KeyboardInterrupt`` traceback.

Before that import it asks the BLAS and OpenMP libraries for one thread each
(:data:`SINGLE_THREAD_ENVIRONMENT`, where the user set nothing): mmqp's
matrices are a few rows wide, so threads only add their start-up (the posture
search took 6.1 s with two OpenBLAS threads and 2.4 s with one on 2 cores),
and one thread keeps every reduction in one order.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

__all__ = ["EXIT_INTERRUPTED", "SINGLE_THREAD_ENVIRONMENT", "main"]

#: Thread counts the command sets where the environment does not (before NumPy loads).
SINGLE_THREAD_ENVIRONMENT = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}

#: Exit status after Ctrl-C (128 + SIGINT), as :data:`mmqp.cli._shared.EXIT_INTERRUPTED`.
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``mmqp``; return its exit code (130 after Ctrl-C, at any point)."""
    for key, value in SINGLE_THREAD_ENVIRONMENT.items():
        os.environ.setdefault(key, value)
    try:
        from .cli import main as cli_main

        return cli_main(argv)
    except KeyboardInterrupt:
        print("mmqp: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
