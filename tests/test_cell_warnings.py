"""A cell's warnings are counted by kind and printed once, not once per tick."""

import logging

import numpy as np

from mmqp.experiments.cell_warnings import LOG_EACH, fallback_cause, tally_warnings, warning_lines

QP_LOGGER = "mmqp.resolve.qp"
TEMPLATE = "QP backend %r failed (%s); solving this tick again with the task slack (rho = %g)"


def _warn_ticks(n):
    log = logging.getLogger(QP_LOGGER)
    for _ in range(n):
        log.warning(TEMPLATE, "daqp", "daqp exitflag -1 (infeasible)", 1e3)
    log.warning("another kind of warning")


def test_warnings_are_counted_by_kind_and_kept_from_the_log(caplog, monkeypatch):
    monkeypatch.delenv(LOG_EACH, raising=False)
    with caplog.at_level(logging.WARNING), tally_warnings() as tally:
        _warn_ticks(150)
    assert caplog.records == []  # nothing reached the log
    assert tally.records() == [
        {
            "logger": QP_LOGGER,
            "message": TEMPLATE % ("daqp", "daqp exitflag -1 (infeasible)", 1e3),
            "count": 150,
        },
        {"logger": QP_LOGGER, "message": "another kind of warning", "count": 1},
    ]
    assert logging.getLogger("mmqp").propagate  # restored after the block
    lines = warning_lines([("ellipse-roc-qp", tally.records(), "slack ticks 150")])
    assert lines[0].startswith("warnings: 151 while the cells ran, once per kind")
    assert lines[1] == (
        "  ellipse-roc-qp: 150× QP backend 'daqp' failed (daqp exitflag -1 (infeasible)); "
        "solving this tick again with the task slack (rho = 1000) [slack ticks 150]"
    )
    assert warning_lines([("ellipse-roc-qp", [], "")]) == []


def test_with_log_each_every_warning_is_logged_too(caplog, monkeypatch):
    monkeypatch.setenv(LOG_EACH, "1")
    with caplog.at_level(logging.WARNING), tally_warnings() as tally:
        _warn_ticks(3)
    assert len(caplog.records) == 4
    assert sum(r["count"] for r in tally.records()) == 4


def test_the_cause_names_the_bounds_that_held_at_the_fallback_ticks():
    active = np.zeros((10, 8), dtype=bool)
    fallback = np.zeros(10, dtype=bool)
    assert fallback_cause(active, fallback) is None
    fallback[2:6] = True
    active[2:6, [4, 5, 6]] = True  # arm joints 3-5
    active[2, 1] = True  # ω once: not most of them
    expected = "4 fallback ticks, most with joint 3, joint 4, joint 5 at a bound"
    assert fallback_cause(active, fallback) == expected
    active[:] = False
    assert fallback_cause(active, fallback) == "4 fallback ticks, no bound held in most of them"
    records = [{"logger": QP_LOGGER, "message": "m", "count": 4, "cause": "4 fallback ticks"}]
    assert warning_lines([("c", records, "slack ticks 4")])[1] == (
        "  c: 4× m [4 fallback ticks; slack ticks 4]"
    )


def test_a_runs_cause_reads_its_logged_arrays():
    from mmqp.experiments.cell_warnings import run_cause
    from mmqp.scenario import Scenario
    from mmqp.sim import simulate

    run = simulate(Scenario(plant="kinematic", resolver="qp", distance=0.5))
    assert run_cause(run) is None  # no tick fell back
