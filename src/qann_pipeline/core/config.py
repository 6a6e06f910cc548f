"""Typed configuration: plain mappings (Hydra's composed config or DVC's ``params.yaml``) in,
frozen dataclasses out.

Every config section is a frozen dataclass whose fields carry a one-line docstring in the
comment beside them. :func:`from_mapping` builds one from a mapping and rejects, with the
dotted key in the message, unknown keys, missing keys, wrong types and out-of-range values, so
a bad value is a :class:`ConfigError` before any work starts.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


from .errors import QannError


class ConfigError(QannError, ValueError):
    """A config value is missing, of the wrong type, out of range, or unknown. The message
    starts with the dotted key (``env.sonar.max_range: ...``)."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _convert_union(value: Any, hint: Any, args: tuple, key: str) -> Any:
    """An optional value (``X | None``): None, or ``value`` as ``X``."""
    if value is None and type(None) in args:
        return None
    non_none = [a for a in args if a is not type(None)]
    if len(non_none) == 1:
        return _convert(value, non_none[0], key)
    raise TypeError(f"unsupported union {hint}")  # pragma: no cover - programming error


def _convert_tuple(value: Any, args: tuple, key: str) -> tuple:
    """A list as a tuple: of any length (``tuple[X, ...]``) or of exactly the hint's items."""
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{key}: expected a list, got {type(value).__name__} {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
    return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))


def _convert_dict(value: Any, args: tuple, key: str) -> dict:
    """A mapping as a dict of string keys, each value as the hint's value type."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: expected a mapping, got {type(value).__name__}")
    return {str(k): _convert(v, args[1], f"{key}.{k}") for k, v in value.items()}


def _to_float(value: Any, key: str) -> float:
    """A finite number (an integer included) as a float."""
    if not _is_number(value):
        raise ConfigError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key}: must be finite, got {value!r}")
    return float(value)


def _to_int(value: Any, key: str) -> int:
    """An integer, or a float with an integer value (``3.0``); never a bool."""
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ConfigError(f"{key}: expected an integer, got {type(value).__name__} {value!r}")
    return int(value)


def _convert_scalar(value: Any, hint: Any, key: str) -> Any:
    """``value`` as a float, int, bool or str, checked."""
    if hint is float:
        return _to_float(value, key)
    if hint is int:
        return _to_int(value, key)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {type(value).__name__} {value!r}")
        return value
    raise TypeError(f"unsupported config type {hint}")  # pragma: no cover - programming error


def _convert(value: Any, hint: Any, key: str) -> Any:
    """``value`` as the field type ``hint`` (nested dataclasses, unions with None, literals,
    tuples, dicts, scalars); errors name ``key``."""
    if hint is Any:  # passed through as plain data (e.g. a library's keyword arguments)
        return value
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _convert_union(value, hint, args, key)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{key}: must be one of {list(args)}, got {value!r}")
        return value
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, key)
    if origin is tuple:
        return _convert_tuple(value, args, key)
    if origin is dict:
        return _convert_dict(value, args, key)
    return _convert_scalar(value, hint, key)


def from_mapping(cls: type[T], data: Any, prefix: str) -> T:
    """Build the dataclass ``cls`` from ``data``; errors name ``prefix.key``.

    Missing keys take the field's default where it has one. After construction the
    instance's ``check(prefix)`` method, if any, validates ranges.
    """
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix}: expected a mapping, got {type(data).__name__} {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        raise ConfigError(f"{prefix}.{unknown[0]}: unknown key (known: {', '.join(fields)})")
    kwargs = {}
    for name, field in fields.items():
        key = f"{prefix}.{name}" if prefix else name
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], key)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}: missing")
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if check is not None:
        check(prefix)
    return obj


def parse(cls: type[T], data: Any, prefix: str) -> T:
    """``data`` as the config dataclass ``cls``: an instance passes through; a mapping (None:
    every default) is validated, errors naming ``prefix.key``."""
    if isinstance(data, cls):
        return data
    return from_mapping(cls, data, prefix)


def section(cfg: Any, name: str, cls: type[T]) -> T:
    """Section ``name`` of a whole config (a mapping such as params.yaml, or a PipelineConfig)
    as the dataclass ``cls``, validated; a stage reads only the sections it needs."""
    data = getattr(cfg, name) if dataclasses.is_dataclass(cfg) else (cfg or {}).get(name)
    return parse(cls, data, name)


def require(condition: bool, key: str, message: str) -> None:
    """Raise :class:`ConfigError` naming ``key`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{key}: {message}")


def check_range(value: tuple[float, float], key: str, low: float = -math.inf) -> None:
    """A ``[min, max]`` pair with ``low <= min <= max``."""
    require(value[0] <= value[1], key, f"min {value[0]} exceeds max {value[1]}")
    require(value[0] >= low, key, f"values must be >= {low}, got {list(value)}")


def to_dict(obj: Any) -> Any:
    """A dataclass config back to plain data (tuples as lists), e.g. for JSON."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def omegaconf_message(exc: Exception) -> str:
    """A Hydra or OmegaConf error in one line, the key first where it names one
    (``ann.a: Recursive interpolation detected``)."""
    key = getattr(exc, "full_key", None)
    text = " ".join(str(getattr(exc, "msg", None) or exc).split())
    text = text.split(" full_key:")[0]
    return f"{key}: {text}"[:300] if key else text[:300]


def load_params(path: str | Path = "params.yaml") -> dict[str, Any]:
    """Read DVC's ``params.yaml`` (composed from ``conf/``) into a plain dict."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: not found (it is composed from conf/)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data
