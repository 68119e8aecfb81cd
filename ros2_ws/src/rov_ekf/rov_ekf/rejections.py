"""What the EKF says about rejected sensor samples. Pure.

A single gate rejection is normal operation: the `field` profile injects USBL outliers on
purpose, and a noise tail passes a 99.9 % gate once in a thousand samples. It is counted (the
node's /diagnostics) and logged at INFO. A sensor whose samples keep being rejected is a
different matter (a lock-out, a sensor the filter no longer believes): it is warned about once
when the rejections have lasted ``persist_s`` over at least ``min_samples`` samples in a row, as
robot_localization warns about a sensor it has not fused for a while, and once more (INFO) when
a sample of it is accepted again.
"""

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

#: defaults: rejected for 2 s of measurement time, at least 3 samples in a row (the DVL's 5 Hz:
#: 10 samples; the USBL's 1 Hz: 3 fixes over 2 s)
PERSIST_S_DEFAULT = 2.0
MIN_SAMPLES_DEFAULT = 3

INFO = 'info'
WARN = 'warn'


@dataclass
class _Run:
    first_t: float = 0.0
    last_t: float = 0.0
    count: int = 0
    warned: bool = False


class RejectionMonitor:
    """Per sensor, the run of consecutive rejected samples: ``on_sample`` returns the log line
    (level, text) a sample calls for, or None; ``persistent()`` names the sensors whose
    rejection has been warned about and lasts."""

    def __init__(
        self, persist_s: float = PERSIST_S_DEFAULT, min_samples: int = MIN_SAMPLES_DEFAULT
    ):
        self.persist_s = float(persist_s)
        self.min_samples = int(min_samples)
        self._runs: Dict[str, _Run] = {}
        self._longest: Dict[str, Tuple[int, float]] = {}  # sensor -> (count, seconds), ever

    def on_sample(
        self, sensor: str, t: float, accepted: bool, reason: str = ''
    ) -> Optional[Tuple[str, str]]:
        """One processed sample of ``sensor`` stamped ``t`` (s): accepted, or rejected with
        ``reason``."""
        run = self._runs.get(sensor)
        if run is None:
            run = self._runs[sensor] = _Run()
        if accepted:
            if run.count == 0:  # the usual case, every sample: nothing to do
                return None
            line = None
            if run.warned:
                line = (
                    INFO,
                    f'{sensor} accepted again at {t:.3f} after {run.count} rejected in a row over '
                    f'{run.last_t - run.first_t:.1f} s',
                )
            self._runs[sensor] = _Run()
            return line
        if run.count == 0:
            run.first_t = t
        run.count += 1
        run.last_t = max(run.last_t, t)
        lasted = run.last_t - run.first_t
        if run.count > self._longest.get(sensor, (0, 0.0))[0]:
            self._longest[sensor] = (run.count, lasted)
        if not run.warned and run.count >= self.min_samples and lasted >= self.persist_s:
            run.warned = True
            return (
                WARN,
                f'{sensor} rejected for {lasted:.1f} s ({run.count} in a row, since '
                f'{run.first_t:.3f}): {reason}',
            )
        return INFO, f'{sensor} at {t:.3f} rejected: {reason}'

    def run_length(self, sensor: str) -> int:
        """Consecutive rejected samples of ``sensor`` now."""
        run = self._runs.get(sensor)
        return run.count if run else 0

    def longest(self, sensor: str) -> Tuple[int, float]:
        """The longest run of rejected samples of ``sensor`` so far: (count, seconds from its
        first to its last)."""
        return self._longest.get(sensor, (0, 0.0))

    def persistent(self) -> Tuple[str, ...]:
        """The sensors rejected persistently now (warned about, not accepted since)."""
        return tuple(sorted(s for s, r in self._runs.items() if r.warned))

    def reset(self):
        """The runs end (a filter reset); the longest stays (a statistic of the whole run)."""
        self._runs.clear()
