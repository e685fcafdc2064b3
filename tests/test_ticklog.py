"""Bounded memory for long runs: the chunked, spilled per-tick log (mmqp.results.ticklog)."""

import gc
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.resolve.base import Status
from mmqp.results.columns import log_shapes
from mmqp.results.io import load_run, save_run
from mmqp.results.run import summarize
from mmqp.results.ticklog import CHUNK_TICKS, SPILL_PREFIX, SpilledArrays, TickLog, iter_chunks
from mmqp.scenario import Scenario
from mmqp.sim import simulate

#: Wall-clock columns: they differ between two runs of the same scenario.
TIMED = {"solve_time"}
TIMED_FIGURES = {"solve_time_median", "solve_time_p99"}


def spill_folders():
    return set(Path(tempfile.gettempdir()).glob(f"{SPILL_PREFIX}*"))


def random_rows(rng, shapes, ticks):
    return [
        {k: rng.normal(size=s).astype(d) if d is not bool else rng.random(s) < 0.3
         for k, (s, d) in shapes.items()}
        for _ in range(ticks)
    ]  # fmt: skip


@settings(max_examples=25, deadline=None)
@given(ticks=st.integers(0, 300), chunk=st.integers(1, 64), seed=st.integers(0, 2**16))
def test_the_log_gives_back_every_row_in_memory_or_spilled(ticks, chunk, seed):
    rng = np.random.default_rng(seed)
    shapes = {"t": ((), float), "q": ((4,), float), "active": ((2,), bool)}
    rows = random_rows(rng, shapes, ticks)
    log = TickLog(shapes, capacity=5, chunk=chunk)
    for row in rows:
        log.append(**row)
    arrays = log.arrays()
    assert isinstance(arrays, SpilledArrays) == (ticks > chunk)
    for key, (shape, dtype) in shapes.items():
        expected = np.array([row[key] for row in rows], dtype=dtype).reshape(ticks, *shape)
        assert np.array_equal(arrays[key], expected)
        assert not arrays[key].flags.writeable
        blocks = list(iter_chunks(arrays, [key], size=7))
        assert [len(b[key]) for b in blocks] == [min(7, ticks - i) for i in range(0, ticks, 7)]
        if blocks:
            assert np.array_equal(np.concatenate([b[key] for b in blocks]), expected)
    copied = pickle.loads(pickle.dumps(arrays))  # a Run sent to another process
    assert isinstance(copied, dict) and all(np.array_equal(copied[k], arrays[k]) for k in shapes)


def reference_summary(a, lap, lower, upper, limit, arm):
    """The whole-array formulas (the summary as it was before chunking)."""
    err = np.linalg.norm(a["h_d"] - a["h"], axis=1)
    late = a["s_d"] >= lap
    qa = a["q"][:, arm]
    beyond = np.maximum(np.maximum(lower - qa, 0), np.maximum(qa - upper, 0))
    beyond[beyond <= 1e-9 * np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1)] = 0
    excess = np.maximum(np.abs(a["v"]) - limit, 0)
    excess[excess <= 1e-9 * np.maximum(limit, 1)] = 0
    slack = np.abs(a["slack"]).max(axis=1)
    slack[slack <= 1e-4] = 0
    return {
        "rms_error": np.sqrt(np.mean(err**2)), "max_error": err.max(),
        "rms_error_after_first_lap": np.sqrt(np.mean(err[late] ** 2)),
        "platform_distance": np.abs(a["v"][:, 0]).sum() * 0.05,
        "arm_joint_travel": np.abs(a["v"][:, 2:]).sum() * 0.05,
        "limit_violations": int((beyond > 0).any(axis=1).sum()),
        "worst_limit_violation": beyond.max(),
        "velocity_violations": int((excess > 0).any(axis=1).sum()),
        "saturated_ticks": int(a["active"].any(axis=1).sum()),
        "min_manipulability": a["w"].min(), "max_slack": slack.max(),
        "slack_ticks": int((slack > 0).sum()),
        "velocity_rms_error": np.sqrt(np.mean(
            np.linalg.norm(a["v_c"][:-1] - a["v"][1:], axis=1) ** 2)),
        "solve_time_median": np.median(a["solve_time"]),
    }  # fmt: skip


