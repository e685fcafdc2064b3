"""The whole-path plan (mmqp.plan): its dynamics and limits, its cache, and tracking it.

One short plan (2 m of the ellipse in windows of 1.2 m, 0.4 m overlap) is solved
once for the module with the cache in a temporary folder.
"""

import dataclasses
import logging

import numpy as np
import pytest

pytest.importorskip("casadi")

from mmqp.bound.compute import reduced_model
from mmqp.bound.problem import CONVERGED_STATUSES
from mmqp.build import build
from mmqp.plan import make as plan_make
from mmqp.plan import track
from mmqp.plan.cache import plan_key, read_plan
from mmqp.plan.make import plan_for
from mmqp.plan.windows import PlanSettings, plan_limits, plan_scenario
from mmqp.scenario import Scenario
from mmqp.secondary.base import SECONDARIES
from mmqp.sim import simulate
from mmqp.speed.base import SPEED_LAWS
from mmqp.speed.laws import CurvatureSpeed

DISTANCE = 2.0
SETTINGS = PlanSettings(window=1.2, overlap=0.4)
SCENARIO = Scenario(path="ellipse", distance=DISTANCE, v_max=0.5)

#: Largest distance of the program's B-spline path from the path itself [m].
PATH_SPLINE_ERROR = 1e-5

#: Solver tolerance the plan's own equations hold to (Ipopt's constraint tolerance).
EQUATION_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plan-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MMQP_CACHE_DIR", str(folder))
        yield folder


@pytest.fixture(scope="module")
def plan(cache_dir):
    plan_make._memory.clear()
    plan_make._keys.clear()
    return plan_for(SCENARIO, SETTINGS)


@pytest.fixture(scope="module")
def sim():
    return build(plan_scenario(SCENARIO))


def test_kinds_are_registered():
    assert "planned" in SPEED_LAWS.names()
    assert "planned" in SECONDARIES.names()


def test_plan_converges_and_covers_the_distance(plan):
    assert plan.converged, plan.windows
    assert all(w.status in CONVERGED_STATUSES for w in plan.windows)
    assert len(plan.windows) >= 2
    assert plan.s[0] == pytest.approx(0.0, abs=1e-12)
    assert plan.s[-1] == pytest.approx(DISTANCE, abs=1e-6)
    assert np.all(np.diff(plan.t) > 0)
    assert np.isfinite(plan.energy) and plan.energy > 0


def test_plan_satisfies_its_dynamics(plan):
    dt = np.diff(plan.t)[:, None]
    v_mid = 0.5 * (plan.v[1:] + plan.v[:-1])
    assert np.abs(plan.v[1:] - plan.v[:-1] - dt * plan.a).max() < EQUATION_TOLERANCE
    assert np.abs(plan.q_arm[1:] - plan.q_arm[:-1] - dt * v_mid[:, 2:]).max() < EQUATION_TOLERANCE
    theta = plan.pose[:, 2]
    assert np.abs(theta[1:] - theta[:-1] - dt[:, 0] * v_mid[:, 1]).max() < EQUATION_TOLERANCE
    heading = 0.5 * (theta[1:] + theta[:-1])
    step = dt[:, 0] * v_mid[:, 0]
    dxy = np.diff(plan.pose[:, :2], axis=0)
    assert np.abs(dxy[:, 0] - step * np.cos(heading)).max() < EQUATION_TOLERANCE
    assert np.abs(dxy[:, 1] - step * np.sin(heading)).max() < EQUATION_TOLERANCE
    assert np.abs(plan.v[0]).max() < 1e-12  # at rest at the start


def test_plan_respects_limits_and_tube(plan, sim):
    model = reduced_model(sim)
    limits = plan_limits(sim, model)
    tol = EQUATION_TOLERANCE
    assert np.all(np.abs(plan.v) <= limits.velocity + tol)
    assert np.all(np.abs(plan.a) <= limits.accel + tol)
    motor = np.abs(plan.v @ np.asarray(model.drive.A).T)
    assert np.all(motor <= limits.motor_speed + tol)
    assert np.all(plan.q_arm >= limits.arm_lower - tol)
    assert np.all(plan.q_arm <= limits.arm_upper + tol)
    assert np.all(np.diff(plan.s) >= -tol)
    assert np.all(np.diff(plan.s) <= sim.scenario.v_max * np.diff(plan.t) + tol)
    robot, path = sim.robot, sim.path
    for k in range(plan.s.shape[0]):
        q = robot.configuration(*plan.pose[k], plan.q_arm[k])
        error = np.linalg.norm(robot.fk(q) - path.sample(plan.s[k]).point)
        # The program's path is a B-spline through samples every 1 cm (µm apart).
        assert error <= max(w.tolerance for w in plan.windows) + PATH_SPLINE_ERROR


