"""The actuators' constants: the table, its estimated values and their ranges, parameter sets.

The package's modules, each one idea:

* ``table`` — the actuator table: servo constants for the meter and the plant, roles;
* ``estimates`` — the estimated constants of a table: their ranges and reasons;
* ``param_sets`` — named parameter sets: values for a table's estimated constants;
* ``constants`` — every constant of a table with its provenance (``mmqp params``).

Every constant carries its source, or is marked estimated with a range.

The names below are loaded lazily (PEP 562): ``from mmqp.actuators import ACTUATOR_ROLES``
imports :mod:`mmqp.actuators.table` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .constants import ParameterRow, format_parameters, parameter_rows, parameters_document
    from .estimates import Estimate, parse_estimates
    from .param_sets import (
        DEFAULT_SET,
        PAPER_FIT_SET,
        PARAMETER_SETS,
        check_parameter_set,
        load_parameter_set,
        parameter_table,
    )
    from .table import (
        ACTUATOR_ROLES,
        DRIVE_ROLES,
        ROLE_ARM,
        ROLE_DRIVE_LEFT,
        ROLE_DRIVE_RIGHT,
        ActuatorSpec,
        ActuatorTable,
        load_actuator_table,
    )

__all__ = [
    "ACTUATOR_ROLES",
    "DEFAULT_SET",
    "DRIVE_ROLES",
    "PAPER_FIT_SET",
    "PARAMETER_SETS",
    "ROLE_ARM",
    "ROLE_DRIVE_LEFT",
    "ROLE_DRIVE_RIGHT",
    "ActuatorSpec",
    "ActuatorTable",
    "Estimate",
    "ParameterRow",
    "check_parameter_set",
    "format_parameters",
    "load_actuator_table",
    "load_parameter_set",
    "parameter_rows",
    "parameter_table",
    "parameters_document",
    "parse_estimates",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "ACTUATOR_ROLES": "table",
    "DEFAULT_SET": "param_sets",
    "DRIVE_ROLES": "table",
    "PAPER_FIT_SET": "param_sets",
    "PARAMETER_SETS": "param_sets",
    "ROLE_ARM": "table",
    "ROLE_DRIVE_LEFT": "table",
    "ROLE_DRIVE_RIGHT": "table",
    "ActuatorSpec": "table",
    "ActuatorTable": "table",
    "Estimate": "estimates",
    "ParameterRow": "constants",
    "check_parameter_set": "param_sets",
    "format_parameters": "constants",
    "load_actuator_table": "table",
    "load_parameter_set": "param_sets",
    "parameter_rows": "constants",
    "parameter_table": "param_sets",
    "parameters_document": "constants",
    "parse_estimates": "estimates",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
