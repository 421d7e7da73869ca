"""Argument types for the command line: numbers checked for range when argparse reads them.

Each is a function of the option's text that returns the value or raises
``argparse.ArgumentTypeError`` with the reason, so a bad flag is one line naming the option
(``roadest-can ecu: error: argument --rate: must be > 0, got '0'``) and exit status 2, before
anything runs. Every number is finite: ``nan`` and ``inf`` are refused everywhere.
"""

from __future__ import annotations

import argparse
import math

#: s; the longest run a ``--duration`` may ask for (a week: longer is a typo, not a test)
MAX_DURATION_S = 7 * 24 * 3600.0
#: s; timestamps of a written log stay below 2**32 s (year 2106), as the log readers require
MAX_TIMESTAMP_S = float(2**32)
#: frames per second; more foreign load than a CAN bus could carry is a typo
MAX_FRAME_RATE_FPS = 1e5


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """Any finite number."""
    return _number(text)


def positive_float(text: str) -> float:
    """A finite number > 0 (rates, periods)."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def nonneg_float(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def fraction(text: str) -> float:
    """A fraction within 0..1."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be within 0..1, got {text!r}")
    return value


def duration_s(text: str) -> float:
    """A duration in seconds, > 0 and at most :data:`MAX_DURATION_S`."""
    value = _number(text)
    if not 0 < value <= MAX_DURATION_S:
        raise argparse.ArgumentTypeError(
            f"must be > 0 and at most {MAX_DURATION_S:.0f} s, got {text!r}"
        )
    return value


def timestamp_s(text: str) -> float:
    """A log timestamp in seconds: 0 <= t < 2**32."""
    value = _number(text)
    if not 0 <= value < MAX_TIMESTAMP_S:
        raise argparse.ArgumentTypeError(f"must be within 0..2**32 s, got {text!r}")
    return value


def frame_rate(text: str) -> float:
    """Frames per second: >= 0 and at most :data:`MAX_FRAME_RATE_FPS`."""
    value = nonneg_float(text)
    if value > MAX_FRAME_RATE_FPS:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_FRAME_RATE_FPS:.0f}, got {text!r}")
    return value


def seed(text: str) -> int:
    """A random seed: an integer within 0..2**63-1."""
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"must be within 0..2**63-1, got {text!r}")
    return value


#: characters; a channel name longer than this is not an interface name (Linux allows 15)
MAX_CHANNEL_CHARS = 64


def log_channel(text: str) -> str:
    """A channel name for a candump log: printable, no blank, 1..64 characters (a blank would
    split the log's line into other fields, and an empty name leaves none)."""
    if not text:
        raise argparse.ArgumentTypeError("must not be empty")
    if len(text) > MAX_CHANNEL_CHARS:
        raise argparse.ArgumentTypeError(f"longer than {MAX_CHANNEL_CHARS} characters")
    if not text.isprintable() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"must be printable, without blanks, got {text!r}")
    return text


def positive_int(text: str) -> int:
    """An integer >= 1."""
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value
