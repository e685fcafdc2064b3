"""Benchmark a sweep on a Dask LocalCluster: 2 workers against 1.

Usage::

    python benchmarks/bench_sweep.py [--quick] [--out DIR] [--repeats N]

The sweep: a grid of 32 cells (``--quick``: 8) on the paper robot, dynamic plant
with the energy meter, ellipse path, ``--distance`` metres each (default 3 m;
quick 1 m): k ∈ {0.5, 1, 2, 3} × v_max ∈ {0.3, 0.4, 0.5, 0.6} × weights ∈
{identity, platform}, resolved by the QP. Each cell builds its simulation (robot,
posture of maximum manipulability, plant) and runs it, as ``mmqp sweep`` does.

For each worker count (1, then 2, alternating over ``--repeats`` rounds so that
machine drift hits both alike) a fresh ``distributed.LocalCluster(n_workers=n,
threads_per_worker=1, processes=True)`` is started and warmed up (every worker
imports mmqp and runs one 0.5 m cell, untimed); then
``mmqp.experiments.sweep.run_sweep(spec, <fresh folder>, scheduler=address)`` is
timed (wall clock), results streaming to disk as in real use. The speed-up is
the median 1-worker time over the median 2-worker time (target ≥ 1.7 on a
2-core machine). The two tables are checked equal (timing columns aside).

Results: a table on stdout, and ``bench_sweep.json`` + ``bench_sweep.csv`` in
``--out`` (default ``benchmarks/results/``), written atomically, with package
versions, the CPU model, the load average before and after, and the settings.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from mmqp.experiments.sweep import (
    TIMING_COLUMNS,
    SweepSpec,
    load_sweep_spec,
    run_cell,
    run_sweep,
)
from mmqp.experiments.tabular import csv_text
from mmqp.files.atomic import atomic_write
from mmqp.files.provenance import machine, versions
from mmqp.scenario import Scenario

#: The brief's target for 2 workers against 1.
TARGET_SPEEDUP = 1.7

#: Worker counts compared.
WORKER_COUNTS = (1, 2)

DEFAULT_OUT = Path(__file__).resolve().parent / "results"

SPEC = """\
[sweep]
name = "bench"

[base]
path = "ellipse"
distance = {distance}
resolver = "qp"
fallback = "slack"

[grid]
k = {k}
v_max = {v_max}
weights = ["identity", "platform"]
"""


def make_spec(folder: Path, quick: bool, distance: float) -> SweepSpec:
    """Write the benchmark's sweep spec into ``folder`` and load it."""
    k = [0.5, 2.0] if quick else [0.5, 1.0, 2.0, 3.0]
    v_max = [0.3, 0.5] if quick else [0.3, 0.4, 0.5, 0.6]
    path = folder / "bench_sweep.toml"
    path.write_text(SPEC.format(distance=distance, k=k, v_max=v_max), encoding="utf-8")
    return load_sweep_spec(path)


def table(folder: Path) -> list[dict[str, str]]:
    """Return the rows of a finished sweep's results.csv, timing columns left out."""
    with open(folder / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key in TIMING_COLUMNS:
            row.pop(key)
    return rows


def time_sweep(spec: SweepSpec, workers: int, scratch: Path, label: str) -> dict:
    """Run ``spec`` on a fresh LocalCluster of ``workers`` workers; return its wall time."""
    from distributed import Client, LocalCluster

    started = time.perf_counter()
    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with Client(cluster) as client:
            warm = Scenario(distance=0.5).to_dict()
            futures = [
                client.submit(run_cell, warm, None, pure=False, workers=[address])
                for address in client.scheduler_info()["workers"]
            ]
            client.gather(futures)
        startup = time.perf_counter() - started
        folder = scratch / label
        t0 = time.perf_counter()
        result = run_sweep(spec, folder, scheduler=cluster.scheduler_address)
        wall = time.perf_counter() - t0
    if result.computed != len(spec.cells()) or result.failed:
        raise RuntimeError(f"{label}: {result.computed} cells run, {result.failed} failed")
    cell_times = [float(r["wall_time"]) for r in result.rows.values()]
    return {
        "workers": workers,
        "wall_s": wall,
        "startup_s": startup,
        "cells": result.computed,
        "cell_mean_s": statistics.fmean(cell_times),
        "cell_sum_s": sum(cell_times),
        "folder": folder,
    }


#: Columns of bench_sweep.csv.
CSV_FIELDS = ("round", "workers", "cells", "wall_s", "startup_s", "cell_mean_s", "cell_sum_s")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Return the flags (``--help`` lists them)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="8 short cells, one round")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results folder")
    parser.add_argument("--repeats", type=int, default=None, help="rounds (default 2; quick 1)")
    parser.add_argument("--distance", type=float, default=None, help="metres per cell")
    return parser.parse_args(argv)


