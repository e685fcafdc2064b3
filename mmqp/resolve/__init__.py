"""Redundancy resolvers behind one interface, and the registry that names them.

A resolver turns the task J v = b, a secondary velocity v0 and the tick's
bounds into the command v (:class:`~mmqp.resolve.base.Resolver`). The package
registers the closed form of eq. (11) (``pinv``), its weighted QP mirror
(``qp``) and the power-cost QP (``qp-power``); other packages add resolvers
through the entry-point group ``mmqp.resolvers``. A registered factory takes
``(scenario, robot)`` and returns a :class:`Resolver`.

The resolver classes are imported on first use, so that listing the names
(to check a scenario) imports neither SciPy nor a QP backend.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from ..limits.box import Bounds
from ..registry import Registry
from .base import DEFAULT_BACKEND, FALLBACKS, Resolution, Resolver, Status

__all__ = [
    "DEFAULT_BACKEND",
    "FALLBACKS",
    "RESOLVERS",
    "Bounds",
    "PowerQP",
    "PseudoInverse",
    "Resolution",
    "Resolver",
    "Status",
    "WeightedQP",
]

#: Resolvers by name: factory(scenario, robot) -> Resolver. (The factory's arguments
#: are not typed here: the Scenario checks its names against this registry, so naming
#: its type would close a circle of imports.)
RESOLVERS: Registry[Callable[..., Resolver]] = Registry("resolver", "mmqp.resolvers")
RESOLVERS.register(
    "pinv",
    "mmqp.resolve.pseudoinverse:from_scenario",
    doc="the closed-form law of eq. (11), saturated into the bounds",
)
RESOLVERS.register(
    "qp",
    "mmqp.resolve.qp:from_scenario",
    doc="its weighted QP mirror, bounds as constraints",
)
RESOLVERS.register(
    "qp-power",
    "mmqp.resolve.power:from_scenario",
    doc="the QP of least modelled electrical power, with a pull towards v0",
)

RESOLVERS.register(
    "mpc",
    "mmqp.resolve.mpc:from_scenario",
    doc="receding horizon over the path ahead: the platform's line within the arm's reach",
)

_LAZY = {"PowerQP": ".power", "PseudoInverse": ".pseudoinverse", "WeightedQP": ".qp"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
