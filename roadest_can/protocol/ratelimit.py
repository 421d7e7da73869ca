"""Rate-limited logging keyed by reason, timed by the frames' own timestamps (no clock)."""

from __future__ import annotations

import logging


class RateLimitedLog:
    """At most one record per key and ``interval_s``; the next one says how many were suppressed."""

    def __init__(self, logger: logging.Logger, interval_s: float = 1.0) -> None:
        self.logger = logger
        self.interval_s = interval_s
        self._last_t_s: dict[object, float] = {}
        self._suppressed: dict[object, int] = {}

    def warning(self, key: object, t_s: float, msg: str, *args: object) -> bool:
        """Log ``msg % args`` unless ``key`` was logged less than ``interval_s`` before ``t_s``.

        Returns whether it was logged. A non-finite or backwards time logs (never silences forever).
        """
        last = self._last_t_s.get(key)
        if last is not None and 0.0 <= t_s - last < self.interval_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        suppressed = self._suppressed.pop(key, 0)
        self._last_t_s[key] = t_s
        if self.logger.isEnabledFor(logging.WARNING):
            if suppressed:
                msg = f"{msg} ({suppressed} similar suppressed)"
            self.logger.warning(msg, *args)
        return True
