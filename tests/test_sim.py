import numpy as np
import pytest

from mmqp.build import build
from mmqp.errors import PresetNotFoundError, UnreachablePathError
from mmqp.path import Path
from mmqp.scenario import Scenario
from mmqp.sim import simulate


@pytest.fixture(scope="module")
def default_run():
    """The defaults: paper robot, ellipse, ROC law, v_max 0.5 m/s, 100 m."""
    return simulate(Scenario())


def test_default_run_goes_round_the_ellipse_and_stays_on_the_path(default_run):
    s = default_run.summary
    assert s.status == "completed"
    assert s.distance == pytest.approx(100.0, abs=0.05)
    assert s.laps == pytest.approx(100.0 / default_run.meta["path_length"], rel=1e-3)
    assert 7.5 < s.laps < 8.0
    assert s.rms_error_after_first_lap < 5e-3
    assert s.limit_violations == 0
    assert s.velocity_violations == 0


def test_default_run_arrays_are_consistent(default_run):
    a = default_run.arrays
    K = default_run.ticks
    for key, array in a.items():
        assert array.shape[0] == K, key
    assert np.all(np.diff(a["s_d"]) >= 0)  # monotone progress
    assert np.allclose(np.diff(a["t"]), default_run.scenario["T0"])
    # the ROC law slows down in curves
    assert np.corrcoef(a["curvature"], a["v_d"])[0, 1] < -0.9


def test_roc_law_takes_longer_than_constant_speed(default_run):
    const = simulate(Scenario(speed_law="constant", distance=20.0))
    roc = simulate(Scenario(distance=20.0))
    assert roc.summary.duration > const.summary.duration


def test_weighting_toward_the_arm_cuts_platform_travel():
    plain = simulate(Scenario(distance=30.0))
    weighted = simulate(Scenario(distance=30.0, weights="platform"))
    assert weighted.summary.platform_distance < plain.summary.platform_distance
    assert weighted.summary.arm_joint_travel > plain.summary.arm_joint_travel
    assert weighted.summary.rms_error_after_first_lap < 5e-3


def test_tiago_follows_a_circle(robots):
    run = simulate(
        build(
            Scenario(robot="tiago", path="circle", distance=15.0, plant="kinematic"),
            robot=robots["tiago"].copy(),
        )
    )
    assert run.summary.status == "completed"
    assert run.summary.rms_error < 5e-3
    assert run.summary.limit_violations == 0


def test_open_path_ends_at_its_end():
    run = simulate(Scenario(path="line", distance=1000.0))
    assert run.summary.status == "end-of-path"
    assert run.summary.distance == pytest.approx(run.meta["path_length"], abs=0.05)


def test_duration_limit():
    run = simulate(Scenario(distance=None, duration=3.0))
    assert run.ticks == 60


def test_interrupt_keeps_what_was_computed():
    calls = []

    def progress(s):
        calls.append(s)
        if len(calls) == 5:
            raise KeyboardInterrupt

    run = simulate(Scenario(distance=50.0), progress=progress)
    assert run.summary.status == "interrupted"
    assert 0 < run.ticks < 200
    assert run.summary.distance > 0


def test_unknown_preset():
    with pytest.raises(PresetNotFoundError, match=r"'spiral'"):
        build(Scenario(path="spiral"))


def test_unreachable_path_height(paper):
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    high = Path.from_points(
        np.column_stack([2 * np.cos(t), 2 * np.sin(t), np.full_like(t, 2.5)]), name="high"
    )
    with pytest.raises(UnreachablePathError, match=r"point 0 at height 2.500 m is outside"):
        build(Scenario(), robot=paper, path=high)


def test_a_robot_without_an_actuator_table_cannot_run_the_dynamic_plant():
    import dataclasses

    from mmqp.errors import ConfigError
    from mmqp.robot import Robot, tiago_spec

    bare = Robot(dataclasses.replace(tiago_spec(), actuator_table=None))
    with pytest.raises(ConfigError, match=r"robot 'tiago' has no actuator table.*kinematic"):
        build(Scenario(robot="tiago", path="circle"), robot=bare)
