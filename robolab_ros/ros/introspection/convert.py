"""Messages <-> YAML / CSV / dicts, as ``ros2 topic echo`` prints them and ``ros2 topic pub``
reads them.

rosidl_runtime_py (what ros2cli uses: ``message_to_yaml``, ``message_to_csv``,
``set_message_fields``) is not on PyPI, so the same conversions are written here over the
generated classes' own introspection (``get_fields_and_field_types()`` for the field order,
``SLOT_TYPES`` for the field types). No rclpy import: the functions work on message objects.

>>> from std_msgs.msg import Float64MultiArray
>>> msg = Float64MultiArray()
>>> set_message_fields(msg, {'data': [1, 2.5]})
>>> print(message_to_yaml(msg), end='')
layout:
  dim: []
  data_offset: 0
data:
- 1.0
- 2.5
>>> message_to_csv(msg)
'0,1.0,2.5'
>>> try:
...     set_message_fields(msg, {'data': 'x'})
... except FieldError as exc:
...     print(exc)
field 'data': expected a list of float64, got str 'x'
"""

import array
import importlib
import sys

import yaml

from robolab_ros.errors import InputError

DEFAULT_TRUNCATE_LENGTH = 128  # ros2 topic echo's default


class FieldError(InputError):
    """A YAML value does not fit a message field (names the field and both types)."""


def is_message(value):
    return hasattr(type(value), 'get_fields_and_field_types') and \
        hasattr(type(value), 'SLOT_TYPES')


def type_string(msg):
    """'pkg/msg/Name' of a message (instance or class)."""
    cls = msg if isinstance(msg, type) else type(msg)
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def field_names(msg):
    """Field names of ``msg`` in the order of its ``.msg`` file."""
    return list(msg.get_fields_and_field_types())


# --- message -> YAML / CSV -------------------------------------------------------------

def _plain(value, truncate_length):
    """``value`` as plain Python (dicts, lists, scalars), sequences and strings truncated."""
    if is_message(value):
        return message_to_dict(value, truncate_length)
    if isinstance(value, bytes):
        value = ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, (list, tuple, array.array)) or hasattr(value, 'tolist'):
        items = value.tolist() if hasattr(value, 'tolist') else list(value)
        if not isinstance(items, list):  # a numpy scalar
            return items
        cut = truncate_length is not None and len(items) > truncate_length
        out = [_plain(v, truncate_length) for v in (items[:truncate_length] if cut else items)]
        return out + ['...'] if cut else out
    return value


def message_to_dict(msg, truncate_length=None):
    """``msg`` as nested dicts in field order (what ``ros2 topic echo`` dumps)."""
    return {name: _plain(getattr(msg, name), truncate_length) for name in field_names(msg)}


def message_to_yaml(msg, truncate_length=DEFAULT_TRUNCATE_LENGTH):
    """``msg`` as block YAML, fields in ``.msg`` order (``ros2 topic echo`` without ``---``)."""
    return yaml.dump(message_to_dict(msg, truncate_length), allow_unicode=True,
                     width=sys.maxsize, default_flow_style=False, sort_keys=False)


def message_to_csv(msg, truncate_length=DEFAULT_TRUNCATE_LENGTH):
    """Every leaf value of ``msg`` in field order, comma separated (``echo --csv``)."""
    return ','.join(_csv_fields(msg, truncate_length))


def _csv_fields(msg, truncate_length):
    for name in field_names(msg):
        value = getattr(msg, name)
        if is_message(value):
            yield from _csv_fields(value, truncate_length)
            continue
        plain = _plain(value, truncate_length)
        if isinstance(plain, list):
            for item in plain:
                if isinstance(item, dict):
                    yield from _csv_dict(item)
                else:
                    yield str(item)
        else:
            yield str(plain)


