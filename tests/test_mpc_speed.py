"""The ``mpc`` resolver choosing the speed too (``mpc_speed``): limits, bounds, price, runs."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.cli import main
from mmqp.controller import KinematicController
from mmqp.errors import ConfigError, ParameterError
from mmqp.path import Path
from mmqp.resolve import PseudoInverse
from mmqp.resolve.mpc import RecedingHorizon, progress_terms
from mmqp.robot import load_robot
from mmqp.scenario import Scenario
from mmqp.secondary import SECONDARIES
from mmqp.sim import simulate
from mmqp.speed import make_speed_law

#: How far a polished OSQP answer may be from the exact one (HORIZON_SETTINGS' eps).
SOLVER_TOLERANCE = 1e-6

#: The speed law's cap in these tests [m/s].
V_MAX = 0.4

#: Speed-quadratic loss the price is scaled by in these tests [W·s²/m²].
C2 = 100.0


def _line_from(robot, q, law="constant"):
    """A straight 4 m line through the end effector at q, along +x."""
    h = robot.fk(q)
    x = np.linspace(0.0, 4.0, 200)
    points = np.column_stack((h[0] + x, np.full_like(x, h[1]), np.full_like(x, h[2])))
    return Path(points, closed=False, name="line"), make_speed_law(law, V_MAX)


def _start(robot):
    lo, hi = robot.arm_lower, robot.arm_upper
    return robot.configuration(0.0, 0.0, 0.0, (lo + hi) / 2)


def _controller(robot, mpc, path, law):
    scenario = Scenario(secondary="none")
    secondary = SECONDARIES.create("none", scenario, robot, path)
    return KinematicController(robot, path, law, secondary, mpc)


def _drive(ctrl, q, ticks):
    """Run the controller on the kinematic plant (v = v_c); return the last tick and q."""
    s, tick = 0.0, None
    for _ in range(ticks):
        tick = ctrl.step(q, s)
        s = tick.s_d
        q = ctrl.robot.integrate(q, tick.resolution.v, ctrl.T0)
    return tick, q


@pytest.mark.parametrize("speed", ["slower", "vmax"])
def test_one_tick_limit_is_still_eq_11(robot, speed):
    """N = 1, W = I, speed choice on: no progress speeds, the first move is eq. (11)."""
    q = _start(robot)
    path, law = _line_from(robot, q, "roc")
    mpc = RecedingHorizon(horizon=0.05, steps=1, speed=speed, progress_price=50.0, speed_loss=C2)
    ctrl = _controller(robot, mpc, path, law)
    v0 = np.random.default_rng(5).normal(0.0, 0.3, robot.n)
    for _ in range(3):
        tick = ctrl.step(q, 0.0)
        assert tick.v_d == law.at(tick.s_d, tick.sample.curvature)  # the law's, untouched
        mpc.observe(q, tick.s_d, tick.sample)
        v = mpc.solve(tick.J, tick.b, v0).v
        expected = PseudoInverse(saturate=False).solve(tick.J, tick.b, v0).v
        assert np.abs(v - expected).max() < SOLVER_TOLERANCE
        q = robot.integrate(q, v, 0.05)


@pytest.mark.parametrize("speed", ["slower", "vmax"])
def test_speeds_within_bounds_and_the_predicted_task_holds(paper, speed):
    """Every QP row (dynamics, tasks with ν, boxes on v and ν) holds at the solution."""
    q = _start(paper)
    path, law = _line_from(paper, q, "roc")
    mpc = RecedingHorizon(horizon=1.0, steps=5, speed=speed, progress_price=20.0, speed_loss=C2)
    ctrl = _controller(paper, mpc, path, law)
    tick, q = _drive(ctrl, q, 6)
    z, problem = mpc.last_solution, mpc._qp.matrices()
    Az = problem["A"] @ z
    assert np.all(Az >= problem["l"] - 1e-5) and np.all(Az <= problem["u"] + 1e-5)
    nu = mpc.last_speeds[1:]
    cap = V_MAX + 1e-6  # roc on a straight line: v_d = v_max; vmax: the law's v_max too
    assert np.all(nu >= -1e-6) and np.all(nu <= cap)
    assert nu.min() < V_MAX - 1e-3  # a low price: it chose to go slower than the cap
    # the next tick's task uses the plan's first later speed
    planned = float(mpc.last_speeds[1])
    assert ctrl.step(q, tick.s_d).v_d == pytest.approx(min(planned, V_MAX), abs=1e-12)


def _planned_progress(paper, price):
    """Σ_k (dt_k/T0) ν_k of one tick's plan at this price: the QP's linear term."""
    q = _start(paper)
    path, law = _line_from(paper, q)
    mpc = RecedingHorizon(horizon=0.8, steps=4, speed="slower", progress_price=price,
                          speed_loss=C2, proximal_weight=0.0)  # fmt: skip
    ctrl = _controller(paper, mpc, path, law)
    ctrl.step(q, 0.0)
    return float(mpc.dts[1:] / mpc.dts[0] @ mpc.last_speeds[1:]), mpc


def test_large_price_drives_at_the_cap_and_zero_price_slows(paper):
    fast, mpc = _planned_progress(paper, 1e5)
    assert np.allclose(mpc.last_speeds[1:], V_MAX, atol=1e-5)
    slow, mpc = _planned_progress(paper, 0.0)
    assert mpc.last_speeds[1:].max() < 0.9 * V_MAX and slow < 0.9 * fast


@settings(max_examples=6, deadline=None)
@given(st.lists(st.floats(0.0, 2000.0), min_size=2, max_size=3, unique=True))
def test_planned_progress_grows_with_its_price(prices):
    """A convex QP's optimum of the priced term is monotone in its price."""
    paper = load_robot("paper")
    values = [_planned_progress(paper, p)[0] for p in sorted(prices)]
    assert all(b >= a - 1e-4 for a, b in itertools.pairwise(values))


