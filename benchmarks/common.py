"""What every benchmark shares: the machine record, timing statistics, result files.

The folder ``benchmarks/`` is installed as the package ``mmqp.benchmarks`` (so that
``mmqp bench`` works from any install); the scripts in it import this module as
``mmqp.benchmarks.common``.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as dt
import io
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mmqp.files.provenance import package_versions as installed_versions

__all__ = [
    "ORDER_SEED",
    "PACKAGES",
    "cpu_model",
    "finite_or_none",
    "interleaved",
    "machine",
    "package_versions",
    "quiet_stdout",
    "timing_stats",
    "write_results",
]

#: Packages whose versions every benchmark records.
PACKAGES = (
    "mmqp", "numpy", "scipy", "pin", "qpsolvers", "daqp", "quadprog", "proxsuite",
    "piqp", "osqp", "clarabel", "pin-pink", "dask", "distributed",
)  # fmt: skip

#: Microseconds per second.
US = 1e6


def cpu_model() -> str:
    """Return the CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str]:
    """Return Python's version and the installed version of each package."""
    return {"python": platform.python_version(), **installed_versions(names)}


def machine() -> dict[str, Any]:
    """Return the record of where and when a benchmark ran (CPU, load, versions)."""
    try:
        load = list(os.getloadavg())
    except OSError:
        load = None
    return {
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "load_average": load,
        "versions": package_versions(),
    }


def timing_stats(seconds: Sequence[float]) -> dict[str, float]:
    """Return median, p99 and mean [µs] and the count n of durations ``seconds`` [s].

    Empty input gives NaNs and n = 0.
    """
    a = np.asarray(seconds, dtype=float) * US
    if a.size == 0:
        return {"median_us": math.nan, "p99_us": math.nan, "mean_us": math.nan, "n": 0}
    return {
        "median_us": float(np.median(a)),
        "p99_us": float(np.percentile(a, 99)),
        "mean_us": float(a.mean()),
        "n": int(a.size),
    }


#: Seed of the order in which :func:`interleaved` runs the methods of each state.
ORDER_SEED = 20191100


def interleaved(
    methods: dict[str, Callable[[int], object]],
    count: int,
    progress: Callable[[int], None] | None = None,
    before: Callable[[int], None] | None = None,
    seed: int = ORDER_SEED,
) -> dict[str, list[float]]:
    """Time each method once per state, in a seeded random order, and return the durations [s].

    State k runs every method on state k, in an order drawn afresh for each state,
    so that drift of the machine (another process, frequency scaling) hits all the
    methods alike, and no method always follows the same neighbour (whose cache
    footprint would bias it). The garbage collector is left to the caller.

    Args:
        methods: name → callable taking the state index.
        count: Number of states.
        progress: Called with the number of states done, every 500 states.
        before: Called (untimed) with the state index before its methods run.
        seed: Seed of the orders (the same seed gives the same orders).
    """
    names = list(methods)
    calls = [methods[name] for name in names]
    times: dict[str, list[float]] = {name: [] for name in names}
    columns = [times[name] for name in names]
    clock = time.perf_counter
    orders = (
        np.random.default_rng(seed)
        .permuted(np.tile(np.arange(len(calls)), (count, 1)), axis=1)
        .tolist()
    )
    for k, order in enumerate(orders):
        if before is not None:
            before(k)
        for i in order:
            call = calls[i]
            t0 = clock()
            call(k)
            columns[i].append(clock() - t0)
        if progress is not None and (k + 1) % 500 == 0:
            progress(k + 1)
    return times


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Send what C code prints on file descriptor 1 to /dev/null while in the block.

    OSQP 1.x prints "Polishing not needed ..." whatever its ``verbose`` setting;
    Python's own output is flushed first and restored after.
    """
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (e.g. a detached process): nothing to quiet
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def finite_or_none(value: Any) -> Any:
    """Replace non-finite floats (no JSON literal) by None, recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def write_results(
    out: Path, name: str, report: dict, header: list[str], rows: list[list[object]]
) -> None:
    """Write ``out/name.json`` (the report) and ``out/name.csv`` (header + rows), atomically."""
    from mmqp.files.atomic import atomic_write

    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / f"{name}.json") as f:
        json.dump(finite_or_none(report), f, indent=2, allow_nan=False)
        f.write("\n")
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    with atomic_write(out / f"{name}.csv") as f:
        f.write(buffer.getvalue())
