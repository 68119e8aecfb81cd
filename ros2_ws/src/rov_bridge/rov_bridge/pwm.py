"""Blue Robotics Basic ESC PWM: pwm_us = 1500 + 400 u, clipped to [1100, 1900].

Non-finite or non-numeric input (NaN, +-inf, text, None) raises :class:`~rov_bridge.ParseError`
in both directions: a NaN command is a fault upstream, and mapping it silently to stop (1500)
hid it. The thruster encoder (output.py) zeroes non-finite commands itself before encoding.
"""

import numpy as np

from rov_bridge import ParseError

PWM_STOP_US = 1500
PWM_MIN_US = 1100
PWM_MAX_US = 1900
PWM_GAIN_US = 400

__all__ = [
    'ParseError',
    'PWM_STOP_US',
    'PWM_MIN_US',
    'PWM_MAX_US',
    'PWM_GAIN_US',
    'to_pwm_us',
    'from_pwm_us',
]


def _finite_array(x, what: str) -> np.ndarray:
    if isinstance(x, (str, bytes, bytearray)) or x is None:
        raise ParseError('%s must be numeric, got %r' % (what, x))
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise ParseError('%s must be numeric: %s' % (what, e)) from None
    if not np.all(np.isfinite(a)):
        raise ParseError('%s must be finite, got %r' % (what, x))
    return a


def to_pwm_us(u):
    """Normalised command(s) u in [-1, 1] -> integer microseconds (clipped to [1100, 1900]).
    Scalars give an int, arrays an int array. Non-finite input raises ParseError."""
    a = _finite_array(u, 'thruster command')
    us = PWM_STOP_US + PWM_GAIN_US * np.clip(a, -1.0, 1.0)  # = clip to [1100, 1900] us
    us = np.rint(us).astype(int)
    return int(us) if us.ndim == 0 else us


def from_pwm_us(us):
    """Microseconds -> normalised command (clipped to [-1, 1]). Non-finite input raises
    ParseError."""
    a = _finite_array(us, 'pulse width')
    u = np.clip((a - PWM_STOP_US) / PWM_GAIN_US, -1.0, 1.0)
    return float(u) if u.ndim == 0 else u
