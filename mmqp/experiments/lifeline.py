"""Worker processes that die with their coordinator.

Every process mmqp starts to run cells (the local ``spawn`` pool of
:mod:`mmqp.experiments.runner`) runs :func:`watch_parent` first, so that it ends
within about a second when the coordinator dies, however it dies (SIGKILL
included): a worker left running would finish its cell and lose the result,
since only the coordinator writes the results table.

Two guards, both installed by :func:`watch_parent`:

* on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (through ``ctypes``): the kernel
  kills the worker the moment the thread that started it ends;
* everywhere (the portable fallback, and a guard against the race of a parent that
  died before ``prctl`` ran): a daemon thread that polls ``os.getppid()`` every
  :data:`POLL_SECONDS` and ends the process once the parent pid is gone.

The parent-death signal follows the *thread* that started the worker: the pool's
workers are started by the thread iterating :func:`~mmqp.experiments.runner.run_cells`,
which outlives them. On Windows ``os.getppid()`` does not change when the parent
dies, so there the watch does nothing (no ``prctl`` either).

With every worker gone, the multiprocessing resource tracker (which the workers
hold open) reads end-of-file and exits too.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

__all__ = ["ORPHAN_EXIT_CODE", "POLL_SECONDS", "parent_death_signal", "watch_parent"]

#: Seconds between two looks at the parent pid.
POLL_SECONDS = 0.2

#: Exit status of a worker that ended because its coordinator died.
ORPHAN_EXIT_CODE = 75

#: ``PR_SET_PDEATHSIG`` of ``<linux/prctl.h>``.
_PR_SET_PDEATHSIG = 1


def parent_death_signal(signum: int = signal.SIGKILL) -> bool:
    """Ask the Linux kernel to send ``signum`` to this process when its parent dies.

    Returns:
        True if the request was accepted (Linux only; False elsewhere or on failure).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(signum), 0, 0, 0)) == 0
    except (OSError, AttributeError):  # pragma: no cover - depends on the platform
        return False


def _poll(parent: int, interval: float) -> None:
    while os.getppid() == parent:
        time.sleep(interval)
    os._exit(ORPHAN_EXIT_CODE)  # no clean-up: the coordinator, which writes results, is gone


def watch_parent(parent: int, interval: float = POLL_SECONDS) -> threading.Thread:
    """End this process soon after process ``parent`` (the coordinator) dies.

    The worker initializer of the local pool: sets the Linux parent-death signal
    and starts the polling thread (see the module docstring).

    Args:
        parent: Pid of the coordinator (its ``os.getpid()``, passed to the worker).
        interval: Seconds between two looks at the parent pid.

    Returns:
        The (daemon) polling thread.
    """
    parent_death_signal()
    thread = threading.Thread(
        target=_poll, args=(parent, interval), name="mmqp-lifeline", daemon=True
    )
    thread.start()
    return thread
