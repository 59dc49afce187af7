"""Build typed, frozen dataclasses from YAML mappings, rejecting unknown keys and wrong types.

Every error names the file and the dotted key (``robot.radius_m``) in one line. Supported field
types: bool, int, float, str, Literal[...], tuple[int, int], tuple[float, float], list[X],
X | None and nested dataclasses. A field may carry ``metadata={"min": a, "max": b}`` bounds;
:mod:`soadwa_cli.experiments.limits` adds upper bounds, and every float must be finite. Messages
quote at most a short prefix of a bad value.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import Any, Literal, get_args, get_origin, get_type_hints

from soadwa_cli.errors import InputError, short
from soadwa_cli.experiments import limits


@functools.lru_cache(maxsize=None)
def _layout(cls: type) -> tuple[dict, dict]:
    """(type hints, init fields by name) of dataclass `cls`, once a class: resolving the hints of
    postponed annotations was most of the time of building a config's algorithm settings."""
    return get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls) if f.init}


def build(cls: type, data: Any, key: str, source: str) -> Any:
    """Instantiate dataclass `cls` from mapping `data` (at dotted `key` of file `source`)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"key '{key or '<top>'}': expected a mapping, got {_kind(data)}", source=source)
    hints, fields = _layout(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        name = str(unknown[0]) if len(str(unknown[0])) <= 40 else short(str(unknown[0]))
        where = f"{key}.{name}" if key else name
        raise InputError(f"unknown key '{where}' (allowed: {', '.join(sorted(fields))})", source=source)
    values = {}
    for name, f in fields.items():
        sub = f"{key}.{name}" if key else name
        if name in data:
            values[name] = convert(hints[name], data[name], sub, source)
            bounds = f.metadata
            v = values[name]
            if v is not None and "min" in bounds and v < bounds["min"]:
                raise InputError(f"key '{sub}': must be >= {bounds['min']}, got {v}", source=source)
            if v is not None and "max" in bounds and v > bounds["max"]:
                raise InputError(f"key '{sub}': must be <= {bounds['max']}, got {v}", source=source)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InputError(f"missing key '{sub}'", source=source)
    for name, value in values.items():  # the limits module's bounds, and +-DEFAULT_MAX_ABS
        check_bounds(value, limits.bounds(cls, name, fields[name].metadata), f"{key}.{name}" if key else name,
                     source)
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise InputError(f"key '{key or '<top>'}': {exc}", source=source) from None


def check_bounds(value: Any, bounds: dict, key: str, source: str) -> None:
    """Numbers (also inside tuples and lists) within `bounds`; without a "max", within
    +-limits.DEFAULT_MAX_ABS."""
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            check_bounds(v, bounds, f"{key}[{i}]", source)
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    low = bounds.get("min", -limits.DEFAULT_MAX_ABS)
    high = bounds.get("max", limits.DEFAULT_MAX_ABS)
    if value < low:
        raise InputError(f"key '{key}': must be >= {low}, got {short(value)}", source=source)
    if value > high:
        raise InputError(f"key '{key}': must be <= {high}, got {short(value)}", source=source)


def convert(tp: Any, value: Any, key: str, source: str) -> Any:
    origin = get_origin(tp)
    args = get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        errors = []
        for a in inner:
            try:
                return convert(a, value, key, source)
            except InputError as exc:
                errors.append(exc)
        raise errors[0]
    if origin is Literal:
        if value not in args:
            raise InputError(f"key '{key}': expected one of {', '.join(map(str, args))}, got {short(value)}",
                             source=source)
        return value
    if dataclasses.is_dataclass(tp):
        return build(tp, value, key, source)
    if origin is tuple:
        if not isinstance(value, (list, tuple)) or (args[-1] is not Ellipsis and len(value) != len(args)):
            raise InputError(f"key '{key}': expected a list of {len(args)} values, got {short(value)}", source=source)
        if args and args[-1] is Ellipsis:
            return tuple(convert(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value))
        return tuple(convert(a, v, f"{key}[{i}]", source) for i, (a, v) in enumerate(zip(args, value)))
    if origin is list:
        if not isinstance(value, list):
            raise InputError(f"key '{key}': expected a list, got {_kind(value)}", source=source)
        return [convert(args[0], v, f"{key}[{i}]", source) for i, v in enumerate(value)]
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"key '{key}': expected true or false, got {short(value)}", source=source)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"key '{key}': expected a whole number, got {short(value)}", source=source)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"key '{key}': expected a number, got {short(value)}", source=source)
        try:
            number = float(value)
        except OverflowError:
            raise InputError(f"key '{key}': number too large, got {short(value)}", source=source) from None
        if not math.isfinite(number):
            raise InputError(f"key '{key}': must be a finite number, got {short(value)}", source=source)
        return number
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"key '{key}': expected a string, got {short(value)}", source=source)
        return value
    if tp is Any:
        return value
    raise TypeError(f"unsupported schema type {tp!r} at {key}")


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "a string"}.get(type(value)) or short(value)


def to_dict(obj: Any) -> Any:
    """Plain-data (JSON/YAML-ready) form of a config dataclass tree."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj
