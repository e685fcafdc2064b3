"""Per-stage costs of one control tick, on the states of a real run.

Every stage is timed once per state, the stages interleaved in a seeded random
order drawn for each state (:func:`mmqp.benchmarks.common.interleaved`) with the
garbage collector paused. Stages that hold solver state (a warm-started QP, a
controller) each have their own object, so none starts from another's answer.
What each name times (J, b = J v_c and the bounds of a state are computed
outside the timing unless the stage computes them itself):

========================  ====================================================
``fk_J``                  bare Pinocchio, one pass for h and J:
                          ``computeFrameJacobian`` (it runs the forward
                          kinematics and places the frame) + ``data.oMf``
``fk_J_frames``           the two calls often written instead:
                          ``framesForwardKinematics`` (every frame) +
                          ``computeFrameJacobian``
``kinematics``            ``Robot.kinematics(q)``: h and the (3, n) J of v
``v0``                    the secondary velocity (eq. 13, corrected)
``eq11``                  ``PseudoInverse().solve(J, b, v0)`` (no bounds)
``eq11_naive``            the same law written with ``np.linalg.pinv``
``limits``                the three bound families in one pass, written in
                          place (``Limits.for_tick(...).fill``)
``qp_build``              ``WeightedQP.build``: the tick's inspectable
                          ``qpsolvers.Problem`` with its own copies (what a
                          non-native backend is given; ``qp_solve`` fills
                          preallocated buffers instead)
``qp_solve``              ``WeightedQP.solve`` (default backend, limits on):
                          build into the workspace + solve + Resolution (on
                          the few states where the bounds cut the task, the
                          slack retry; ``qp_fallback_states`` counts them)
``eq11_tick``             kinematics + v0 + eq11, from q
``eq11_tick_naive``       kinematics + v0 + eq11_naive, from q
``qp_tick``               kinematics + v0 + limits + qp_solve, from q (the
                          bounds filled into the QP workspace in place)
``eq11_limits_tick``      kinematics + v0 + limits + eq. (11) saturated into
                          the bounds (the paper's law with the same limits)
``control_tick_pinv``     ``KinematicController.step``: kinematics, nearest
                          point, speed law, eq. (7), v0, eq. (11) saturated
                          into the scenario's limits (velocity, position)
``control_tick_qp``       the same with the QP and all three bound families
``compensation``          eq. (24) with the Pinocchio model (M, C v, g)
``plant_step``            ``Plant.step``: one control period of 1 ms steps,
                          replaying the run's v_ref
``meter_step``            ``EnergyMeter.add_tick`` of one period's samples
                          (the compiled pass the plant meters with)
========================  ====================================================

Targets (issue 7): eq11_tick ≤ 6 × fk_J; eq11_tick_naive ≥ 2 × eq11_tick;
qp_tick ≤ 1.5 × eq11_tick. Reported beside them, without a target: qp_solve /
eq11 (the resolvers alone) and qp_tick / eq11_limits_tick (both laws deriving
and honouring the same bounds).
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from mmqp.build import build
from mmqp.controller import KinematicController
from mmqp.limits.box import Bounds
from mmqp.limits.families import Limits
from mmqp.plant.compensation import Compensator
from mmqp.resolve.pseudoinverse import PseudoInverse
from mmqp.resolve.qp import NoSolutionFound, WeightedQP
from mmqp.scenario import DEFAULT_LIMITS, LIMIT_FAMILIES

from .common import interleaved, timing_stats
from .states import BenchStates

__all__ = ["RATIOS", "TARGETS", "measure_stages", "stage_controllers"]

#: The issue's targets: ratio name → (numerator, denominator, "<=" or ">=", bound).
TARGETS = {
    "eq11_tick / fk_J": ("eq11_tick", "fk_J", "<=", 6.0),
    "eq11_tick_naive / eq11_tick": ("eq11_tick_naive", "eq11_tick", ">=", 2.0),
    "qp_tick / eq11_tick": ("qp_tick", "eq11_tick", "<=", 1.5),
}

#: Ratios reported without a target: name → (numerator, denominator).
RATIOS = {
    "qp_solve / eq11": ("qp_solve", "eq11"),
    "qp_tick / eq11_limits_tick": ("qp_tick", "eq11_limits_tick"),
    "eq11_tick / kinematics": ("eq11_tick", "kinematics"),
    "eq11_tick / fk_J_frames": ("eq11_tick", "fk_J_frames"),
}

#: Largest |v_eq11 − v_naive| accepted on the checked states.
NAIVE_AGREEMENT = 1e-9


def _naive_law(J: np.ndarray, b: np.ndarray, v0: np.ndarray, eye: np.ndarray) -> np.ndarray:
    Jp = np.linalg.pinv(J)
    return Jp @ b + (eye - Jp @ J) @ v0


def stage_controllers(states: BenchStates) -> dict[str, KinematicController]:
    """Return the controllers of the ``control_tick_*`` stages: ``pinv`` and ``qp``.

    Both follow the states' path with the states' scenario; ``pinv`` resolves with
    eq. (11) (the paper's law, saturated into the velocity and position limits),
    ``qp`` with the QP mirror under all three bound families and the slack retry.
    Each has its own resolver and speed law but the states' robot, path and
    secondary objective, as the resolver-tick stages they are compared with: in
    the interleaved order a stage with private copies of those would pay for
    their cold caches, not for its own work.
    """
    scenario = states.sim.scenario.replace(plant="kinematic")
    sim = states.sim
    controllers = {}
    for name, resolver, limits, fallback in (
        ("pinv", "pinv", DEFAULT_LIMITS, "raise"),
        ("qp", "qp", LIMIT_FAMILIES, "slack"),
    ):
        built = build(
            scenario.replace(resolver=resolver, limits=limits, fallback=fallback),
            robot=sim.robot,
            path=sim.controller.path,
        ).controller
        controllers[name] = KinematicController(
            sim.robot, sim.controller.path, built.speed_law, sim.controller.secondary,
            built.resolver, T0=built.T0, gains=built.gains, limits=built.limits,
            ahead=built.ahead, behind=built.behind, lost=built.lost,
        )  # fmt: skip
    return controllers


class _Stage(NamedTuple):
    """What the stages share: the robot, the resolvers and the states' precomputed data.

    Attributes:
        robot: The robot of the states.
        secondary: The run's secondary objective (v0 = secondary(robot, q, J, sample)).
        T0: Control period [s].
        law: eq. (11) without saturation; saturated: with it.
        limits: Velocity, position and acceleration limits of the robot.
        eye: (n, n) identity, for the naive law.
        qs, samples, v0s, vps: Per state: q (nq,), path sample, v0 (n,), v_prev (n,).
        Js, bs, bounds: Per state: J (3, n), b = J v_c (3,) [m/s] and the bounds.
    """

    robot: Any
    secondary: Any
    T0: float
    law: PseudoInverse
    saturated: PseudoInverse
    limits: Limits
    eye: np.ndarray
    qs: np.ndarray
    samples: Any
    v0s: np.ndarray
    vps: np.ndarray
    Js: list[np.ndarray]
    bs: list[np.ndarray]
    bounds: list[Any]


def _stage(states: BenchStates) -> _Stage:
    """Build the shared objects and precompute J, b and the bounds of every state."""
    robot, T0 = states.sim.robot, states.T0
    limits = Limits.for_robot(robot)
    qs, vps = states.q, states.v_prev
    Js = [robot.jacobian(q) for q in qs]
    bs = [J @ v for J, v in zip(Js, states.v_c, strict=True)]
    bounds = [limits.bounds(robot, q, vp, T0) for q, vp in zip(qs, vps, strict=True)]
    return _Stage(
        robot, states.sim.controller.secondary, T0, PseudoInverse(saturate=False),
        PseudoInverse(), limits, np.eye(robot.n), qs, states.samples, states.v0, vps, Js, bs,
        bounds,
    )  # fmt: skip


def _check_naive_law(st: _Stage) -> None:
    """Check (untimed) that eq. (11) and its ``np.linalg.pinv`` form agree on some states."""
    for k in range(min(200, len(st.qs))):
        v = st.law.solve(st.Js[k], st.bs[k], st.v0s[k]).v
        naive = _naive_law(st.Js[k], st.bs[k], st.v0s[k], st.eye)
        if np.abs(v - naive).max() > NAIVE_AGREEMENT:
            raise RuntimeError(f"state {k}: eq. (11) and its np.linalg.pinv form differ")


def _component_methods(st: _Stage) -> dict[str, Callable[[int], Any]]:
    """The stages of one tick taken apart: Pinocchio, v0, the laws, the bounds, the QP."""
    robot, secondary, law, limits, eye, T0 = (
        st.robot, st.secondary, st.law, st.limits, st.eye, st.T0,
    )  # fmt: skip
    qs, samples, v0s, vps, Js, bs, bounds = (
        st.qs, st.samples, st.v0s, st.vps, st.Js, st.bs, st.bounds,
    )  # fmt: skip
    model, data = robot.model, robot.model.createData()
    fid, LWA = robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    # the slack retry answers should a state's bounds cut its task (none do: the
    # states come from a QP run under the same bounds; qp_fallback_states counts them)
    qp_solver, builder = WeightedQP(fallback="slack"), WeightedQP()
    tick_limits = limits.for_tick(robot, T0)  # what the controller fills every tick
    scratch_lo, scratch_hi = np.empty(robot.n), np.empty(robot.n)

    def fk_J(k):
        J6 = pin.computeFrameJacobian(model, data, qs[k], fid, LWA)
        return data.oMf[fid].translation, J6

    def fk_J_frames(k):
        pin.framesForwardKinematics(model, data, qs[k])
        return data.oMf[fid].translation, pin.computeFrameJacobian(model, data, qs[k], fid, LWA)

    return {
        "fk_J": fk_J,
        "fk_J_frames": fk_J_frames,
        "kinematics": lambda k: robot.kinematics(qs[k]),
        "v0": lambda k: secondary(robot, qs[k], Js[k], samples[k]),
        "eq11": lambda k: law.solve(Js[k], bs[k], v0s[k]),
        "eq11_naive": lambda k: _naive_law(Js[k], bs[k], v0s[k], eye),
        "limits": lambda k: tick_limits.fill(qs[k], vps[k], scratch_lo, scratch_hi),
        "qp_build": lambda k: builder.build(Js[k], bs[k], v0s[k], bounds[k]),
        "qp_solve": lambda k: qp_solver.solve(Js[k], bs[k], v0s[k], bounds[k]),
    }


def _tick_methods(st: _Stage, states: BenchStates) -> dict[str, Callable[[int], Any]]:
    """Whole ticks from q: the laws with kinematics and v0, and the two controllers."""
    robot, secondary, law, saturated, limits, eye, T0 = (
        st.robot, st.secondary, st.law, st.saturated, st.limits, st.eye, st.T0,
    )  # fmt: skip
    qs, samples, vps, bs = st.qs, st.samples, st.vps, st.bs
    qp_tick_solver = WeightedQP(fallback="slack")
    controllers = stage_controllers(states)
    pinv_ctrl, qp_ctrl = controllers["pinv"], controllers["qp"]

    def eq11_tick(k):
        _h, J = robot.kinematics(qs[k])
        v0 = secondary(robot, qs[k], J, samples[k])
        return law.solve(J, bs[k], v0).v

    def eq11_tick_naive(k):
        _h, J = robot.kinematics(qs[k])
        v0 = secondary(robot, qs[k], J, samples[k])
        return _naive_law(J, bs[k], v0, eye)

    tick_limits = limits.for_tick(robot, T0)
    qp_box = qp_tick_solver.bound_buffers(robot.n, len(bs[0]))

    def qp_tick(k):  # the bounds derived in place into the QP's workspace, as the controller does
        _h, J = robot.kinematics(qs[k])
        v0 = secondary(robot, qs[k], J, samples[k])
        tick_limits.fill(qs[k], vps[k], qp_box.lower, qp_box.upper)
        return qp_tick_solver.solve(J, bs[k], v0, qp_box).v

    def eq11_limits_tick(k):
        _h, J = robot.kinematics(qs[k])
        v0 = secondary(robot, qs[k], J, samples[k])
        lower, upper = np.empty(robot.n), np.empty(robot.n)
        tick_limits.fill(qs[k], vps[k], lower, upper)
        return saturated.solve(J, bs[k], v0, Bounds.trusted(lower, upper)).v

    return {
        "eq11_tick": eq11_tick,
        "eq11_tick_naive": eq11_tick_naive,
        "qp_tick": qp_tick,
        "eq11_limits_tick": eq11_limits_tick,
        "control_tick_pinv": lambda k: pinv_ctrl.step(qs[k], states.s_prev[k], vps[k]),
        "control_tick_qp": lambda k: qp_ctrl.step(qs[k], states.s_prev[k], vps[k]),
    }


def _dynamics_methods(
    states: BenchStates,
) -> tuple[dict[str, Callable[[int], Any]], Callable[[int], None]]:
    """The compensation of eq. (24), the plant and the meter on the run's v_ref; their reset hook.

    The plant starts again at q0 when the run's ticks run out; the meter is timed
    on the samples of one untimed pass of the plant.
    """
    sim, T0 = states.sim, states.T0
    compensator = Compensator(sim.tracking.compensator.model_fn, sim.scenario.W_v, T0)
    plant, meter = sim.tracking.plant, sim.tracking.meter
    v_ref = states.run["v_ref"]
    K = v_ref.shape[0]
    plant.reset(sim.q0)
    recorded = []
    for k in range(K):  # one untimed pass: the samples the meter is timed on
        step = plant.step(v_ref[k], T0)
        recorded.append((step.tau, step.omega, step.alpha))
    dt = plant.options.dt
    qs, vps, v_c = states.q, states.v_prev, states.v_c

    def before(k: int) -> None:
        if k % K == 0:
            plant.reset(sim.q0)
            compensator.reset()
            meter.reset()

    methods = {
        "compensation": lambda k: compensator(qs[k], vps[k], v_c[k]),
        "plant_step": lambda k: plant.step(v_ref[k % K], T0),
        "meter_step": lambda k: meter.add_tick(*recorded[k % K], dt),
    }
    return methods, before


def _stage_methods(states: BenchStates) -> tuple[dict[str, Callable[[int], Any]], Callable]:
    """Return the timed methods (name → f(state index)) and the untimed per-state hook."""
    st = _stage(states)
    components = _component_methods(st)
    ticks = _tick_methods(st, states)
    dynamics, before = _dynamics_methods(states)
    _check_naive_law(st)
    return {**components, **ticks, **dynamics}, before


def _count_fallbacks(states: BenchStates) -> int:
    """Return on how many states the QP (limits on, no slack) finds no solution."""
    robot, T0 = states.sim.robot, states.T0
    limits, qp = Limits.for_robot(robot), WeightedQP()
    count = 0
    for q, v_c, v0, v_prev in zip(states.q, states.v_c, states.v0, states.v_prev, strict=True):
        J = robot.jacobian(q)
        try:
            qp.solve(J, J @ v_c, v0, limits.bounds(robot, q, v_prev, T0))
        except NoSolutionFound:
            count += 1
    return count


def measure_stages(states: BenchStates, progress: Callable[[int], None] | None = None) -> dict:
    """Time every stage on every state; return stats per stage and the target ratios.

    Args:
        states: From :func:`mmqp.benchmarks.states.real_run_states`.
        progress: Called with the number of states done, now and then.

    Returns:
        ``"stages"``: name → :func:`~mmqp.benchmarks.common.timing_stats` [µs];
        ``"targets"``: ratio name → value, target and whether it is met;
        ``"ratios"``: the ratios without a target; and the counts of states.
    """
    methods, before = _stage_methods(states)
    fallbacks = _count_fallbacks(states)
    gc.collect()
    gc.disable()
    try:
        times = interleaved(methods, states.count, progress=progress, before=before)
    finally:
        gc.enable()
    stages = {name: timing_stats(t) for name, t in times.items()}
    targets = {}
    for name, (num, den, sense, bound) in TARGETS.items():
        value = stages[num]["median_us"] / stages[den]["median_us"]
        met = value <= bound if sense == "<=" else value >= bound
        targets[name] = {"value": value, "target": f"{sense} {bound:g}", "met": bool(met)}
    ratios = {
        name: stages[num]["median_us"] / stages[den]["median_us"]
        for name, (num, den) in RATIOS.items()
    }
    internal = round(states.T0 / states.sim.tracking.plant.options.dt)
    return {
        "states": states.count,
        "run_ticks": int(states.run.ticks),
        "subdivision": states.subdivision,
        "plant_internal_steps": internal,
        "qp_fallback_states": fallbacks,
        "stages": stages,
        "targets": targets,
        "ratios": ratios,
    }
