"""Angle helpers shared by the pure modules (standard library only)."""
import math


def wrap_angle(a: float) -> float:
    """Wrap a scalar angle to (-pi, pi]; values already in range come back exactly."""
    a = float(a)
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi
