"""Speed profiles of the guidance references (pure).

``RestToRest``: a distance covered from rest to rest within a speed and an acceleration limit.
The speed ramps up and down along half a cosine, so the acceleration is continuous (zero at both
ends of a ramp, its peak exactly the limit) and the speed never steps; between the ramps it
cruises at the limit. A distance too short to reach the limit peaks below it.

``CosineBrake``: a velocity brought to rest along the same half cosine within an acceleration
limit; the stop point is v0 T / 2 ahead.
"""

import math

EPS = 1e-12


class RestToRest:
    """Distance ``length`` (>= 0) from rest to rest, speed <= ``v_max``, |accel| <= ``a_max``."""

    def __init__(self, length: float, v_max: float, a_max: float):
        length, v_max, a_max = float(length), float(v_max), float(a_max)
        if not (length >= 0.0 and v_max > 0.0 and a_max > 0.0):
            raise ValueError('profile needs length >= 0 and positive speed and acceleration limits')
        if not all(map(math.isfinite, (length, v_max, a_max))):
            raise ValueError('profile length and limits must be finite')
        self.length = length
        # a ramp to speed v lasts pi v / (2 a) and covers pi v^2 / (4 a)
        v = v_max
        if 2.0 * math.pi * v * v / (4.0 * a_max) > length:
            v = math.sqrt(2.0 * a_max * length / math.pi)
        self.v_peak = v
        self.t_ramp = math.pi * v / (2.0 * a_max) if v > EPS else 0.0
        self.d_ramp = 0.5 * v * self.t_ramp
        self.t_cruise = (length - 2.0 * self.d_ramp) / v if v > EPS else 0.0
        self.t_cruise = max(self.t_cruise, 0.0)
        self.duration = 2.0 * self.t_ramp + self.t_cruise

    def at(self, t: float):
        """(distance, speed, acceleration) at time t (s) from the start."""
        v, T = self.v_peak, self.t_ramp
        if t <= 0.0 or self.duration <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= self.duration:
            return self.length, 0.0, 0.0
        a_pk = v * math.pi / (2.0 * T)
        if t < T:
            x = math.pi * t / T
            return (
                0.5 * v * (t - T / math.pi * math.sin(x)),
                0.5 * v * (1.0 - math.cos(x)),
                (a_pk * math.sin(x)),
            )
        if t < T + self.t_cruise:
            return self.d_ramp + v * (t - T), v, 0.0
        tau = t - T - self.t_cruise
        x = math.pi * tau / T
        s = self.d_ramp + v * self.t_cruise + 0.5 * v * (tau + T / math.pi * math.sin(x))
        return s, 0.5 * v * (1.0 + math.cos(x)), -a_pk * math.sin(x)


#: a brake lasts at least this (s): a slow reference is not stopped at the full acceleration
#: limit within a few frames (a thrust spike of M a_max at a mode switch)
MIN_BRAKE_S = 1.5


class CosineBrake:
    """A speed v0 (any sign) to rest within |accel| <= a_max, in at least ``min_duration`` s
    when it moves: (distance, speed, accel) at t."""

    def __init__(self, v0: float, a_max: float, min_duration: float = 0.0):
        self.v0 = float(v0)
        if not a_max > 0.0:
            raise ValueError('braking needs a positive acceleration limit')
        self.duration = math.pi * abs(self.v0) / (2.0 * float(a_max))
        if self.v0 != 0.0:
            self.duration = max(self.duration, float(min_duration))
        self.stop = 0.5 * self.v0 * self.duration

    def at(self, t: float):
        T, v0 = self.duration, self.v0
        if T <= 0.0 or t >= T:
            return self.stop, 0.0, 0.0
        if t <= 0.0:
            return 0.0, v0, 0.0
        x = math.pi * t / T
        return (
            0.5 * v0 * (t + T / math.pi * math.sin(x)),
            0.5 * v0 * (1.0 + math.cos(x)),
            -0.5 * v0 * math.pi / T * math.sin(x),
        )
