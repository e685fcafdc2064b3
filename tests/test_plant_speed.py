"""The compiled plant step gives the same runs as the NumPy reference step (1e-9).

The reference is main's plant step before the compiled loops, kept as plain NumPy in
``tests/reference_plant.py`` (:class:`ReferencePlant`): one internal step at a time,
the segment matrix, the records and the base's arcs as NumPy expressions. Both run
on the same drive, ground model and Pinocchio model, so a change of the physics
moves both and these tests keep checking only the speed-up.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from reference_plant import ReferencePlant

from mmqp.build import build
from mmqp.energy import EnergyMeter
from mmqp.experiments.paper import paper_plan
from mmqp.plant import Plant, PlantOptions
from mmqp.plant.tracking import DynamicTracking
from mmqp.scenario import Scenario
from mmqp.sim import simulate

#: Relative tolerance of "the same run" (the loops only re-associate sums).
RTOL = 1e-9
#: Simulated time of the closed-loop comparisons [s].
DURATION = 10.0
T0 = 0.05

#: What is compared in the Runs: the state, the references and the metered columns.
RUN_COLUMNS = ("q", "v", "v_ref", "tau_m", "bus_current", "bus_power", "energy")


def _close(a: np.ndarray, b: np.ndarray, name: str) -> None:
    """|a − b| ≤ RTOL·max|b| (plus a floor for all-zero columns)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, name
    scale = max(float(np.max(np.abs(b), initial=0.0)), 1e-12)
    worst = float(np.max(np.abs(a - b), initial=0.0))
    assert worst <= RTOL * scale, f"{name}: |Δ| = {worst:.3e} against max {scale:.3e}"


def _with_reference_plant(sim):
    """The same Simulation with its plant replaced by the reference one."""
    tracking = sim.tracking
    plant = tracking.plant
    reference = ReferencePlant(plant.robot, plant.table, plant.options)
    meter = EnergyMeter(tracking.meter.model)
    ref_tracking = DynamicTracking(reference, tracking.compensator, meter, tracking.T0)
    return dataclasses.replace(sim, tracking=ref_tracking)


SCENARIOS = {
    "default": Scenario(distance=None, duration=DURATION),
    "experiment1_roc": next(p.scenario for p in paper_plan([1]) if p.key == "with_roc").replace(
        distance=None, duration=DURATION
    ),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_closed_loop_runs_equal_the_reference_step(name):
    """10 s closed-loop runs: every Run column and energy term within 1e-9."""
    sim = build(SCENARIOS[name])
    assert isinstance(sim.tracking.plant, Plant)
    run = simulate(sim)
    ref = simulate(_with_reference_plant(sim))
    assert run.ticks == ref.ticks == round(DURATION / T0)
    for column in RUN_COLUMNS:
        _close(run[column], ref[column], column)
    energy, ref_energy = run.summary.energy, ref.summary.energy
    for term, value in ref_energy["by_term"].items():
        assert energy["by_term"][term] == pytest.approx(value, rel=RTOL, abs=1e-12), term
    assert energy["energy"] == pytest.approx(ref_energy["energy"], rel=RTOL)


def _replay(plant: Plant, reference: Plant, q0, v_refs, torques=None) -> None:
    """Step both plants through the same references; compare every PlantStep field."""
    plant.reset(q0)
    reference.reset(q0)
    for k, v_ref in enumerate(v_refs):
        torque = None if torques is None else torques[k]
        a = plant.step(v_ref, T0, torque=torque)
        b = reference.step(v_ref, T0, torque=torque)
        for field in a._fields:
            x, y = getattr(a, field), getattr(b, field)
            if np.asarray(y).dtype == bool:
                assert np.array_equal(x, y), f"tick {k}: {field}"
            else:
                _close(x, y, f"tick {k}: {field}")


@pytest.fixture
def q0(paper):
    return paper.configuration(0.0, 0.0, 0.0, np.array([0.0, -0.8, 1.2, 0.0, 0.6, 0.0]))


def _pair(robot, **options):
    opts = PlantOptions(**options)
    return Plant(robot, options=opts), ReferencePlant(robot, options=opts)


def test_saturating_steps_equal_the_reference(paper, q0):
    """Hard steps that clip at the torque and voltage bounds (the clipping loop)."""
    rng = np.random.default_rng(3)
    v_refs = rng.uniform(-1.0, 1.0, (12, paper.n)) * np.array([2.0, 3.0, 4, 4, 4, 4, 4, 4])
    plant, reference = _pair(paper)
    _replay(plant, reference, q0, v_refs)
    saturated = plant.step(v_refs[0], T0)
    assert saturated.torque_saturated.any() or saturated.voltage_saturated.any()


def test_current_mode_and_short_segments_equal_the_reference(paper, q0):
    """Torque mode (held torques, clipped) and dynamics every 5 steps, disturbed."""
    rng = np.random.default_rng(4)
    v_refs = rng.uniform(-0.3, 0.3, (8, paper.n))
    torques = rng.uniform(-2.0, 2.0, (8, paper.n))
    plant, reference = _pair(paper, dynamics_every=5, disturbance=(0.5,) * paper.n, seed=2)
    _replay(plant, reference, q0, v_refs)
    _replay(plant, reference, q0, v_refs, torques)
