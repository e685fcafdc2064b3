"""The defaults of the ``qp-power`` resolver, importable without SciPy or a QP backend.

:mod:`mmqp.scenario` declares the resolver's option from these (it imports no
heavy dependency); :mod:`mmqp.resolve.power` explains what each one does.
"""

from __future__ import annotations

__all__ = ["AUX_REGULARISATION", "DEFAULT_V0_WEIGHT"]

#: Default ε of the lower-priority term ε·½‖v − v0‖² [W/(m/s)² or W/(rad/s)²].
DEFAULT_V0_WEIGHT = 0.1

#: δ of the auxiliary variables' regularisation, relative to the v-block's diagonal.
AUX_REGULARISATION = 1e-6
