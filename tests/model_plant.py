"""Test helper: the velocity-input model (eq. 2) integrated as a plant of its own.

Only the tests use it (``test_dynamic.py`` checks eq. 25 on it, ``test_plant.py`` the
integration itself); pytest puts ``tests/`` on ``sys.path`` (rootdir-relative
"prepend" import mode, no ``tests/__init__.py``), so tests import it as
``from model_plant import ModelPlant``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mmqp.checks import check_number, reject
from mmqp.errors import SimulationError
from mmqp.robot import Robot

__all__ = ["ModelPlant", "ModelStep"]


class ModelStep(NamedTuple):
    """The state after one :meth:`ModelPlant.step`.

    Attributes:
        q: (nq,) configuration.
        v: (n,) velocity.
    """

    q: np.ndarray
    v: np.ndarray


class ModelPlant:
    """The velocity-input model (eq. 2) itself, integrated with Euler at the control period.

    ``v(k) = v(k−1) + T0 · M⁻¹ (v_ref − C v − g)`` with (M, C·v, g) evaluated at
    (q(k−1), v(k−1)), then ``q(k) = q(k−1) ⊕ S v(k) T0``. A compensator using the same
    model makes the velocity error obey eq. (25), ṽ(k) = W_v ṽ(k−1), exactly.

    Args:
        robot: The robot (for integrate).
        model_fn: (q, v) → (M, C·v, g), e.g. an :class:`mmqp.plant.compensation.InputModel`.
    """

    def __init__(
        self,
        robot: Robot,
        model_fn: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    ) -> None:
        self.robot = robot
        self.model_fn = model_fn
        self._q = pin.neutral(robot.model)
        self._v = np.zeros(robot.n)
        self._ticks = 0

    @property
    def q(self) -> np.ndarray:
        """(nq,) current configuration (a copy)."""
        return self._q.copy()

    @property
    def v(self) -> np.ndarray:
        """(n,) current velocity (a copy)."""
        return self._v.copy()

    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Put the model at configuration q (nq,) with velocity v (n,) (default 0).

        Raises:
            ParameterError: q or v has the wrong shape or a non-finite entry.
        """
        nq, n = self.robot.model.nq, self.robot.n
        q = np.array(q, dtype=float)
        v = np.zeros(n) if v is None else np.array(v, dtype=float)
        if q.shape != (nq,) or not np.all(np.isfinite(q)):
            raise reject("q", q, f"a finite array of shape ({nq},)")
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise reject("v", v, f"a finite array of shape ({n},)")
        self._q, self._v = q, v
        self._ticks = 0

    def step(self, v_ref: np.ndarray, T0: float) -> ModelStep:
        """Advance one control period T0 [s] with the velocity reference v_ref (n,).

        Raises:
            SimulationError: The new velocity is not finite (the message names the tick).
        """
        T0 = check_number("T0", T0, 0.0, low_open=True, unit="s")
        M, Cv, g = self.model_fn(self._q, self._v)
        v = self._v + T0 * np.linalg.solve(M, np.asarray(v_ref, dtype=float) - Cv - g)
        if not np.all(np.isfinite(v)):
            raise SimulationError(
                f"the model plant's velocity is not finite at tick {self._ticks} "
                f"(t = {self._ticks * T0:.4f} s): {v.tolist()}"
            )
        self._q = self.robot.integrate(self._q, v, T0)
        self._v = v
        self._ticks += 1
        return ModelStep(self._q.copy(), v.copy())
