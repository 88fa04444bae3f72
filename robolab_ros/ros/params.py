"""Declare, type and validate node parameters from one table per node.

Each node module has a ``PARAMETERS`` dict ``name -> Param``. The node declares them all
with defaults and descriptions (STYLE.md), validates them at start (a bad value stops the
node with one line naming the parameter, the value and what is allowed), and the launcher
reads the same table to reject unknown ``--set NODE.PARAM`` names and to coerce values to
the declared type before they reach rclpy.

No rclpy import at module level: the launcher and tests use the tables without ROS.
"""

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Optional

from robolab_ros.errors import InputError


class ParameterError(InputError):
    """A parameter value failed validation (names the parameter, value and what is allowed)."""


@dataclass(frozen=True)
class Param:
    """One declared parameter: default (its type is the parameter's type), description,
    and an optional ``check(value) -> str | None`` returning what is allowed when bad."""

    default: Any
    description: str
    check: Optional[Callable[[Any], Optional[str]]] = None


# --- checks ------------------------------------------------------------------------------

def positive(v):
    return None if _finite(v) and v > 0 else 'a finite number > 0'


def non_negative(v):
    return None if _finite(v) and v >= 0 else 'a finite number >= 0'


def one_of(*choices):
    def check(v):
        return None if v in choices else 'one of ' + ', '.join(repr(c) for c in choices)
    return check


def finite_list(length=None):
    def check(v):
        if not all(_finite(x) for x in v):
            return 'a list of finite numbers'
        if length is not None and len(v) != length:
            return f'a list of {length} finite numbers (got {len(v)})'
        return None
    return check


def priority(v):
    return None if isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 99 else \
        'an integer in 0..99'


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# --- typing ------------------------------------------------------------------------------

def coerce(name, param, value):
    """Return ``value`` converted to the type of ``param.default`` or raise ParameterError.

    ints become floats where the default is a float (or a list of floats); an empty list
    takes the default list's element type.
    """
    d = param.default
    if isinstance(d, bool):
        if isinstance(value, bool):
            return value
    elif isinstance(d, int):
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif isinstance(d, float):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif isinstance(d, str):
        if isinstance(value, str):
            return value
    elif isinstance(d, (list, tuple)):
        if isinstance(value, (list, tuple)):
            kind = type(d[0]) if d else None
            if kind is float and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                     for x in value):
                return [float(x) for x in value]
            if kind is None or all(isinstance(x, kind) for x in value):
                return list(value)
    raise ParameterError(f'parameter {name!r}: value {value!r} has type '
                         f'{type(value).__name__}; expected {_type_name(d)}')


def _type_name(d):
    if isinstance(d, (list, tuple)):
        return f'a list of {type(d[0]).__name__}' if d else 'a list'
    return type(d).__name__


def validate(name, param, value):
    """Coerce and check one value; return it or raise ParameterError."""
    value = coerce(name, param, value)
    if param.check is not None:
        allowed = param.check(value)
        if allowed is not None:
            raise ParameterError(f'parameter {name!r} = {value!r} is invalid; allowed: {allowed}')
    return value


def declare_all(node, table):
    """Declare every parameter of ``table`` on ``node``; return validated values.

    Also installs a set-parameters callback that validates changes and rejects the
    parameters this node reads only at start.
    """
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

    values = {}
    for name, param in table.items():
        default = list(param.default) if isinstance(param.default, tuple) else param.default
        node.declare_parameter(name, default, ParameterDescriptor(description=param.description))
        values[name] = validate(name, param, node.get_parameter(name).value)

    def on_set(params):
        for p in params:
            if p.name in table:
                try:
                    validate(p.name, table[p.name], p.value)
                except ParameterError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                return SetParametersResult(successful=False,
                                           reason=f'parameter {p.name!r} is read at start only')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return SimpleNamespace(**values)