def test_cache_is_hit_then_missed_on_changes(plan, sim, cache_dir, monkeypatch):
    key = plan_key(sim, SETTINGS)
    stored = read_plan(key)
    assert stored is not None
    for name in ("t", "pose", "q_arm", "v", "a", "s", "pieces"):
        np.testing.assert_array_equal(getattr(stored, name), getattr(plan, name))
    assert stored.energy == plan.energy and stored.converged

    def must_not_solve(*args, **kwargs):
        raise AssertionError("solved again: the cache was missed")

    plan_make._memory.clear()
    plan_make._keys.clear()
    monkeypatch.setattr(plan_make, "solve_plan", must_not_solve)
    again = plan_for(SCENARIO, SETTINGS)
    np.testing.assert_array_equal(again.v, plan.v)
    # A controller field does not change the plan; the path, distance, robot and the
    # planner's settings do.
    controller = dataclasses.replace(SCENARIO, gains=(0.9, 0.9, 0.9), speed_law="planned")
    assert plan_key(build(plan_scenario(controller)), SETTINGS) == key
    other_path = build(plan_scenario(dataclasses.replace(SCENARIO, path="flower")))
    assert plan_key(other_path, SETTINGS) != key
    farther = build(plan_scenario(dataclasses.replace(SCENARIO, distance=2.5)))
    assert plan_key(farther, SETTINGS) != key
    assert plan_key(sim, dataclasses.replace(SETTINGS, tolerance=0.002)) != key
    robot = sim.robot
    spec = dataclasses.replace(robot.spec, name=robot.spec.name + "-changed")
    changed = dataclasses.replace(sim, robot=_RobotWithSpec(robot, spec))
    assert plan_key(changed, SETTINGS) != key


class _RobotWithSpec:
    """A robot whose spec differs (the key reads its URDF text and spec)."""

    def __init__(self, robot, spec):
        self.urdf_xml = robot.urdf_xml
        self.spec = spec


def _polyline_distance(point, polyline):
    """Distance [m] of a point (3,) from a polyline (k, 3)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.maximum((ab * ab).sum(1), 1e-18), 0, 1)
    return float(np.linalg.norm(a + u[:, None] * ab - point, axis=1).min())


def test_tracking_on_the_kinematic_plant_reproduces_the_plan(plan, sim, monkeypatch):
    monkeypatch.setattr(plan_make, "PlanSettings", lambda: SETTINGS)
    scenario = dataclasses.replace(
        SCENARIO, plant="kinematic", speed_law="planned", secondary="planned"
    )
    run = simulate(scenario)
    assert run.summary.duration == pytest.approx(plan.t[-1], rel=0.02)
    robot = sim.robot
    h = np.asarray(run["h"])
    deviation = 0.0
    for k in range(plan.t.shape[0]):
        q = robot.configuration(*plan.pose[k], plan.q_arm[k])
        deviation = max(deviation, _polyline_distance(robot.fk(q), h))
    # The plan's end effector is inside its 1 mm tube, the tracked one on the path:
    # the two end-effector paths are apart by at most the tube (and the tick's chord).
    assert deviation < 1.5 * SETTINGS.tolerance
    assert run.summary.max_error < SETTINGS.tolerance


def test_a_plan_that_did_not_converge_falls_back_to_the_paper_law(plan, monkeypatch, caplog):
    failed = plan._replace(
        converged=False,
        windows=(plan.windows[0]._replace(status="Maximum_Iterations_Exceeded"),),
    )
    monkeypatch.setattr(plan_make, "plan_for", lambda scenario: failed)
    track._warned.clear()
    with caplog.at_level(logging.WARNING, logger="mmqp.plan.track"):
        law = track.make_planned_speed(SCENARIO)
        track.make_planned_speed(SCENARIO)
    assert isinstance(law, CurvatureSpeed)
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1
    assert "Maximum_Iterations_Exceeded" in lines[0] and "paper's law" in lines[0]


@pytest.mark.slow
def test_tracked_energy_on_the_dynamic_plant_is_the_plans(cache_dir):
    """6 m of the ellipse: the planned run's metered energy within 3 % of the plan's."""
    scenario = Scenario(path="ellipse", distance=6.0, v_max=0.5)
    plan = plan_for(scenario)
    assert plan.converged
    run = simulate(dataclasses.replace(scenario, speed_law="planned", secondary="planned"))
    energy = run.summary.energy["energy"]
    assert energy / plan.energy == pytest.approx(1.0, abs=0.03)
