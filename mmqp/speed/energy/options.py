"""The energy laws' option values (no heavy import: the Scenario reads them)."""

from __future__ import annotations

__all__ = ["BUDGET_PAPER", "ONLINE_PRIORS", "PRIOR_PLANT"]

#: Where the ``energy-online`` law's prior comes from (:mod:`mmqp.speed.energy.prior`).
ONLINE_PRIORS = ("auto", "ident", "table")

#: The ``error_budget`` value that means "the error the paper's ROC law is predicted to have".
BUDGET_PAPER = "paper"

#: The ``prior_params`` value that means "the plant's own parameter set".
PRIOR_PLANT = "plant"
