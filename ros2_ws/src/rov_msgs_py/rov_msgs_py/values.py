"""What the messages do to values, without message objects (pure): stamps in integer
nanoseconds to float seconds, the heading through its quaternion, pressure and depth. convert.py
builds the messages with these and re-exports them; the headless twin applies them directly."""

import math

from rov_msgs_py import contract as c
from rov_msgs_py.setpoint import MessageError

NS = 1_000_000_000

#: a quaternion must be finite with | |q| - 1 | <= this (then it is normalized)
QUATERNION_NORM_TOL = 0.05


def ns_to_time(ns: int) -> float:
    """The float seconds of a stamp of integer nanoseconds ns, as a message's reader computes
    them (sec + nanosec * 1e-9)."""
    sec, nsec = divmod(int(ns), NS)
    return sec + nsec * 1e-9


def yaw_to_quaternion(psi: float):
    """(x, y, z, w) of a rotation by psi about the down axis (NED heading, roll = pitch = 0)."""
    return (0.0, 0.0, math.sin(psi / 2.0), math.cos(psi / 2.0))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """ZYX yaw of a unit quaternion; raises MessageError for a non-finite or zero quaternion."""
    isf = math.isfinite
    if not (isf(x) and isf(y) and isf(z) and isf(w)):
        raise MessageError('quaternion has non-finite components')
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-6:
        raise MessageError('quaternion has zero norm')
    if abs(n - 1.0) > QUATERNION_NORM_TOL:
        raise MessageError(f'quaternion is not normalized (norm {n:.3f})')
    x, y, z, w = x / n, y / n, z / n, w / n
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def depth_to_pressure(
    depth: float, rho: float = c.SEAWATER_DENSITY, p_atm: float = c.ATMOSPHERIC_PRESSURE_PA
) -> float:
    return p_atm + rho * c.GRAVITY * depth


def pressure_to_depth(
    p: float, rho: float = c.SEAWATER_DENSITY, p_atm: float = c.ATMOSPHERIC_PRESSURE_PA
) -> float:
    return (p - p_atm) / (rho * c.GRAVITY)