def test_the_price_comes_from_the_power_model():
    from mmqp.speed.energy.prior import prior_model

    robot = load_robot("paper")
    scenario = Scenario(resolver="mpc", mpc_speed="slower", online_prior="table")
    price, c2 = progress_terms(scenario, robot)
    model = prior_model(scenario, robot).model
    assert c2 == model.c2 > 0
    assert price == pytest.approx(model.p0 / scenario.v_max + model.c2 * scenario.v_max, rel=1e-12)


@pytest.mark.slow
def test_an_identified_price_runs_the_identification_once_without_recursion(tmp_path, monkeypatch):
    """The identification's runs build the mpc resolver too: with its timing off, no loop."""
    from mmqp.speed.energy.ident import cached_fit

    monkeypatch.setenv("MMQP_CACHE_DIR", str(tmp_path))
    robot = load_robot("paper")
    scenario = Scenario(resolver="mpc", mpc_speed="vmax", online_prior="auto")
    price, c2 = progress_terms(scenario, robot)  # empty cache: identifies, then prices
    fit = cached_fit(scenario, robot)
    assert fit is not None and c2 == fit.model.c2
    assert price == pytest.approx(fit.model.p0 / scenario.v_max + c2 * scenario.v_max)
    assert progress_terms(scenario, robot) == (price, c2)  # the same from the cache


def test_bad_values():
    with pytest.raises(ConfigError, match="mpc_speed"):
        Scenario(mpc_speed="fast")
    with pytest.raises(ParameterError, match="mpc_speed = 'fast' is not accepted"):
        RecedingHorizon(speed="fast")
    with pytest.raises(ParameterError, match="progress_price"):
        RecedingHorizon(speed="slower", progress_price=-1.0)
    with pytest.raises(ParameterError, match="speed_loss"):
        RecedingHorizon(speed="slower", speed_loss=0.0)


def test_bad_option_on_the_command_line_is_one_line(tmp_path, capsys):
    code = main(["run", "--resolver", "mpc", "--mpc-speed", "fast", "--distance", "1",
                 "--out", str(tmp_path / "r")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "mpc" in err and "fast" in err


def test_vmax_run_from_a_scenario_file(tmp_path, capsys):
    """End to end: TOML and mmqp run take mpc_speed, and the run completes."""
    config = tmp_path / "mpc.toml"
    config.write_text(
        '[run]\ndistance = 0.6\n[plant]\nkind = "kinematic"\n[speed]\nlaw = "roc"\n'
        '[resolver]\nkind = "mpc"\nmpc_horizon = 0.5\nmpc_steps = 3\nmpc_speed = "vmax"\n'
    )
    code = main(["run", "--config", str(config), "--out", str(tmp_path / "run")])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["scenario"]["mpc_speed"] == "vmax"
    assert summary["summary"]["status"] == "completed"


@pytest.mark.slow
def test_vmax_drives_the_curves_faster_than_the_roc_law():
    base = Scenario(resolver="mpc", plant="kinematic", distance=1.0, mpc_horizon=1.0,
                    mpc_steps=4, speed_law="roc")  # fmt: skip
    law = simulate(base)
    free = simulate(base.replace(mpc_speed="vmax"))
    assert free.summary.status == "completed"
    assert free.summary.duration < law.summary.duration
    assert free["v_d"].max() <= base.v_max + 1e-9
