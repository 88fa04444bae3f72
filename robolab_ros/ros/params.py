"""Declare, type and validate node parameters from one table per node.

Each node module has a ``PARAMETERS`` dict ``name -> Param``. The node declares them all
with defaults and descriptions (STYLE.md), validates them at start (a bad value stops the
node with one line naming the parameter, the value and what is allowed), and the launcher
reads the same table to reject unknown ``--set NODE.PARAM`` names and to coerce values to
the declared type before they reach rclpy.

Live tuning: a ``Param(..., live=True)`` may be changed while the node runs (``robolab param
set``, any ROS 2 parameter client). :func:`declare_all` installs one set-parameters callback
that, for a change of one or more parameters at once, rejects every structural parameter
(``live`` False: "read at start only"), runs the same type coercion and check as at start,
and then hands the whole change to the node's ``apply(new, changes)`` hook, which may still
reject it by raising an :class:`~robolab_ros.errors.InputError` (the node's cross-checks and
its core objects' own validation); only then the node's namespace takes the new values. A
rejection keeps every old value and its reason reaches the client. The callback runs in the
node's executor between callbacks, so a change takes effect at the next tick.

No rclpy import at module level: the launcher and tests use the tables without ROS.
"""

import array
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
    an optional ``check(value) -> str | None`` returning what is allowed when bad, and
    ``live``: may change while the node runs (else it is read at start only)."""

    default: Any
    description: str
    check: Optional[Callable[[Any], Optional[str]]] = None
    live: bool = False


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
    takes the default list's element type; an ``array.array`` (how rclpy hands over a
    double or integer array) counts as a list.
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
        # rclpy hands a set double or integer array over as an array.array
        if isinstance(value, (list, tuple, array.array)):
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


def check_change(table, changes, values, apply=None):
    """Validate a requested change ``{name: value}`` of the parameters of ``table``.

    ``values`` is the node's namespace of current values. Names not in ``table`` (rclpy's
    own, e.g. ``use_sim_time``) pass untouched. Returns the coerced changes; raises
    ParameterError naming the first parameter that is read at start only or invalid, or
    whatever ``apply(new, changes)`` raises (an InputError) when the node refuses. Nothing
    is changed here: the caller stores the values once everything has passed.
    """
    coerced = {}
    for name, value in changes.items():
        if name not in table:
            continue
        param = table[name]
        if not param.live:
            raise ParameterError(f'parameter {name!r} is read at start only (a structural '
                                 'parameter: restart the node to change it)')
        coerced[name] = validate(name, param, value)
    if coerced and apply is not None:
        new = SimpleNamespace(**dict(vars(values), **coerced))
        apply(new, coerced)
    return coerced


def live_names(table):
    """Names of the parameters of ``table`` that may change while the node runs."""
    return [name for name, param in table.items() if param.live]


def declare_all(node, table, apply=None):
    """Declare every parameter of ``table`` on ``node``; return validated values.

    Also installs the set-parameters callback of live tuning (module docstring): it rejects
    the parameters read at start only, validates the live ones as at start, calls
    ``apply(new, changes)`` (``new``: a namespace of all values with the change applied,
    ``changes``: the coerced new values by name), and on success updates the returned
    namespace in place, so the node reads the new values at its next tick.
    """
    from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

    values = {}
    for name, param in table.items():
        default = list(param.default) if isinstance(param.default, tuple) else param.default
        node.declare_parameter(name, default, ParameterDescriptor(description=param.description))
        values[name] = validate(name, param, node.get_parameter(name).value)
    namespace = SimpleNamespace(**values)

    def on_set(params):
        try:
            coerced = check_change(table, {p.name: p.value for p in params}, namespace, apply)
        except ValueError as exc:       # ParameterError, the core's InputError/DimensionError
            return SetParametersResult(successful=False, reason=str(exc))
        for name, value in coerced.items():
            setattr(namespace, name, value)
        if coerced:
            node.get_logger().info('parameters changed: ' + ', '.join(
                f'{name} = {value!r}' for name, value in coerced.items()))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return namespace
