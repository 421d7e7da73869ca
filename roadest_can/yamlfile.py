"""Reading YAML files the strict way: one loader for every config, errors naming file and line.

PyYAML's ``safe_load`` follows YAML 1.1, where ``1e9`` is a *string* (a float needs a dot and a
signed exponent: ``1.0e+9``); people write ``1e9`` and mean the number, as YAML 1.2 and JSON do.
It also keeps the last of two equal keys without a word, so a typo'd second ``rate_hz:`` wins
silently. :func:`parse_yaml` reads ``1e9``, ``1e-3`` and ``2.5E6`` as floats and refuses a
duplicate key, naming both lines; anything unreadable is a :class:`ConfigError` naming the file
and, where the parser knows it, the line.
"""

from __future__ import annotations

import re
import stat
from pathlib import Path
from typing import Any

import yaml

from roadest_can.errors import ConfigError

#: bytes; a config larger than this is not a config (and must not be read into memory whole)
MAX_CONFIG_BYTES = 16 * 1024 * 1024

_FLOAT_WITH_EXPONENT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_MERGE_TAG = "tag:yaml.org,2002:merge"


class StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2 exponent floats and no duplicate mapping keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE_TAG:
                continue  # ``<<: *base`` keys may be overridden: that is what merging is for
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.get(key)
            except TypeError:
                continue  # unhashable: the base class reports it with its position
            if first is not None:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {key!r} (first at line {first + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _FLOAT_WITH_EXPONENT, list("-+0123456789")
)
StrictLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, StrictLoader.construct_mapping
)


def parse_yaml(text: str, source: object) -> Any:
    """Parse YAML ``text`` read from ``source``; ConfigError naming the line of a problem."""
    try:
        return yaml.load(text, Loader=StrictLoader)  # a SafeLoader: no arbitrary objects
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        item = f"line {mark.line + 1}" if mark is not None else "YAML"
        problem = " ".join(str(exc.problem or exc.context or "invalid YAML").split())
        raise ConfigError(source, item, f"invalid YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(source, "YAML", f"invalid YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise ConfigError(source, "YAML", "invalid YAML: nested too deeply") from None
    except (ValueError, OverflowError) as exc:  # e.g. a date that does not exist: 2024-02-30
        raise ConfigError(source, "YAML", f"invalid value: {exc}") from None


def read_text_file(path: Path, what: str = "file", limit_bytes: int = MAX_CONFIG_BYTES) -> str:
    """The UTF-8 text of a regular file, or ConfigError (missing, a directory or device, too
    large, not UTF-8). A device such as ``/dev/zero`` would otherwise be read without end."""
    try:
        info = path.stat()
    except OSError as exc:
        raise ConfigError(path, what, exc.strerror or str(exc)) from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(path, what, "is a directory, not a file")
    if not (stat.S_ISREG(info.st_mode) or stat.S_ISFIFO(info.st_mode)):
        raise ConfigError(path, what, "not a regular file")
    try:
        with path.open("rb") as handle:
            data = handle.read(limit_bytes + 1)
    except OSError as exc:
        raise ConfigError(path, what, exc.strerror or str(exc)) from None
    if len(data) > limit_bytes:
        raise ConfigError(path, what, f"larger than {limit_bytes // (1024 * 1024)} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError(path, f"line {line}", "not UTF-8 text") from None


def load_yaml(path: str | Path) -> Any:
    """Parse a YAML file; a missing, unreadable or malformed file is a ConfigError naming it."""
    path = Path(path)
    return parse_yaml(read_text_file(path), path)
