"""The wire form (rov_msgs_py.cdr) of the sensor messages, dp/state, dp/estimates and /clock:
what the simulator, the EKF, the controller and the operator publish and take per frame without
rclpy's message objects (building a sensor_msgs/Imu through rclpy took 123 us; its wire form
one struct.pack). Every ``*_to_cdr`` gives the bytes of the matching ``convert.*_to_msg`` (stamped
exactly ``stamp_ns``); every ``*_from_cdr`` returns what the matching ``convert.*_from_msg``
returns and refuses what it refuses, with the same reason (``tests/unit/test_wire.py`` checks
both against rclpy's own serialization). Pure: no rclpy.
"""

import math

import numpy as np

from rov_msgs_py import cdr
from rov_msgs_py import contract as c
from rov_msgs_py.setpoint import MessageError
from rov_msgs_py.values import (
    depth_to_pressure,
    pressure_to_depth,
    quaternion_to_yaw,
    yaw_to_quaternion,
)

#: variance used for a quantity a message carries but the sensor does not measure
UNMEASURED_VARIANCE = 1.0e6
_U = UNMEASURED_VARIANCE
_NS = 1_000_000_000


def _decoded(buf, n):
    try:
        return cdr.decode_stamped_doubles(buf, n)
    except cdr.CdrError as e:
        raise MessageError(str(e)) from None


def _finite(name: str, values) -> np.ndarray:
    a = np.array(values, dtype=float)
    if not np.isfinite(a).all():
        raise MessageError(f'{name} has non-finite values: {np.array2string(a, precision=3)}')
    return a


def _check_frame(name: str, frame_id: str, expected: str):
    if frame_id and frame_id != expected:
        raise MessageError(f'{name} frame_id is "{frame_id}", expected "{expected}"')


def _time(sec, nsec) -> float:
    return sec + nsec * 1e-9


# ------------------------------------------------------------------------------------------
# sensors (the sim and the bridge publish them, the EKF takes them)
# ------------------------------------------------------------------------------------------
def dvl_to_cdr(stamp_ns: int, v3, sigma: float, cov3=None) -> bytes:
    """convert.dvl_to_msg in its wire form."""
    if cov3 is None:
        s2 = max(float(sigma) ** 2, 1e-12)
        cov = [0.0] * 36
        cov[0] = cov[7] = cov[14] = s2
        cov[21] = cov[28] = cov[35] = _U
    else:
        m = np.zeros((6, 6))
        m[:3, :3] = np.asarray(cov3, dtype=float).reshape(3, 3)
        m[3:, 3:] = np.eye(3) * _U
        cov = m.flatten().tolist()
    sec, nsec = divmod(int(stamp_ns), _NS)
    vals = (float(v3[0]), float(v3[1]), float(v3[2]), 0.0, 0.0, 0.0, *cov)
    return cdr.encode_stamped_doubles(sec, nsec, c.BODY_FRAME, vals)


def dvl_from_cdr(buf):
    """convert.dvl_from_msg of the wire form -> (t, v[3], R[3x3])."""
    sec, nsec, frame, d = _decoded(buf, cdr.N_TWIST_COV)
    _check_frame('DVL', frame, c.BODY_FRAME)
    v = _finite('DVL velocity', d[0:3])
    R = _finite('DVL covariance', (d[6:9], d[12:15], d[18:21]))
    return _time(sec, nsec), v, R


def usbl_to_cdr(stamp_ns: int, pos3, sigma_h: float, sigma_v: float) -> bytes:
    """convert.usbl_to_msg in its wire form."""
    sh, sv = max(float(sigma_h) ** 2, 1e-12), max(float(sigma_v) ** 2, 1e-12)
    cov = [0.0] * 36
    cov[0] = cov[7] = sh
    cov[14] = sv
    cov[21] = cov[28] = cov[35] = _U
    sec, nsec = divmod(int(stamp_ns), _NS)
    vals = (float(pos3[0]), float(pos3[1]), float(pos3[2]), 0.0, 0.0, 0.0, 1.0, *cov)
    return cdr.encode_stamped_doubles(sec, nsec, c.WORLD_FRAME, vals)


def usbl_from_cdr(buf):
    """convert.usbl_from_msg of the wire form -> (t, pos[3], R[3x3])."""
    sec, nsec, frame, d = _decoded(buf, cdr.N_POSE_COV)
    _check_frame('USBL', frame, c.WORLD_FRAME)
    pos = _finite('USBL position', d[0:3])
    R = _finite('USBL covariance', (d[7:10], d[13:16], d[19:22]))
    return _time(sec, nsec), pos, R


def pressure_to_cdr(
    stamp_ns: int,
    depth: float,
    sigma_depth: float,
    rho: float = c.SEAWATER_DENSITY,
    p_atm: float = c.ATMOSPHERIC_PRESSURE_PA,
) -> bytes:
    """convert.pressure_to_msg in its wire form."""
    return fluid_pressure_to_cdr(
        stamp_ns, depth_to_pressure(depth, rho, p_atm), (sigma_depth * rho * c.GRAVITY) ** 2
    )


