"""Log throttling per cause: each kind of bad input is reported, none floods the log.

rclpy's ``throttle_duration_sec`` throttles per logging statement, so one
statement that reports several kinds of bad input shows only the first kind
for the whole period.  :class:`CauseThrottle` keys the period on a cause
instead (e.g. ``("cloud", "PointCloudFormatError", "data")``) and counts the
lines it held back, so the next line of that cause can say how many.
"""
from __future__ import annotations

import time
from typing import Callable, Hashable, Optional


class CauseThrottle:
    """Admits one line per cause every ``period_s`` seconds.

    ``clock`` returns seconds (monotonic); tests pass their own.
    """

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        if not period_s >= 0:
            raise ValueError(f"period_s must be >= 0, got {period_s}")
        self._period_s = period_s
        self._clock = clock
        self._last: dict[Hashable, float] = {}  # cause -> time of its last admitted line
        self._held: dict[Hashable, int] = {}  # cause -> lines held back since then

    def admit(self, cause: Hashable) -> Optional[int]:
        """None: hold this line back; else the number of lines of ``cause`` held back before it."""
        now = self._clock()
        last = self._last.get(cause)
        if last is not None and now - last < self._period_s:
            self._held[cause] = self._held.get(cause, 0) + 1
            return None
        self._last[cause] = now
        return self._held.pop(cause, 0)

    def log(self, logger, level: str, cause: Hashable, text: str) -> None:
        """Log ``text`` on ``logger`` (an rclpy logger) at ``level`` ("error", "warning" or "info")
        unless a line of the same ``cause`` went out less than ``period_s`` ago; an admitted line
        says how many of its cause were held back."""
        held = self.admit(cause)
        if held is None:
            return
        line = text + (f" ({held} more since the last such report)" if held else "")
        if level == "error":  # rclpy wants one severity per call site: one call per level
            logger.error(line)
        elif level == "warning":
            logger.warning(line)
        else:
            logger.info(line)
