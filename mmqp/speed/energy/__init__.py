"""The speed law ``energy`` and ``energy-online``: the profile of least identified energy.

The package's modules, each one idea:

* ``law`` — the law ``energy``: the energy-optimal profile, within the wheels' limits;
* ``model`` — the power model P(v, Γ, a) behind it, and its least-squares fit;
* ``ident`` — the model identified from the plant and meter, and cached;
* ``profile`` — the energy-optimal speed profile: a dynamic programme over arc length;
* ``error`` — the tracking-error model behind the error budget;
* ``budget`` — the error budget: a speed cap where the error model says so;
* ``online`` — the law ``energy-online``: re-identified from the meter as it runs;
* ``prior`` — where the online law's model starts;
* ``rls`` — recursive least squares with forgetting.

The names below are loaded lazily (PEP 562): ``from mmqp.speed.energy import EnergySpeed``
imports :mod:`mmqp.speed.energy.law` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...registry import lazy_face

if TYPE_CHECKING:
    from .budget import budget_cap
    from .error import ErrorModel, fit_error_model
    from .ident import Identification, cached_fit, identify
    from .law import EnergySpeed, make_energy_law
    from .model import PowerSample, SpeedPowerModel, fit_power_model
    from .online import OnlineEnergySpeed, make_online_law
    from .prior import Prior, prior_model
    from .profile import SpeedProfile, optimal_profile
    from .rls import RecursiveFit

__all__ = [
    "EnergySpeed",
    "ErrorModel",
    "Identification",
    "OnlineEnergySpeed",
    "PowerSample",
    "Prior",
    "RecursiveFit",
    "SpeedPowerModel",
    "SpeedProfile",
    "budget_cap",
    "cached_fit",
    "fit_error_model",
    "fit_power_model",
    "identify",
    "make_energy_law",
    "make_online_law",
    "optimal_profile",
    "prior_model",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "EnergySpeed": "law",
    "ErrorModel": "error",
    "Identification": "ident",
    "OnlineEnergySpeed": "online",
    "PowerSample": "model",
    "Prior": "prior",
    "RecursiveFit": "rls",
    "SpeedPowerModel": "model",
    "SpeedProfile": "profile",
    "budget_cap": "budget",
    "cached_fit": "ident",
    "fit_error_model": "error",
    "fit_power_model": "model",
    "identify": "ident",
    "make_energy_law": "law",
    "make_online_law": "online",
    "optimal_profile": "profile",
    "prior_model": "prior",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
