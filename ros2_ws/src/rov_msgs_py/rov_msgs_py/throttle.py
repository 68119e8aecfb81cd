"""Log throttling per key (pure)."""

from typing import Callable, Optional


class Throttle:
    """Log throttling per key: ``ok(key)`` is True at most once per ``period_s`` for each key
    (rclpy's ``throttle_duration_sec`` is per call site, so one line shared by several sensors
    lets the noisiest one hide the others). ``suppressed(key)`` counts the lines skipped since
    the last one let through, for the "(N more)" of the next line. ``clock`` returns seconds
    (default: time.monotonic, wall time like rclpy's throttle)."""

    def __init__(self, period_s: float, clock: Optional[Callable[[], float]] = None):
        import time

        self.period_s = float(period_s)
        self._clock = clock or time.monotonic
        self._last = {}
        self._skipped = {}

    def ok(self, key) -> bool:
        now = self._clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._skipped[key] = self._skipped.get(key, 0) + 1
            return False
        self._last[key] = now
        return True

    def suppressed(self, key) -> int:
        """Lines of `key` skipped since the last one let through (reset by this call)."""
        return self._skipped.pop(key, 0)

    def note(self, key) -> str:
        """'' or ' (N similar lines suppressed)' for the line `ok(key)` just let through."""
        n = self.suppressed(key)
        return f' ({n} similar lines suppressed)' if n else ''
