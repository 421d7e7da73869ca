"""The one exception tree of roadest-can.

Every error the package raises on purpose derives from :class:`RoadestError`, so the
command line can turn it into a one-line message and exit status 2.
"""

from __future__ import annotations


def one_line(text: str) -> str:
    """``text`` with its control characters escaped (a newline as ``\\n``): an error message
    is one line, whatever a damaged file put into the key or the value it quotes."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class RoadestError(Exception):
    """Base of every roadest-can error."""


class ConfigError(RoadestError):
    """A configuration file (YAML, DBC, signal map) is missing, malformed or invalid.

    The message names the file, the item and the problem.
    """

    def __init__(self, source: object, item: str, problem: str) -> None:
        self.source = str(source)
        self.item = item
        self.problem = problem
        super().__init__(one_line(f"{self.source}: {item}: {problem}"))


class InvalidInputError(RoadestError, ValueError):
    """A number handed to the estimator or plant is not acceptable (NaN, inf, dt < 0, ...)."""


class FrameError(RoadestError):
    """A CAN frame was rejected by the codec or the gate (carries the reason)."""

    def __init__(self, reason: str, detail: str = "") -> None:
        self.reason = reason
        super().__init__(f"{reason}: {detail}" if detail else reason)


class BusError(RoadestError):
    """The CAN bus could not be opened or went away."""


class InputFileError(RoadestError):
    """An input file (a CAN log) cannot be read: missing, not a log, or malformed at a line.

    The message names the file, the line (or frame) when known, and the problem.
    """

    def __init__(self, path: object, problem: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(one_line(f"{where}: {problem}"))


class UsageError(RoadestError):
    """A command line that cannot be run as given (an output path that would overwrite the
    input, two outputs on one file, an option out of range); names the option and the reason."""

    def __init__(self, option: str, problem: str) -> None:
        self.option = option
        self.problem = problem
        super().__init__(one_line(f"{option}: {problem}"))
