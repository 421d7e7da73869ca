"""Build frozen dataclasses from YAML mappings, with errors that name the file, the key and why.

Flat, explicit and small: every field of the dataclass is a key; nested dataclasses are nested
mappings; ``float`` fields accept ints; an ``enum.Enum`` field takes one of its values; unknown
keys are errors (a typo must not be ignored). A field whose type depends on its contents (a
section that is one of several dataclasses) names its parser in its metadata (:data:`PARSE`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from roadest_can import yamlfile
from roadest_can.errors import ConfigError

T = TypeVar("T")

#: ``field(metadata={PARSE: parse})``: ``parse(value, source, key)`` builds that field's value
PARSE = "parse"


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file strictly (:mod:`roadest_can.yamlfile`); a missing or malformed file is a
    ConfigError naming it."""
    return yamlfile.load_yaml(path)


def _convert(value: Any, hint: Any, source: object, key: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _convert(value, inner, source, key)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return build(hint, value, source, key)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        if isinstance(value, hint):
            return value
        try:
            return hint(value)
        except ValueError:
            choices = ", ".join(str(member.value) for member in hint)
            raise ConfigError(source, key, f"{value!r} is not one of: {choices}") from None
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(source, key, f"expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(source, key, f"must be finite, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"expected a string, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, key, f"expected a list, got {value!r}")
        item = args[0] if args else Any
        return tuple(_convert(v, item, source, f"{key}[{i}]") for i, v in enumerate(value))
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(source, key, f"expected a mapping, got {value!r}")
        return dict(value)
    return value


def build(cls: type[T], mapping: Any, source: object, prefix: str = "") -> T:
    """``cls(**mapping)`` with every value checked against the field's type."""
    where = prefix or "<top level>"
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, dict):
        raise ConfigError(source, where, f"expected a mapping, got {type(mapping).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    for key in mapping:
        if key not in fields:
            raise ConfigError(
                source,
                f"{prefix}.{key}" if prefix else str(key),
                f"unknown key (expected one of: {', '.join(fields)})",
            )
    values = {}
    for name in fields:
        if name in mapping:
            key = f"{prefix}.{name}" if prefix else name
            parse = fields[name].metadata.get(PARSE)
            if parse is not None:
                values[name] = parse(mapping[name], source, key)
            else:
                values[name] = _convert(mapping[name], hints[name], source, key)
    try:
        return cls(**values)
    except ConfigError as exc:
        item = f"{prefix}.{exc.item}" if prefix and not exc.item.startswith(prefix) else exc.item
        raise ConfigError(source, item, exc.problem) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(source, where, str(exc)) from None


def as_mapping(config: Any) -> Any:
    """The plain mapping (lists, strings, numbers) a config dataclass is built from: the inverse
    of :func:`build`, for writing a config out (JSON, YAML) or hashing it."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return {f.name: as_mapping(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, enum.Enum):
        return config.value
    if isinstance(config, (tuple, list)):
        return [as_mapping(v) for v in config]
    if isinstance(config, dict):
        return {k: as_mapping(v) for k, v in config.items()}
    return config


def require_signs(
    source: object,
    config: object,
    *,
    positive: tuple[str, ...] = (),
    non_negative: tuple[str, ...] = (),
) -> None:
    """A :class:`ConfigError` (``source``, the field, why) for the first field of ``config`` named
    in ``positive`` that is not > 0, else the first in ``non_negative`` that is not >= 0 (NaN is
    neither); for the ``__post_init__`` of config dataclasses."""
    for names, sign, ok in ((positive, ">", _is_positive), (non_negative, ">=", _is_non_negative)):
        for name in names:
            value = getattr(config, name)
            if not ok(value):
                raise ConfigError(source, name, f"must be {sign} 0, got {value!r}")


def require_at_most(source: object, config: object, limits: dict[str, float]) -> None:
    """A :class:`ConfigError` for the first field of ``config`` named in ``limits`` that is
    above its limit: a figure beyond any vehicle is a typo (``1e300``, a unit slip) that the
    sign checks let through and the estimator would turn into overflow or a confident nonsense."""
    for name, limit in limits.items():
        value = getattr(config, name)
        if value is not None and value > limit:
            raise ConfigError(source, name, f"must be at most {limit:g}, got {value!r}")


def _is_positive(value: float) -> bool:
    return value > 0


def _is_non_negative(value: float) -> bool:
    return value >= 0
