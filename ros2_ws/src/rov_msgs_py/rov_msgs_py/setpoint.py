"""The setpoint bounds and the one setpoint check of every setpoint path (the ``dp/setpoint``
topic, the controller's ``setpoint`` parameter, ``rovctl setpoint``). Pure; convert re-exports
it for the message paths."""

import math

import numpy as np

from rov_msgs_py.kinematics import wrap_angle_array

#: A heading beyond one turn either way is a typing error or garbage (1e30 deg would wrap to
#: some heading); the yaw is wrapped to (-180, 180] after the check.
SETPOINT_YAW_LIMIT_DEG = 360.0
#: |N|, |E|, |D| of any setpoint (m), whatever the workspace: the hard limit of the controller's
#: ``workspace_min`` / ``workspace_max`` box as well (10 km: beyond any DP site and full ocean
#: depth; the workspace box is the operational limit inside it)
SETPOINT_POSITION_LIMIT_M = 1.0e4


class MessageError(ValueError):
    """A message that cannot be used: the text says why."""


def validate_setpoint(eta_r, workspace_min=None, workspace_max=None) -> np.ndarray:
    """The one setpoint check, used by every setpoint path: eta_r = [N, E, D, psi (rad)] must be
    4 finite values, |psi| <= SETPOINT_YAW_LIMIT_DEG, |N|, |E|, |D| <= SETPOINT_POSITION_LIMIT_M
    and, when given, [N, E, D] inside the box workspace_min .. workspace_max. -> eta_r with the
    yaw wrapped to (-pi, pi]; raises MessageError with the reason."""
    try:
        a = np.asarray(eta_r, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise MessageError(f'setpoint is not numeric: {eta_r!r}') from None
    if a.shape != (4,):
        raise MessageError(f'setpoint needs 4 values [N, E, D, yaw], got {a.size}')
    if not np.all(np.isfinite(a)):
        raise MessageError(f'setpoint has non-finite values: {_fmt_setpoint(a)}')
    yaw_deg = math.degrees(float(a[3]))
    if abs(yaw_deg) > SETPOINT_YAW_LIMIT_DEG + 1e-9:
        raise MessageError(
            f'setpoint yaw {yaw_deg:.6g} deg is beyond +-{SETPOINT_YAW_LIMIT_DEG:g} deg'
        )
    lim = SETPOINT_POSITION_LIMIT_M
    if np.any(np.abs(a[:3]) > lim):
        raise MessageError(
            f'setpoint {_fmt_setpoint(a)} is beyond the hard limit |N|, |E|, |D| <= {lim:g} m'
        )
    if workspace_min is not None or workspace_max is not None:
        lo = np.asarray(workspace_min if workspace_min is not None else [-lim] * 3, dtype=float)
        hi = np.asarray(workspace_max if workspace_max is not None else [lim] * 3, dtype=float)
        if np.any(a[:3] < lo) or np.any(a[:3] > hi):
            raise MessageError(
                f'setpoint {_fmt_setpoint(a)} is outside the workspace '
                f'{lo.tolist()} .. {hi.tolist()}'
            )
    out = a.copy()
    out[3] = wrap_angle_array(out[3])
    return out


def _fmt_setpoint(a) -> str:
    yaw = math.degrees(a[3]) if math.isfinite(a[3]) else a[3]
    return f'[{a[0]:.6g}, {a[1]:.6g}, {a[2]:.6g}, {yaw:.6g} deg]'


def setpoint_from_param(values, workspace_min=None, workspace_max=None) -> np.ndarray:
    """The controller's `setpoint` parameter (and rovctl's) [N, E, D, yaw_deg] -> eta_r (rad),
    checked by :func:`validate_setpoint` (the workspace when given)."""
    try:
        v = [float(x) for x in values]
    except (TypeError, ValueError):
        raise MessageError(f'setpoint must be numbers [N, E, D, yaw_deg], got {values!r}') from None
    if len(v) != 4:
        raise MessageError(f'setpoint needs 4 values [N, E, D, yaw_deg], got {len(v)}')
    if not all(math.isfinite(x) for x in v):
        raise MessageError(f'setpoint has non-finite values: {v}')
    if abs(v[3]) > SETPOINT_YAW_LIMIT_DEG:  # before the conversion: no rounding at the limit
        raise MessageError(
            f'setpoint yaw {v[3]:.6g} deg is beyond +-{SETPOINT_YAW_LIMIT_DEG:g} deg'
        )
    return validate_setpoint([v[0], v[1], v[2], math.radians(v[3])], workspace_min, workspace_max)


def setpoint_to_param(eta4) -> list:
    return [float(eta4[0]), float(eta4[1]), float(eta4[2]), math.degrees(float(eta4[3]))]