def fluid_pressure_to_cdr(stamp_ns: int, pressure_pa: float, variance_pa2: float) -> bytes:
    """convert.fluid_pressure_to_msg in its wire form."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    vals = (float(pressure_pa), float(variance_pa2))
    return cdr.encode_stamped_doubles(sec, nsec, c.BODY_FRAME, vals)


def pressure_from_cdr(
    buf, rho: float = c.SEAWATER_DENSITY, p_atm: float = c.ATMOSPHERIC_PRESSURE_PA
):
    """convert.pressure_from_msg of the wire form -> (t, depth (m), depth variance (m^2))."""
    sec, nsec, _frame, d = _decoded(buf, cdr.N_FLUID_PRESSURE)
    p = _finite('pressure', d)
    if p[0] <= 0.0:
        raise MessageError(f'absolute pressure {p[0]:.1f} Pa is not positive')
    k = rho * c.GRAVITY
    return _time(sec, nsec), pressure_to_depth(p[0], rho, p_atm), p[1] / (k * k)


def compass_to_cdr(stamp_ns: int, psi: float, sigma: float) -> bytes:
    """convert.compass_to_msg in its wire form (REP-145: -1 = not provided)."""
    qx, qy, qz, qw = yaw_to_quaternion(psi)
    var = max(float(sigma) ** 2, 1e-12)
    sec, nsec = divmod(int(stamp_ns), _NS)
    vals = (
        (qx, qy, qz, qw)
        + (_U, 0.0, 0.0, 0.0, _U, 0.0, 0.0, 0.0, var)
        + (0.0, 0.0, 0.0, -1.0) + (0.0,) * 8
        + (0.0, 0.0, 0.0, -1.0) + (0.0,) * 8
    )  # fmt: skip
    return cdr.encode_stamped_doubles(sec, nsec, c.BODY_FRAME, vals)


def compass_from_cdr(buf):
    """convert.compass_from_msg of the wire form -> (t, psi (rad), variance (rad^2))."""
    sec, nsec, _frame, d = _decoded(buf, cdr.N_IMU)
    if d[4] == -1.0:
        raise MessageError('compass message carries no orientation (covariance[0] == -1)')
    psi = quaternion_to_yaw(d[0], d[1], d[2], d[3])
    var = d[12]
    if not math.isfinite(var):
        _finite('compass variance', [var])
    return _time(sec, nsec), psi, float(var)


# ------------------------------------------------------------------------------------------
# dp/state, dp/estimates (the controller publishes them, the operator takes them), /clock
# ------------------------------------------------------------------------------------------
#: dp/state's keys in their order (any other key follows, as given)
DP_STATE_KEYS = (
    'mode',
    'controller',
    'time',
    'setpoint_n',
    'setpoint_e',
    'setpoint_d',
    'setpoint_yaw_deg',
    'reference_n',
    'reference_e',
    'reference_d',
    'reference_yaw_deg',
    'estimate_n',
    'estimate_e',
    'estimate_d',
    'estimate_yaw_deg',
    'error_n',
    'error_e',
    'error_d',
    'error_yaw_deg',
    'error_ne',
    'wrench_x',
    'wrench_y',
    'wrench_z',
    'wrench_n',
    'anti_windup_dofs',
    'position_alarm',
    'position_alarm_reason',
    'thruster_health',
    'environment_force_n',
    'environment_force_e',
    'fault_heading_deg',
    'reason',
)
_KEYS = frozenset(DP_STATE_KEYS)


def dp_state_pairs(mode: str, values: dict) -> list:
    """The (key, value) strings of convert.dp_state_to_msg, in its order."""
    kv = [('mode', mode)]
    known = [k for k in DP_STATE_KEYS if k in values]
    for k in known + [k for k in values if k not in _KEYS]:
        if k != 'mode':
            v = values[k]
            kv.append((k, f'{v:.6f}' if isinstance(v, float) else str(v)))
    return kv


def dp_state_to_cdr(level: int, mode: str, values: dict) -> bytes:
    """convert.dp_state_to_msg in its wire form."""
    return cdr.encode_diagnostic_status(level, 'dp', mode, 'rov', dp_state_pairs(mode, values))


def dp_state_from_cdr(buf) -> dict:
    """convert.dp_state_from_msg of the wire form."""
    try:
        _level, _name, message, _hw, kv = cdr.decode_diagnostic_status(buf)
    except cdr.CdrError as e:
        raise MessageError(str(e)) from None
    out = {}
    for k, v in kv:
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v
    out['mode'] = message
    return out


_PSI_LABEL = ','.join(c.PSI_LABELS)


def estimates_to_cdr(psi_hat) -> bytes:
    """convert.estimates_to_msg in its wire form."""
    data = [float(x) for x in psi_hat]
    return cdr.encode_float64_multi_array(_PSI_LABEL, c.N_PSI, c.N_PSI, data)


def estimates_from_cdr(buf) -> dict:
    """convert.estimates_from_msg of the wire form."""
    try:
        dims, _offset, data = cdr.decode_float64_multi_array(buf)
    except cdr.CdrError as e:
        raise MessageError(str(e)) from None
    if len(data) != c.N_PSI:
        raise MessageError(f'estimates have {len(data)} values, expected {c.N_PSI}')
    labels = dims[0][0].split(',') if dims else list(c.PSI_LABELS)
    return dict(zip(labels, [float(x) for x in data]))


def clock_to_cdr(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock at stamp_ns in its wire form."""
    sec, nsec = divmod(int(stamp_ns), _NS)
    return cdr.encode_clock(sec, nsec)
