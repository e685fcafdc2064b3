"""``python -m mmqp.cli``: the same as the ``mmqp`` command."""

import sys

from .._entry import main

sys.exit(main())