def test_a_summary_over_many_chunks_matches_the_whole_array_formulas():
    rng = np.random.default_rng(7)
    ticks = 2 * CHUNK_TICKS + 123
    shapes = log_shapes(9, 8, 0, metered=False)
    arrays = {k: rng.normal(size=(ticks, *s)).astype(d) for k, (s, d) in shapes.items()}
    arrays["active"] = rng.random((ticks, 8)) < 1e-4
    arrays["status"] = np.full(ticks, Status.code_of(Status.OK), dtype=np.int8)
    arrays["s_d"] = np.linspace(0.0, 30.0, ticks)
    lower, upper, limit, arm = -np.ones(6), np.ones(6), np.full(8, 1.5), np.arange(3, 9)
    log = TickLog(shapes, ticks, chunk=CHUNK_TICKS // 3)
    for k in range(ticks):
        log.append(**{key: arrays[key][k] for key in shapes})
    spilled = log.arrays()
    assert isinstance(spilled, SpilledArrays)
    got = summarize(
        spilled,
        status="completed",
        T0=0.05,
        path_length=10.0,
        closed=True,
        arm_lower=lower,
        arm_upper=upper,
        velocity_limit=limit,
        arm_index=arm,
    )
    expected = reference_summary(arrays, 10.0, lower, upper, limit, arm)  # fmt: skip
    for key, value in expected.items():
        assert getattr(got, key) == pytest.approx(value, rel=1e-12, abs=0), key
    assert got.ticks == ticks and got.distance == 30.0 and got.laps == 3.0


def test_round_off_counts_neither_as_a_violation_nor_towards_the_worst():
    """Issue 25's run: "slack ticks 0" beside "max slack 1.84e-05", 4.4e-16 rad counted."""
    ticks = 10
    shapes = log_shapes(9, 8, 0, metered=False)
    arrays = {k: np.zeros((ticks, *s), dtype=d) for k, (s, d) in shapes.items()}
    arrays["status"] = np.full(ticks, Status.code_of(Status.OK), dtype=np.int8)
    arrays["s_d"] = np.linspace(0.0, 1.0, ticks)
    lower, upper, limit, arm = -np.ones(6), np.ones(6), np.full(8, 1.5), np.arange(3, 9)
    arrays["q"][:, 3] = 1.0 + 4.4e-16  # joint 1 at its upper limit, by round-off
    arrays["v"][:, 0] = 1.5 * (1 + 1e-12)  # the platform at its velocity limit, by round-off
    arrays["slack"][:, 0] = 1.84e-5  # below SLACK_TICK_TOLERANCE
    arrays["q"][4, 4] = 1.001  # one real violation
    arrays["slack"][6, 1] = 2e-3  # one real slack tick

    def summary(a):
        limits = {"arm_lower": lower, "arm_upper": upper, "velocity_limit": limit}
        return summarize(
            a, status="completed", T0=0.05, path_length=1.0, closed=False, arm_index=arm, **limits
        )

    got = summary(arrays)
    assert (got.limit_violations, got.velocity_violations, got.slack_ticks) == (1, 0, 1)
    assert got.worst_limit_violation == pytest.approx(1e-3, rel=1e-9)
    assert got.worst_velocity_violation == 0.0
    assert got.max_slack == pytest.approx(2e-3)
    arrays["q"][4, 4], arrays["slack"][6, 1] = 0.0, 0.0
    clean = summary(arrays)
    assert (clean.limit_violations, clean.slack_ticks) == (0, 0)
    assert clean.worst_limit_violation == 0.0 and clean.max_slack == 0.0


@pytest.mark.slow
def test_a_spilled_run_has_the_same_figures_and_files_as_one_in_memory(tmp_path):
    scenario = Scenario(distance=4.0, plant="kinematic")
    before = spill_folders()
    whole, spilled = simulate(scenario), simulate(scenario, log_chunk=50)
    assert isinstance(spilled.arrays, SpilledArrays) and not isinstance(whole.arrays, SpilledArrays)
    assert spilled.ticks == whole.ticks > 100
    for key in whole.arrays:
        assert key in TIMED or np.array_equal(whole[key], spilled[key]), key
    a, b = whole.summary.to_dict(), spilled.summary.to_dict()
    assert {k: v for k, v in a.items() if k not in TIMED_FIGURES} == {
        k: v for k, v in b.items() if k not in TIMED_FIGURES
    }
    save_run(whole, tmp_path / "whole")
    save_run(spilled, tmp_path / "spilled")
    loaded = load_run(tmp_path / "spilled")
    for key in spilled.arrays:
        assert np.array_equal(loaded[key], spilled[key]), key
    lines = [(tmp_path / n / "run.csv").read_text().splitlines() for n in ("whole", "spilled")]
    assert len(lines[0]) == len(lines[1]) == whole.ticks + 1
    drop_time = [[row.rsplit(",", 1)[0] for row in rows] for rows in lines]  # solve_time_s last
    assert drop_time[0] == drop_time[1]
    assert len(spill_folders() - before) == 1
    del spilled, loaded
    gc.collect()
    assert spill_folders() - before == set()  # the folder goes with the Run


MEASURE = """
import resource, sys
from mmqp.results.io import save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate
run = simulate(Scenario(distance=float(sys.argv[1]), plant="kinematic"), log_chunk=1024)
save_run(run, sys.argv[2])
print(run.ticks, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


@pytest.mark.slow
def test_memory_per_tick_stays_bounded(tmp_path):
    """Max RSS of a run and its save grows by < 100 bytes per tick (it was ~2 KB)."""
    measured = []
    for distance in (20.0, 300.0):
        out = subprocess.run([sys.executable, "-c", MEASURE, str(distance), str(tmp_path / "r")],
                             capture_output=True, text=True, check=True)  # fmt: skip
        ticks, kilobytes = map(int, out.stdout.split())
        measured.append((ticks, kilobytes * 1024))
    (t1, m1), (t2, m2) = measured
    assert t2 - t1 > 15_000
    per_tick = (m2 - m1) / (t2 - t1)
    assert per_tick < 100, f"{per_tick:.0f} bytes per tick"
