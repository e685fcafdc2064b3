"""The QP mirror in whole runs: eq. (11) where no limit binds, better where one does."""

import dataclasses

import numpy as np
import pytest

from mmqp.build import build
from mmqp.controller import KinematicController
from mmqp.errors import ConfigError, SimulationError
from mmqp.limits import Limits, default_accel_limit
from mmqp.scenario import Scenario
from mmqp.sim import simulate

ALL_LIMITS = ("velocity", "position", "acceleration")


@pytest.mark.slow
def test_qp_run_of_the_defaults_reproduces_the_pinv_run():
    pinv = simulate(Scenario())
    qp = simulate(Scenario(resolver="qp"))
    assert pinv.summary.saturated_ticks == 0  # no limit active: the exact mirror applies
    assert qp.ticks == pinv.ticks
    assert np.abs(qp["h"] - pinv["h"]).max() < 1e-6
    assert np.abs(qp["base"][:, :2] - pinv["base"][:, :2]).max() < 1e-6
    assert qp.summary.slack_ticks == 0 and qp.summary.fallback_ticks == 0


@pytest.mark.slow
def test_weighted_qp_run_reproduces_the_weighted_pinv_run():
    pinv = simulate(Scenario(distance=20.0, weights="platform"))
    qp = simulate(Scenario(distance=20.0, weights="platform", resolver="qp"))
    assert np.abs(qp["h"] - pinv["h"]).max() < 1e-6
    assert np.abs(qp["v_c"] - pinv["v_c"]).max() < 1e-6


#: The acceleration limits of these runs: 30 % of what the paper robot's motors allow,
#: so that the chair's corners make the limits bind.
ACCEL_SCALE = 0.3


def limited(scenario):
    """Build ``scenario`` with every bound family on and a_max scaled by ACCEL_SCALE."""
    sim = build(scenario)
    a_max = default_accel_limit(sim.robot) * ACCEL_SCALE
    c = sim.controller
    ctrl = KinematicController(
        c.robot, c.path, c.speed_law, c.secondary, c.resolver, T0=c.T0, gains=c.gains,
        limits=Limits(velocity=True, position=True, acceleration=True, accel_limit=a_max),
    )  # fmt: skip
    return dataclasses.replace(sim, controller=ctrl), a_max


def limited_run(**changes):
    settings = {"path": "chair", "distance": 15.0, "limits": ALL_LIMITS, **changes}
    sim, a_max = limited(Scenario(**settings))
    run = simulate(sim)
    excess = np.abs(np.diff(run["v_c"], axis=0)) - a_max * run.scenario["T0"]
    return run, excess


@pytest.fixture(scope="module")
def limited_runs():
    """The chair's tight corners with acceleration limits that bind, three ways."""
    return {
        "eq11": limited_run(saturate=False),
        "saturated": limited_run(),
        "qp": limited_run(resolver="qp", slack=True),
    }


@pytest.mark.slow
def test_with_limits_active_the_qp_breaks_no_bound_and_keeps_the_path(limited_runs):
    qp, excess = limited_runs["qp"]
    assert qp.summary.saturated_ticks > 0  # bounds did bind
    assert excess.max() < 1e-9
    assert qp.summary.velocity_violations == 0 and qp.summary.limit_violations == 0
    assert qp.summary.max_error < 3e-3


@pytest.mark.slow
def test_eq_11_alone_breaks_the_acceleration_limit(limited_runs):
    _, excess = limited_runs["eq11"]
    assert int((excess > 1e-6).any(axis=1).sum()) > 0
    assert excess.max() > 0.05


@pytest.mark.slow
def test_the_saturated_pinv_keeps_the_limits_but_leaves_the_path(limited_runs):
    (sat, excess), (qp, _) = limited_runs["saturated"], limited_runs["qp"]
    assert excess.max() < 1e-9
    assert sat.summary.max_error > 4.0 * qp.summary.max_error


@pytest.mark.slow
def test_an_infeasible_qp_without_slack_stops_with_a_clear_error():
    with pytest.raises(SimulationError, match=r"tick 0 .*infeasible.*--slack"):
        limited_run(resolver="qp", distance=2.0)


@pytest.mark.slow
def test_the_slack_is_logged(limited_runs):
    qp, _ = limited_runs["qp"]
    assert qp["slack"].shape == (qp.ticks, 3)
    assert qp.summary.slack_ticks >= 1  # starting from rest, the first tick cannot meet b
    assert qp.summary.max_slack > 0.01


def test_fallback_to_pinv_is_counted():
    run, _ = limited_run(resolver="qp", fallback="pinv", distance=2.0)
    assert run.summary.fallback_ticks >= 1


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"resolver": "lstsq"}, r"resolver = 'lstsq' is not accepted; accepted: one of pinv, qp"),
        ({"limits": ("speed",)}, r"limits = \('speed',\) is not accepted; accepted: a list of"),
        ({"weights": "heavy"}, r"weights = 'heavy' is not accepted; accepted: one of identity"),
        ({"fallback": "retry"}, r"fallback = 'retry' is not accepted; accepted: one of raise"),
        ({"slack": "yes"}, r"slack = 'yes' is not accepted; accepted: true or false"),
        ({"solver": ""}, r"solver = '' is not accepted"),
    ],
)
def test_bad_scenario_values(changes, message):
    with pytest.raises(ConfigError, match=message):
        Scenario(**changes)


def test_limits_none_and_order():
    assert Scenario(limits=("none",)).limits == ()
    assert Scenario(limits=("position", "velocity")).limits == ("velocity", "position")
