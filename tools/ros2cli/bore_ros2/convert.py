"""Message <-> plain data conversion and YAML output in ros2cli's format (no rosidl_runtime_py on PyPI)."""

from __future__ import annotations

import array
import importlib
import sys
from collections import OrderedDict
from typing import Any

import yaml


class InvalidType(ValueError):
    """A type name that does not name an importable interface."""


def get_interface(type_name: str, kind: str = "msg") -> type:
    """Import ``pkg/<kind>/Name`` (or ``pkg/Name``) and return its class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != kind:
        raise InvalidType(type_name)
    package, sub, name = parts
    try:
        module = importlib.import_module(f"{package}.{sub}")
        cls = getattr(module, name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise InvalidType(type_name) from exc
    if not hasattr(cls, "get_fields_and_field_types") and kind == "msg":
        raise InvalidType(type_name)
    return cls


def type_name_of(cls: type) -> str:
    """'std_msgs/msg/String' for std_msgs.msg.String (the module path is pkg.msg._string)."""
    module = cls.__module__.split(".")
    return f"{module[0]}/{module[1]}/{cls.__name__}"


def _is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types") and hasattr(value, "__slots__")


def _convert(value: Any, truncate_length: int | None, no_arr: bool, no_str: bool) -> Any:
    if _is_message(value):
        return message_to_ordereddict(value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return "".join(chr(c) for c in value[:truncate_length]) + "..."
        return "".join(chr(c) for c in value)
    if isinstance(value, str):
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if type(value).__module__ == "numpy":  # numpy arrays (fixed-size fields) and numpy scalars
        value = value.tolist()
    if isinstance(value, array.array):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        items = list(value)
        truncated = truncate_length is not None and len(items) > truncate_length
        if truncated:
            items = items[:truncate_length]
        out = [_convert(v, truncate_length, no_arr, no_str) for v in items]
        if truncated:
            out.append("...")
        return out
    return value


def message_to_ordereddict(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False
) -> OrderedDict[str, Any]:
    """Fields in declaration order, nested messages as nested dicts, arrays as lists."""
    out: OrderedDict[str, Any] = OrderedDict()
    for name, field_type in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if no_arr and field_type.startswith("sequence<"):
            out[name] = f"<sequence type: {field_type[9:-1]}, length: {len(value)}>"
        elif no_arr and field_type.endswith("]"):
            out[name] = f"<array type: {field_type}>"
        elif no_str and isinstance(value, str):
            out[name] = f"<string length: {len(value)}>"
        else:
            out[name] = _convert(value, truncate_length, no_arr, no_str)
    return out


class _Dumper(yaml.SafeDumper):
    pass


def _represent_ordereddict(dumper: yaml.SafeDumper, data: OrderedDict[str, Any]) -> yaml.Node:
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items())


_Dumper.add_representer(OrderedDict, _represent_ordereddict)


def to_yaml(value: Any, *, flow_style: bool = False) -> str:
    return yaml.dump(
        value, Dumper=_Dumper, allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style
    )


def message_to_yaml(
    msg: Any,
    *,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    return to_yaml(
        message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str),
        flow_style=flow_style,
    )


def value_to_text(value: Any) -> str:
    """A non-message field value selected with --field, printed as ros2cli's echo prints it.

    ros2cli prints it raw, with ``str()``: a fixed-size numeric array (numpy) reads ``[249.84 250.15]``,
    a sequence ``array('d', [1.0, 2.0])``, a bool array ``[False, True]``, a string whole (untruncated).
    """
    return str(value)


def message_to_csv(msg: Any, *, truncate_length: int | None = None) -> str:
    values: list[str] = []

    def flatten(value: Any) -> None:
        if isinstance(value, dict):
            for v in value.values():
                flatten(v)
        elif isinstance(value, list):
            for v in value:
                flatten(v)
        else:
            values.append(str(value))

    flatten(_convert(msg, truncate_length, False, False))
    return ",".join(values)


def set_fields(msg: Any, values: dict[str, Any]) -> None:
    """Fill a message from a plain dict (the YAML argument of `topic pub` / `service call`)."""
    fields = msg.get_fields_and_field_types()
    for name, value in values.items():
        if name not in fields:
            raise ValueError(
                f"Failed to populate field: '{type(msg).__name__}' object has no attribute '{name}'"
            )
        current = getattr(msg, name)
        if _is_message(current) and isinstance(value, dict):
            set_fields(current, value)
        else:
            setattr(msg, name, value)
