"""What the estimators share: input validation, reset values and snapshot fields.

The interface itself, :class:`Estimator` (timestamps handed in by the caller, never the clock; a
bad number raises :class:`InvalidInputError` and changes nothing), is in
:mod:`roadest_can.estimators.interface` and re-exported here: mypyc compiles this module, and a
runtime-checkable protocol must stay a Python class.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.interface import Estimator, ResetSettings

__all__ = [
    "Estimator",
    "all_finite",
    "check_kind",
    "finite",
    "is_finite",
    "reset_values",
    "snapshot_field",
    "step_inputs",
    "step_to",
]


def finite(name: str, value: float) -> float:
    """``value`` as a float, or :class:`InvalidInputError` naming ``name``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InvalidInputError(f"{name} must be finite, got {number!r}")
    return number


def reset_values(
    estimator: ResetSettings,
    t_s: float,
    omega_rad_s: float,
    theta: float | None,
    v_m_s: float | None,
) -> tuple[float, float, float, float]:
    """Validated ``(t, v, omega, theta)`` of ``estimator.reset(t_s, omega_rad_s, theta,
    v_m_s)``: ``v = r*omega`` unless given, theta (``theta0`` unless given) clamped to
    ``theta_bounds``; InvalidInputError for a bad number. Every one-wheel estimator's reset
    starts here."""
    t = finite("reset: t_s", t_s)
    w = finite("reset: omega_rad_s", omega_rad_s)
    th = estimator.theta0 if theta is None else finite("reset: theta", theta)
    v = estimator.params.r * w if v_m_s is None else finite("reset: v_m_s", v_m_s)
    lo, hi = estimator.theta_bounds
    return t, v, w, min(max(th, lo), hi)


def step_to(name: str, t_s: float, now_s: float) -> tuple[float, float]:
    """Validated ``(t_s, dt_s)`` for a step from ``now_s`` to ``t_s`` (``dt_s >= 0``)."""
    t = finite(f"{name}: t_s", t_s)
    dt = t - now_s
    if dt < 0.0:
        raise InvalidInputError(
            f"{name}: t_s={t!r} is before the estimate's time {now_s!r} (dt < 0)"
        )
    return t, dt


def step_inputs(
    name: str, t_s: float, now_s: float, value_name: str, value: float
) -> tuple[float, float, float]:
    """:func:`step_to` and :func:`finite` of one ``predict``/``update``: ``(t_s, dt_s, value)``.

    The hot path: two ``float()`` and one finiteness test of their sum. Anything unusual (not a
    number, not finite, time going backwards, or a sum that overflows) goes through
    :func:`step_to` and :func:`finite`, which raise exactly the errors they always did.
    """
    try:
        t = float(t_s)
        x = float(value)
    except (TypeError, ValueError):
        t = x = math.nan
    dt = t - now_s
    if dt >= 0.0 and is_finite(t + x):
        return t, dt, x
    t, dt = step_to(name, t_s, now_s)
    return t, dt, finite(f"{name}: {value_name}", value)


def is_finite(value: float) -> bool:
    """``math.isfinite(value)`` as arithmetic: ``x - x`` is 0 for a finite float and NaN for an
    inf or a NaN. Compiled, it is two C operations instead of a call into the math module."""
    return value - value == 0.0


def all_finite(values: tuple[float, ...]) -> bool:
    """Every value finite. One sum decides (an inf or NaN makes it inf or NaN); the values are
    looked at one by one only when the sum is not finite, since finite values can overflow it."""
    total = 0.0
    for value in values:
        total += value
    return is_finite(total) or all(math.isfinite(q) for q in values)


def snapshot_field(snapshot: dict[str, Any], key: str, shape: tuple[int, ...]) -> np.ndarray:
    """A finite float array from a snapshot, or :class:`InvalidInputError`."""
    if not isinstance(snapshot, dict) or key not in snapshot:
        raise InvalidInputError(f"snapshot: missing {key!r}")
    try:
        array = np.asarray(snapshot[key], dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"snapshot: {key!r} is not numeric") from None
    if array.shape != shape:
        raise InvalidInputError(f"snapshot: {key!r} has shape {array.shape}, expected {shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidInputError(f"snapshot: {key!r} is not finite")
    return array


def check_kind(snapshot: dict[str, Any], kind: str) -> None:
    if not isinstance(snapshot, dict) or snapshot.get("kind") != kind:
        got = snapshot.get("kind") if isinstance(snapshot, dict) else snapshot
        raise InvalidInputError(f"snapshot: kind {got!r} does not match estimator {kind!r}")