def _csv_dict(d):
    for v in d.values():
        if isinstance(v, dict):
            yield from _csv_dict(v)
        elif isinstance(v, list):
            for item in v:
                yield from (_csv_dict(item) if isinstance(item, dict) else [str(item)])
        else:
            yield str(v)


def get_field(msg, path):
    """The value at ``path`` ('pose.position', as ``echo --field``) or raise FieldError."""
    value = msg
    parts = [p for p in path.split('.') if p]
    if not parts:
        raise FieldError(f"invalid field {path!r}")
    for i, part in enumerate(parts):
        if not is_message(value) or part not in field_names(value):
            where = '.'.join(parts[:i]) or type(msg).__name__
            valid = ', '.join(field_names(value)) if is_message(value) else 'none (a value)'
            raise FieldError(f"invalid field {path!r}: {where} has no field {part!r}; "
                             f"its fields: {valid}")
        value = getattr(value, part)
    return value


# --- YAML / dict -> message ------------------------------------------------------------

_INTS = {'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'char'}
_FLOATS = {'float', 'double', 'long double', 'float32', 'float64'}
_FLOAT_NAMES = {'float': 'float32', 'double': 'float64', 'long double': 'float64'}


def _type_name(slot):
    """Readable name of a rosidl_parser type: 'float64', 'string', 'geometry_msgs/Pose'."""
    if hasattr(slot, 'value_type'):
        return f'a list of {_type_name(slot.value_type)}'
    if hasattr(slot, 'namespaces'):
        return '/'.join(list(slot.namespaces) + [slot.name])
    if hasattr(slot, 'typename'):
        return _FLOAT_NAMES.get(slot.typename, slot.typename)
    return 'string'  # (Bounded)String / WString


def _got(value):
    return f'{type(value).__name__} {value!r}'


def _message_class(slot):
    module = importlib.import_module('.'.join(slot.namespaces))
    return getattr(module, slot.name)


def _convert(path, slot, value):
    """``value`` converted for a field of type ``slot`` or FieldError naming both types."""
    if hasattr(slot, 'value_type'):  # Array, (Bounded/Unbounded)Sequence
        if not isinstance(value, (list, tuple)):
            raise FieldError(f'field {path!r}: expected {_type_name(slot)}, got {_got(value)}')
        return [_convert(f'{path}[{i}]', slot.value_type, v) for i, v in enumerate(value)]
    if hasattr(slot, 'namespaces'):  # nested message
        if not isinstance(value, dict):
            raise FieldError(f'field {path!r}: expected a mapping for {_type_name(slot)}, '
                             f'got {_got(value)}')
        sub = _message_class(slot)()
        set_message_fields(sub, value, path)
        return sub
    name = getattr(slot, 'typename', 'string')
    if name == 'boolean':
        if isinstance(value, bool):
            return value
    elif name == 'octet':  # ROS 'byte': a bytes object of length 1 in rclpy
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255:
            return bytes([value])
    elif name in _INTS:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif name in _FLOATS:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif isinstance(value, str):  # string, wstring
        return value
    raise FieldError(f'field {path!r}: expected {_type_name(slot)}, got {_got(value)}')


def set_message_fields(msg, values, prefix=''):
    """Fill ``msg`` from a dict (parsed YAML); unknown fields and type mismatches raise
    :class:`FieldError` naming the field path and both types."""
    if not isinstance(values, dict):
        raise FieldError(f'the message values must be a YAML mapping like "{{data: 1}}"; '
                         f'got {_got(values)}')
    names = field_names(msg)
    slots = dict(zip(names, type(msg).SLOT_TYPES))
    for key, value in values.items():
        path = f'{prefix}.{key}' if prefix else str(key)
        if key not in slots:
            raise FieldError(f'field {path!r} is not a field of {type_string(msg)}; '
                             f'its fields: {", ".join(names)}')
        converted = _convert(path, slots[key], value)
        try:
            setattr(msg, key, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            raise FieldError(f'field {path!r}: value {value!r} rejected: {exc}') from None
