"""Arming and watchdog of the thruster output, and the reconnect backoff (pure: time passed in).

:class:`ThrusterGuard` decides, at any time ``t`` (seconds of a steady clock), what the bridge
writes to the thrusters:

* **Arming only through the explicit enable.** The guard follows the allocator's latched
  ``thrusters/enabled`` (std_msgs/Bool, the contract's gate, switched by the ``thrusters/enable``
  service). Unknown or false: disarmed, zero. With ``arm_requires_edge`` (default) a *true* that
  the bridge did not see switch on (the latched value at start-up) does not arm: the operator
  switches the gate off and on again, so a misconfigured allocator that starts enabled cannot
  spin the propellers at power-up.
* **Fresh commands only.** After arming, and after a link comes back, the output stays zero until
  a command *received after* that moment.
* **Watchdog.** A command older than ``timeout_s`` (receipt time) gives zero. The node checks at
  ``poll_rate_hz``, so zero reaches the link at most ``timeout_s + 1/poll_rate_hz`` after the
  last command (0.41 s with the defaults; the requirement is 0.5 s).
* **Link loss.** While the link is down nothing can be written; the link writes zeros first
  thing when it reopens (transport ``greeting``) and the guard keeps zero until a fresh command.
  With ``disarm_on_link_loss`` the guard also disarms (re-arm through the gate).
* **Shutdown** is the node's business: it writes :meth:`zeros` synchronously on its way out.
"""

import math
import random
from typing import Optional, Sequence, Tuple

import numpy as np

__all__ = ['ThrusterGuard', 'Backoff', 'DISARMED', 'WAITING', 'ARMED', 'WATCHDOG', 'LINK_DOWN']

DISARMED = 'disarmed'
WAITING = 'armed, waiting for a fresh command'
ARMED = 'armed'
WATCHDOG = 'watchdog: commands stopped'
LINK_DOWN = 'link down'


class ThrusterGuard:
    def __init__(
        self,
        n: int = 6,
        timeout_s: float = 0.4,
        arm_requires_edge: bool = True,
        disarm_on_link_loss: bool = False,
    ):
        if not (timeout_s > 0 and math.isfinite(timeout_s)):
            raise ValueError('watchdog timeout must be positive')
        self.n = int(n)
        self.timeout_s = float(timeout_s)
        self.arm_requires_edge = bool(arm_requires_edge)
        self.disarm_on_link_loss = bool(disarm_on_link_loss)
        self.gate: Optional[bool] = None  # last thrusters/enabled seen (None = unknown)
        self.armed = False
        self._seen_off = False  # a false (or nothing) seen: the next true arms
        self._fresh_after = math.inf  # commands received after this are usable
        self.link_up = True
        self.last_cmd_t: Optional[float] = None
        self.last_u = np.zeros(self.n)
        self.last_stamp: Optional[float] = None
        self.watchdog_trips = 0
        self.arm_refused_reason = ''
        self._tripped = False

    # ---------------------------------------------------------------- inputs
    def on_gate(self, enabled: bool, t: float) -> str:
        """A thrusters/enabled message. Returns a log line for a state change ('' = none)."""
        enabled = bool(enabled)
        first = self.gate is None
        self.gate = enabled
        if not enabled:
            self._seen_off = True
            if self.armed:
                self.armed = False
                return 'thrusters DISARMED (thrusters/enabled false): zero thrust'
            return ''
        if self.armed:
            return ''
        if self.arm_requires_edge and not self._seen_off:
            self.arm_refused_reason = (
                'thrusters/enabled was already true when the bridge '
                'started: switch thrusters/enable off and on to arm'
            )
            return self.arm_refused_reason if first else ''
        self.armed = True
        self.arm_refused_reason = ''
        self._fresh_after = t
        self._tripped = False
        return 'thrusters ARMED (thrusters/enabled true): commands pass after the next one'

    def on_command(self, u: Sequence[float], t: float, stamp: Optional[float] = None) -> None:
        """A valid thruster command (6 values in [-1, 1]) received at ``t``."""
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (self.n,) or not np.all(np.isfinite(u)):
            raise ValueError('thruster command must be %d finite values' % self.n)
        self.last_u = np.clip(u, -1.0, 1.0)
        self.last_cmd_t = float(t)
        self.last_stamp = stamp
        self._tripped = False

    def on_link(self, up: bool, t: float) -> str:
        up = bool(up)
        if up == self.link_up:
            return ''
        self.link_up = up
        if up:
            self._fresh_after = t
            return 'thruster link up: zero written first; commands pass after the next one'
        if self.disarm_on_link_loss and self.armed:
            self.armed = False
            self._seen_off = False  # needs gate off -> on again
            return 'thruster link DOWN: disarmed (disarm_on_link_loss), re-arm through the gate'
        return 'thruster link DOWN'

    # ---------------------------------------------------------------- output
    def zeros(self) -> np.ndarray:
        return np.zeros(self.n)

    def output(self, t: float) -> Tuple[np.ndarray, str]:
        """(u to write now, state)."""
        if not self.link_up:
            return self.zeros(), LINK_DOWN
        if not self.armed:
            return self.zeros(), DISARMED
        if self.last_cmd_t is None or self.last_cmd_t < self._fresh_after:
            return self.zeros(), WAITING
        if t - self.last_cmd_t > self.timeout_s:
            if not self._tripped:
                self._tripped = True
                self.watchdog_trips += 1
            return self.zeros(), WATCHDOG
        return self.last_u.copy(), ARMED


class Backoff:
    """Reconnect delays: ``initial`` doubling (``factor``) up to ``maximum``, with +-``jitter``
    (fraction) so that several links do not retry in step; :meth:`reset` after a success."""

    def __init__(
        self,
        initial: float = 0.1,
        maximum: float = 2.0,
        factor: float = 2.0,
        jitter: float = 0.1,
        seed: Optional[int] = None,
    ):
        if not (0 < initial <= maximum) or factor < 1.0 or not 0.0 <= jitter < 1.0:
            raise ValueError('backoff: 0 < initial <= maximum, factor >= 1, 0 <= jitter < 1')
        self.initial, self.maximum, self.factor, self.jitter = (
            float(initial),
            float(maximum),
            float(factor),
            float(jitter),
        )
        self._rng = random.Random(seed)
        self._next = self.initial
        self.attempts = 0

    def next_delay(self) -> float:
        d = self._next
        self._next = min(self.maximum, self._next * self.factor)
        self.attempts += 1
        if self.jitter:
            d *= 1.0 + self.jitter * (2.0 * self._rng.random() - 1.0)
        return min(d, self.maximum)

    def reset(self) -> None:
        self._next = self.initial
        self.attempts = 0
