import numpy as np
import pytest

from mmqp.controller import KinematicController, check_gains, error_weights, task_reference
from mmqp.errors import ParameterError
from mmqp.path import Path
from mmqp.resolve import PseudoInverse
from mmqp.secondary import NoSecondary
from mmqp.speed import ConstantSpeed

T0 = 0.05


def straight_line(y=0.0, z=0.6, length=20.0):
    x = np.linspace(-2.0, length, 2201)
    return Path.from_points(
        np.column_stack([x, np.full_like(x, y), np.full_like(x, z)]), closed=False
    )


def start_off_the_line(robot, path, offset):
    """A configuration whose end effector is at path start + offset."""
    from mmqp.build import initial_configuration
    from mmqp.secondary import max_manipulability_posture

    qa = max_manipulability_posture(robot, 0.6)
    moved = Path.from_points(path.points + offset, closed=False)
    return initial_configuration(robot, moved, qa)


@pytest.mark.slow
@pytest.mark.parametrize("W", [(0.3, 0.5, 0.8), (0.9, 0.1, 0.5)])
def test_error_shrinks_by_one_minus_W_per_tick_on_a_straight_path(paper, W):
    """Eq. (19) with the discrete model of eq. (5): h(k+1) = h(k) + T0·J v(k)."""
    path = straight_line()
    W = np.array(W)
    ctrl = KinematicController(
        paper, path, ConstantSpeed(0.3), NoSecondary(), PseudoInverse(), T0=T0, gains=W
    )
    q = start_off_the_line(paper, path, np.array([0.0, 0.04, -0.03]))
    s = 0.0
    err_prev = None
    for _ in range(15):
        tick = ctrl.step(q, s)
        # replace the measured h by the Euler model's h (the paper's closed loop)
        err = tick.sample.point - tick.h
        if err_prev is not None:
            predicted = (1.0 - error_weights(W, err_prev)) * err_prev
            assert np.abs(err - predicted).max() < 1e-9
        h_next = tick.h + T0 * tick.J @ tick.resolution.v
        # the robot moves so that its end effector lands on h_next (first-order model)
        q = paper.integrate(q, tick.resolution.v, T0)
        q = _move_to(paper, q, h_next)
        s, err_prev = tick.s_d, err
    assert np.abs(err_prev[1:]).max() < 0.04 * 0.95**15


def _move_to(robot, q, target):
    """Newton steps on the arm so that fk(q) = target exactly (to 1e-13)."""
    for _ in range(20):
        h, J = robot.kinematics(q)
        e = target - h
        if np.abs(e).max() < 1e-13:
            break
        v = np.zeros(robot.n)
        v[2:] = np.linalg.lstsq(J[:, 2:], e, rcond=None)[0]
        q = robot.integrate(q, v, 1.0)
    return q


@pytest.mark.slow
def test_real_integration_follows_eq_19_to_first_order(paper):
    path = straight_line()
    W = np.array([0.5, 0.5, 0.5])
    ctrl = KinematicController(
        paper, path, ConstantSpeed(0.3), NoSecondary(), PseudoInverse(), T0=T0, gains=W
    )
    q = start_off_the_line(paper, path, np.array([0.0, 0.02, 0.01]))
    s, err_prev = 0.0, None
    for _ in range(10):
        tick = ctrl.step(q, s)
        err = tick.error
        if err_prev is not None:
            predicted = (1.0 - error_weights(W, err_prev)) * err_prev
            assert np.abs(err - predicted).max() < 2e-4
        q = paper.integrate(q, tick.resolution.v, T0)
        s, err_prev = tick.s_d, err


def test_task_reference_is_feed_forward_plus_weighted_error():
    t = np.array([0.0, 1.0, 0.0])
    e = np.array([0.1, -0.2, 0.0])
    W = np.array([0.5, 0.5, 0.5])
    b = task_reference(0.4, t, e, W, 0.1)
    assert b == pytest.approx(0.4 * t + W / (1 + np.abs(e)) * e / 0.1)


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.2, 1.5, float("nan")])
def test_gains_outside_the_open_unit_interval_are_rejected(bad):
    with pytest.raises(ParameterError, match=r"W_m\[y\] = .* open interval \(0, 1\)"):
        check_gains((0.5, bad, 0.5))


def test_gains_must_be_three(paper):
    with pytest.raises(ParameterError, match=r"W_m = .* is not accepted; accepted: 3 numbers"):
        check_gains((0.5, 0.5))


def test_controller_rejects_a_bad_period(paper):
    with pytest.raises(ParameterError, match=r"T0 = 0 is not accepted"):
        KinematicController(
            paper, straight_line(), ConstantSpeed(0.3), NoSecondary(), PseudoInverse(), T0=0
        )
