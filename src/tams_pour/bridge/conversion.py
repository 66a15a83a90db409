"""genpy messages <-> the JSON objects of the rosbridge v2 protocol.

The encoding is rosbridge_suite's (``message_conversion.py``), so roslibjs and roslibpy read
and write our messages unchanged:

- a message is an object with one member per field, nested messages are nested objects;
- ``time`` and ``duration`` are ``{"secs": int, "nsecs": int}``;
- ``uint8[]`` and ``char[]`` (variable or fixed length) are base64 strings (input also takes a
  list of integers);
- floats that JSON cannot carry (NaN, +-inf) go out as ``null``; ``null`` comes in as NaN;
- constants are not fields: they are neither written nor read;
- on input a missing field keeps the message's default; an unknown field, a value of the wrong
  type or an integer out of its type's range raises :class:`ConversionError` naming the field
  path, e.g. ``pose.position.x: expected a number, got "a"``.

Conversion is pure (no rospy, no parameters): the caller looks up the message class.
"""
from __future__ import annotations

import base64
import binascii
import math
from collections.abc import Callable
from typing import Any

import genpy

__all__ = ['ConversionError', 'message_to_json', 'json_to_message', 'populate']

BYTE_ARRAYS = ('uint8', 'char')
INT_RANGES = {
    'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1), 'byte': (-2 ** 7, 2 ** 7 - 1),
    'char': (0, 2 ** 8 - 1), 'int16': (-2 ** 15, 2 ** 15 - 1), 'uint16': (0, 2 ** 16 - 1),
    'int32': (-2 ** 31, 2 ** 31 - 1), 'uint32': (0, 2 ** 32 - 1),
    'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1)}
FLOATS = ('float32', 'float64')
TIMES = ('time', 'duration')


class ConversionError(ValueError):
    """A JSON value does not fit the message field it is meant for."""


def _split_array(field_type: str) -> tuple[str, bool, int | None]:
    """``'float64[3]'`` -> ``('float64', True, 3)``; ``'string'`` -> ``('string', False, None)``."""
    if not field_type.endswith(']'):
        return field_type, False, None
    base, _, length = field_type[:-1].partition('[')
    return base, True, int(length) if length else None


# -- out: message -> JSON ----------------------------------------------------------------------

def message_to_json(message: genpy.Message) -> dict:
    """The JSON object (plain dicts, lists, numbers, strings) of a genpy message."""
    return {name: _value_to_json(getattr(message, name), field_type)
            for name, field_type in zip(message.__slots__, message._slot_types)}


def _value_to_json(value: Any, field_type: str) -> Any:
    base, is_array, _ = _split_array(field_type)
    if is_array:
        if base in BYTE_ARRAYS:
            raw = bytes(value) if not isinstance(value, (bytes, bytearray)) else value
            return base64.b64encode(raw).decode('ascii')
        return [_value_to_json(v, base) for v in value]
    if base in FLOATS:
        number = float(value)
        return number if math.isfinite(number) else None
    if base in TIMES:
        return {'secs': int(value.secs), 'nsecs': int(value.nsecs)}
    if base in INT_RANGES or base == 'bool':
        return value
    if base == 'string':
        return value if isinstance(value, str) else value.decode('utf-8', 'replace')
    return message_to_json(value)


# -- in: JSON -> message -----------------------------------------------------------------------

MessageClass = Callable[[str], type]


def json_to_message(data: Any, message_class: type, class_for: MessageClass,
                    path: str = '') -> genpy.Message:
    """A new message of ``message_class`` filled from the JSON object ``data``.

    ``class_for`` maps a type name (``geometry_msgs/Pose``) to its class, for nested fields.
    """
    message = message_class()
    populate(message, data, class_for, path)
    return message


def populate(message: genpy.Message, data: Any, class_for: MessageClass, path: str = '') -> None:
    """Fill ``message`` in place from ``data`` (a JSON object; ``None`` keeps the defaults)."""
    if data is None:
        return
    if not isinstance(data, dict):
        raise ConversionError(f'{path or "message"}: expected an object for '
                              f'{message._type}, got {_show(data)}')
    types = dict(zip(message.__slots__, message._slot_types))
    for name, value in data.items():
        where = f'{path}.{name}' if path else name
        if name not in types:
            raise ConversionError(f'{where}: {message._type} has no field {name!r} '
                                  f'(fields: {", ".join(message.__slots__)})')
        setattr(message, name, _value_from_json(value, types[name], class_for, where,
                                                getattr(message, name)))


def _value_from_json(value: Any, field_type: str, class_for: MessageClass, path: str,
                     current: Any) -> Any:
    base, is_array, length = _split_array(field_type)
    if is_array:
        if base in BYTE_ARRAYS and isinstance(value, str):
            try:
                items: Any = base64.b64decode(value, validate=True)
            except (binascii.Error, ValueError) as err:
                raise ConversionError(f'{path}: expected base64 for {field_type}: {err}') from err
        elif isinstance(value, list):
            items = [_value_from_json(v, base, class_for, f'{path}[{i}]', None)
                     for i, v in enumerate(value)]
            if base in BYTE_ARRAYS:
                items = bytes(items)
        else:
            raise ConversionError(f'{path}: expected a list for {field_type}, got {_show(value)}')
        if length is not None and len(items) != length:
            raise ConversionError(f'{path}: expected {length} elements for {field_type}, '
                                  f'got {len(items)}')
        return items
    if base == 'bool':
        if not isinstance(value, bool):
            raise ConversionError(f'{path}: expected true or false, got {_show(value)}')
        return value
    if base in INT_RANGES:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConversionError(f'{path}: expected an integer ({base}), got {_show(value)}')
        low, high = INT_RANGES[base]
        if not low <= value <= high:
            raise ConversionError(f'{path}: {value} is out of range for {base} [{low}, {high}]')
        return value
    if base in FLOATS:
        if value is None:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConversionError(f'{path}: expected a number ({base}), got {_show(value)}')
        return float(value)
    if base == 'string':
        if not isinstance(value, str):
            raise ConversionError(f'{path}: expected a string, got {_show(value)}')
        return value
    if base in TIMES:
        return _time_from_json(value, base, path)
    nested = current if current is not None else class_for(base)()
    populate(nested, value, class_for, path)
    return nested


def _time_from_json(value: Any, base: str, path: str) -> genpy.Time | genpy.Duration:
    kind = genpy.Time if base == 'time' else genpy.Duration
    if isinstance(value, dict):
        unknown = set(value) - {'secs', 'nsecs'}
        secs, nsecs = value.get('secs', 0), value.get('nsecs', 0)
        if unknown or not all(isinstance(v, int) and not isinstance(v, bool)
                              for v in (secs, nsecs)):
            raise ConversionError(f'{path}: expected {{"secs": int, "nsecs": int}} for {base}, '
                                  f'got {_show(value)}')
        try:
            return kind(secs, nsecs)
        except (TypeError, ValueError) as err:
            raise ConversionError(f'{path}: {err}') from err
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        try:
            return kind.from_sec(float(value))
        except (TypeError, ValueError) as err:
            raise ConversionError(f'{path}: {err}') from err
    raise ConversionError(f'{path}: expected {{"secs", "nsecs"}} for {base}, got {_show(value)}')


def _show(value: Any) -> str:
    text = repr(value) if not isinstance(value, str) else f'"{value}"'
    return text if len(text) <= 60 else text[:57] + '...'