def run_rounds(spec: SweepSpec, repeats: int, scratch: Path) -> tuple[list[dict], bool]:
    """Time every worker count ``repeats`` times, alternating the order; return the samples.

    Returns:
        The samples, and whether every run gave the same table (timing columns aside).
    """
    samples: list[dict] = []
    tables = {}
    for round_ in range(repeats):
        order = WORKER_COUNTS if round_ % 2 == 0 else WORKER_COUNTS[::-1]
        for workers in order:
            label = f"r{round_}-w{workers}"
            sample = time_sweep(spec, workers, scratch, label)
            tables[label] = table(sample.pop("folder"))
            sample["round"] = round_
            samples.append(sample)
            print(
                f"round {round_} workers {workers}: {sample['wall_s']:.2f} s "
                f"({sample['cells']} cells, {sample['cell_mean_s']:.2f} s a cell)",
                file=sys.stderr,
            )
    first = next(iter(tables.values()))
    return samples, all(t == first for t in tables.values())


def write_files(out: Path, result: dict, samples: list[dict], median: dict[int, float]) -> None:
    """Write bench_sweep.json (the result) and bench_sweep.csv (the samples, the medians)."""
    rows = [[sample.get(f) for f in CSV_FIELDS] for sample in samples]
    rows += [["median", n, None, median[n]] + [None] * 3 for n in WORKER_COUNTS]
    with atomic_write(out / "bench_sweep.json") as f:
        f.write(json.dumps(result, indent=2, allow_nan=False) + "\n")
    with atomic_write(out / "bench_sweep.csv") as f:
        f.write(csv_text(CSV_FIELDS, rows))


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (``--help`` for the flags); return the exit code."""
    args = parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 2)
    distance = args.distance or (1.0 if args.quick else 3.0)
    load_before = os.getloadavg()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        spec = make_spec(Path(tmp), args.quick, distance)
        samples, same = run_rounds(spec, repeats, Path(tmp))
    median = {
        n: statistics.median(s["wall_s"] for s in samples if s["workers"] == n)
        for n in WORKER_COUNTS
    }
    speedup = median[1] / median[2]
    host = machine()
    result = {
        "benchmark": "bench_sweep",
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "quick": args.quick,
        "cpu": host.cpu_model,
        "cpus": host.cpu_count,
        "platform": host.platform,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "versions": versions(),
        "settings": {
            "cells": len(spec.cells()),
            "spec": spec.to_dict(),
            "repeats": repeats,
            "cluster": "distributed.LocalCluster(threads_per_worker=1, processes=True)",
            "timed": "run_sweep(spec, fresh folder, scheduler=address) after warm-up",
        },
        "samples": samples,
        "median_wall_s": {str(n): t for n, t in median.items()},
        "speedup_2_over_1": speedup,
        "target_speedup": TARGET_SPEEDUP,
        "target_met": speedup >= TARGET_SPEEDUP,
        "tables_identical": same,
        "wall_time_s": time.perf_counter() - started,
    }
    write_files(args.out, result, samples, median)
    print(
        f"bench_sweep: {result['settings']['cells']} cells on {result['cpu']} "
        f"({result['cpus']} CPUs), load {load_before[0]:.2f} before"
    )
    for n in WORKER_COUNTS:
        print(f"  {n} worker{'s' if n > 1 else ' '}: median {median[n]:.2f} s")
    print(
        f"  speed-up 2 over 1: {speedup:.2f}x (target >= {TARGET_SPEEDUP}: "
        f"{'met' if result['target_met'] else 'NOT met'}); tables identical: {same}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
