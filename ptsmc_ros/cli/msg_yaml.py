"""ROS message to ros2cli-style YAML or CSV text, without rosidl_runtime_py.

Mirrors ``rosidl_runtime_py.message_to_yaml`` / ``message_to_csv``: fields in declaration order
(``get_fields_and_field_types()``), sequences longer than ``truncate_length`` cut with ``'...'``,
floats as PyYAML writes them (``1.0``, ``0.001``, ``1.0e-05``, ``.nan``).
"""
from __future__ import annotations

import array
import sys
from typing import Any

import numpy
import yaml
from rosidl_parser import definition

DEFAULT_TRUNCATE_LENGTH = 128
_SEQUENCES = (list, tuple, array.array, numpy.ndarray)


def is_message(value: Any) -> bool:
    """Whether ``value`` is a generated ROS message instance."""
    return hasattr(value, 'get_fields_and_field_types') and hasattr(value, 'SLOT_TYPES')


def _fields(msg: Any) -> list[tuple[str, Any]]:
    return list(zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES))


def _type_name(value_type: Any) -> str:
    if isinstance(value_type, definition.BasicType):
        return value_type.typename
    if isinstance(value_type, definition.AbstractString):
        return 'string'
    if isinstance(value_type, definition.AbstractWString):
        return 'wstring'
    if isinstance(value_type, definition.NamedType):
        return value_type.name
    if isinstance(value_type, definition.NamespacedType):
        return '/'.join(value_type.namespaced_name())
    return 'unknown'


def _array_info(value: Any, field_type: Any) -> str:
    """The ``--no-arr`` placeholder, e.g. ``<sequence type: double, length: 2>``."""
    name = _type_name(field_type.value_type)
    if isinstance(field_type, definition.Array):
        return f'<array type: {name}[{field_type.size}]>'
    if isinstance(field_type, definition.BoundedSequence):
        return f'<sequence type: {name}[{field_type.maximum_size}], length: {len(value)}>'
    if isinstance(field_type, definition.UnboundedSequence):
        return f'<sequence type: {name}, length: {len(value)}>'
    return 'unknown'


def convert_value(
    value: Any, *, field_type: Any = None, truncate_length: int | None = None,
    no_arr: bool = False, no_str: bool = False,
) -> Any:
    """Convert a field value to plain Python (dict, list, str, int, float, bool)."""
    options = dict(truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return ''.join(chr(c) for c in value[:truncate_length]) + '...'
        return ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, _SEQUENCES):
        if no_arr and field_type is not None:
            return _array_info(value, field_type)
        if truncate_length is not None and len(value) > truncate_length:
            return [convert_value(v, **options) for v in value[:truncate_length]] + ['...']
        return [convert_value(v, **options) for v in value]
    if isinstance(value, numpy.number):
        return value.item()
    if is_message(value):
        return message_to_dict(value, **options)
    return value


def message_to_dict(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
    no_str: bool = False,
) -> dict[str, Any]:
    """Convert a message to a dict whose keys follow the field declaration order."""
    return {
        name: convert_value(
            getattr(msg, name), field_type=field_type, truncate_length=truncate_length,
            no_arr=no_arr, no_str=no_str)
        for name, field_type in _fields(msg)}


def message_to_yaml(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
    no_str: bool = False, flow_style: bool = False,
) -> str:
    """Convert a message to YAML text (block style unless ``flow_style``)."""
    return yaml.safe_dump(
        message_to_dict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str),
        allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style, sort_keys=False)


def _csv_value(
    value: Any, field_type: Any, truncate_length: int | None, no_arr: bool, no_str: bool,
) -> str:
    if isinstance(value, _SEQUENCES):
        if no_arr and field_type is not None:
            return _array_info(value, field_type)
        items = [_csv_value(v, None, truncate_length, no_arr, no_str) for v in value]
        if truncate_length is not None and len(items) > truncate_length:
            items = items[:truncate_length] + ['...']
        return ','.join(items)
    if isinstance(value, str) and no_str:
        return f'<string length: <{len(value)}>>'
    if isinstance(value, (str, bytes)):
        if truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length] + (b'...' if isinstance(value, bytes) else '...')
        return str(value)
    if is_message(value):
        return message_to_csv(
            value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return str(value)


def message_to_csv(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False,
    no_str: bool = False,
) -> str:
    """Convert a message to one line of comma-separated values, nested fields flattened."""
    return ','.join(
        _csv_value(getattr(msg, name), field_type, truncate_length, no_arr, no_str)
        for name, field_type in _fields(msg))
