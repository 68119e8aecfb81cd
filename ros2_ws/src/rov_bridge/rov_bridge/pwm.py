"""Blue Robotics Basic ESC PWM: pwm_us = 1500 + 400 u, clipped to [1100, 1900]; NaN -> 1500 (stop)."""
import numpy as np

PWM_STOP_US = 1500
PWM_MIN_US = 1100
PWM_MAX_US = 1900
PWM_GAIN_US = 400

__all__ = ['PWM_STOP_US', 'PWM_MIN_US', 'PWM_MAX_US', 'PWM_GAIN_US', 'to_pwm_us', 'from_pwm_us']


def to_pwm_us(u):
    """Normalised command(s) u in [-1, 1] -> integer microseconds. Scalars give an int, arrays an
    int array. Non-finite inputs (NaN) map to stop (1500); +-inf saturate."""
    a = np.asarray(u, dtype=float)
    us = PWM_STOP_US + PWM_GAIN_US * np.where(np.isnan(a), 0.0, a)
    us = np.clip(us, PWM_MIN_US, PWM_MAX_US)
    us = np.rint(us).astype(int)
    return int(us) if us.ndim == 0 else us


def from_pwm_us(us):
    """Microseconds -> normalised command (clipped to [-1, 1])."""
    a = np.asarray(us, dtype=float)
    u = np.clip((a - PWM_STOP_US) / PWM_GAIN_US, -1.0, 1.0)
    return float(u) if u.ndim == 0 else u
