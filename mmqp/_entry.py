"""The ``mmqp`` console script: Ctrl-C caught wherever it lands, even during imports.

The script imports :mod:`mmqp.cli` (NumPy and the parser, a few tenths of a
second) inside :func:`main`, so a Ctrl-C typed while it loads prints one line
and exits 130 instead of a ``KeyboardInterrupt`` traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["EXIT_INTERRUPTED", "main"]

#: Exit status after Ctrl-C (128 + SIGINT), as :data:`mmqp.cli._shared.EXIT_INTERRUPTED`.
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``mmqp``; return its exit code (130 after Ctrl-C, at any point)."""
    try:
        from .cli import main as cli_main

        return cli_main(argv)
    except KeyboardInterrupt:
        print("mmqp: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
