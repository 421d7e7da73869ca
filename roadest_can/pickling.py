"""Pickling of frozen dataclasses that mypyc compiles.

A compiled class has no ``__dict__``: pickle restores it attribute by attribute through
``__setattr__``, which a frozen dataclass refuses. The classes that cross process boundaries
(the K_I tuner and the paper's worker pools) rebuild themselves through their
constructor instead: ``def __reduce__(self): return reduce_dataclass(self)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any


def reduce_dataclass(obj: Any) -> tuple[Callable[..., Any], tuple[Any, ...]]:
    """``(class, field values)``: the pickle recipe of a dataclass whose fields are all init
    arguments, in their declaration order."""
    return type(obj), tuple(getattr(obj, f.name) for f in dataclasses.fields(obj))
