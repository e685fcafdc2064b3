"""The defaults of the ``qp-power`` resolver, importable without SciPy or a QP backend.

:mod:`mmqp.scenario` declares the resolver's option from these (it imports no
heavy dependency); :mod:`mmqp.resolve.power` explains what each one does.
"""

from __future__ import annotations

__all__ = ["AUX_REGULARISATION", "DEFAULT_V0_WEIGHT"]

#: Default ε of the term ε·½‖v − v0‖² [W/(m/s)² or W/(rad/s)²]: the smallest power of
#: ten at which every cell of the default ``mmqp compare`` matrix tracked within the
#: issue's fairness rule (RMS error ≤ 1.1×, max ≤ 2× eq. (11)'s); below it the per-tick
#: minimiser spends the arm's reach and loses the path (docs/qp-power.md). It outweighs
#: the power terms (H's diagonal is 0.6–118 W per unit²): v0 is not a tie-breaker here.
DEFAULT_V0_WEIGHT = 1000.0

#: δ of the auxiliary variables' regularisation, relative to the v-block's diagonal.
AUX_REGULARISATION = 1e-6
