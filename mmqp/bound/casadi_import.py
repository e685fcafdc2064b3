"""The one place the bound imports CasADi: lazily, with the install hint on failure."""

from __future__ import annotations

from types import ModuleType

from ..errors import MmqpError

__all__ = ["CASADI_HINT", "MissingCasadiError", "require_casadi"]

#: What to install for the bound.
CASADI_HINT = "install it with `pip install mmqp[bound]` (or `pip install casadi`)"


class MissingCasadiError(MmqpError):
    """CasADi (with its bundled Ipopt) is not installed."""


def require_casadi() -> ModuleType:
    """Return the ``casadi`` module, or raise one line with the install hint.

    Raises:
        MissingCasadiError: CasADi cannot be imported.
    """
    try:
        import casadi
    except ImportError as exc:
        raise MissingCasadiError(
            f"the optimal-control bound needs CasADi ({exc}); {CASADI_HINT}"
        ) from exc
    return casadi
