"""Conversions between numpy arrays and the contract's standard messages.

Every ``*_from_msg`` function validates what it reads and raises :class:`MessageError` with a
human-readable reason (non-finite values, wrong lengths, wrong frame, bad quaternion), so that a
node can log the reason and take its safe action instead of crashing. Every ``*_to_msg`` function
fills the header (stamp and frame) and the covariance.

Conventions: eta = [N, E, D, psi] (m, rad, NED), nu = [u, v, w, r] (m/s, rad/s, FRD body frame),
tau = [X, Y, Z, N] (N, N m, body frame). Times are float seconds in algorithm code and
``builtin_interfaces/Time`` in messages; :func:`time_to_stamp` is exact for integer nanoseconds.
"""

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    PoseStamped,
    PoseWithCovarianceStamped,
    TwistStamped,
    TwistWithCovarianceStamped,
    WrenchStamped,
)
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import FluidPressure, Imu, JointState, Joy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from rov_msgs_py import cdr
from rov_msgs_py import contract as c
from rov_msgs_py.setpoint import (  # noqa: F401  (re-exported: the message paths use them)
    SETPOINT_POSITION_LIMIT_M,
    SETPOINT_YAW_LIMIT_DEG,
    MessageError,
    setpoint_from_param,
    setpoint_to_param,
    validate_setpoint,
)
from rov_msgs_py.values import (  # noqa: F401  (re-exported: the message paths use them)
    QUATERNION_NORM_TOL,
    depth_to_pressure,
    ns_to_time,
    pressure_to_depth,
    quaternion_to_yaw,
    yaw_to_quaternion,
)
from rov_msgs_py.wire import DP_STATE_KEYS, UNMEASURED_VARIANCE, dp_state_pairs  # noqa: F401  (re-exported)

#: the most poses a dp/path may hold (a survey of a 50 m cage at 0.5 m spacing has ~200)
MAX_PATH_POSES = 1000


# ------------------------------------------------------------------------------------------
# time
# ------------------------------------------------------------------------------------------
def time_to_stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns) // 1_000_000_000, nanosec=int(ns) % 1_000_000_000)


def stamp_to_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_to_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _decoded(decode, buf):
    """A rov_msgs_py.cdr decoder's result, its CdrError as MessageError (the one error type
    the nodes handle)."""
    try:
        return decode(buf)
    except cdr.CdrError as e:
        raise MessageError(str(e)) from None


def _stamp(sec: int, nsec: int):
    """(t, stamp_ns) of a decoded header stamp (t as stamp_to_time gives it)."""
    return sec + nsec * 1e-9, sec * 1_000_000_000 + nsec


# ------------------------------------------------------------------------------------------
# checks (the angle and pressure values: rov_msgs_py.values; wrapping: rov_msgs_py.kinematics)
# ------------------------------------------------------------------------------------------
def _finite(name: str, arr) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if not np.isfinite(a).all():
        raise MessageError(f'{name} has non-finite values: {np.array2string(a, precision=3)}')
    return a


def _finite_values(name: str, *values) -> np.ndarray:
    """The scalars as a float array, or MessageError when one is not finite (the hot-path form
    of :func:`_finite` for a few message fields)."""
    isf = math.isfinite
    for v in values:
        if not isf(v):
            _finite(name, values)
    return np.array(values, dtype=float)


def _check_frame(name: str, frame_id: str, expected: str):
    if frame_id and frame_id != expected:
        raise MessageError(f'{name} frame_id is "{frame_id}", expected "{expected}"')


def _cov6(diag6) -> list:
    m = np.zeros((6, 6))
    np.fill_diagonal(m, diag6)
    return m.flatten().tolist()


# ------------------------------------------------------------------------------------------
# odometry (estimate and ground truth)
# ------------------------------------------------------------------------------------------
#: flat indices (6x6 row-major) of x, y, z, yaw in a pose / twist covariance, as the 4x4 block
#: of the state [N, E, D, psi] (or [u, v, w, r]): the 16 entries, row by row
_IDX4 = (0, 1, 2, 5)
_COV_FLAT4 = np.array([6 * a + b for a in _IDX4 for b in _IDX4])
#: roll and pitch, not estimated: their variance entries
_COV_UNMEASURED_RP = np.array([6 * 3 + 3, 6 * 4 + 4])


def _cov6_from_block4(P4) -> np.ndarray:
    """6x6 covariance (flat, 36) with the 4x4 block of x, y, z, yaw and roll / pitch unmeasured."""
    cov = np.zeros(36)
    cov[_COV_UNMEASURED_RP] = UNMEASURED_VARIANCE
    cov[_COV_FLAT4] = P4.ravel()
    return cov


def odometry_to_msg(t: float, eta, nu, P8=None) -> Odometry:
    """eta [N,E,D,psi], nu [u,v,w,r], P8 optional 8x8 covariance of [eta, nu] (else zeros).
    The nodes publish the same message in its wire form: :func:`odometry_to_cdr`."""
    m = Odometry()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.WORLD_FRAME
    m.child_frame_id = c.BODY_FRAME
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = float(eta[0]), float(eta[1]), float(eta[2])
    qx, qy, qz, qw = yaw_to_quaternion(float(eta[3]))
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
    tw = m.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = float(nu[0]), float(nu[1]), float(nu[2])
    tw.angular.z = float(nu[3])
    if P8 is not None:  # (the message's covariances are zero otherwise)
        P8 = np.asarray(P8, dtype=float)
        m.pose.covariance = _cov6_from_block4(P8[:4, :4])
        m.twist.covariance = _cov6_from_block4(P8[4:8, 4:8])
    return m


def odometry_from_msg(m: Odometry):
    """-> (t, eta[4], nu[4], P8 (8x8, pose/twist blocks; cross terms zero))."""
    p = m.pose.pose
    pos, o = p.position, p.orientation
    tw = m.twist.twist
    lin, ang = tw.linear, tw.angular
    eta, nu, P8 = _odometry_values(
        m.header.frame_id,
        (pos.x, pos.y, pos.z, o.x, o.y, o.z, o.w),
        (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z),
        m.pose.covariance,
        m.twist.covariance,
    )
    return stamp_to_time(m.header.stamp), eta, nu, P8


def odometry_from_cdr(buf):
    """odometry_from_msg for the serialized message (a ``raw=True`` subscription's bytes,
    rov_msgs_py.cdr) -> (t, eta, nu, P8, stamp_ns)."""
    sec, nsec, frame, d = _odometry_doubles(buf)
    eta, nu = _odometry_motion(frame, d[0:7], d[43:49])
    P8 = np.zeros(64)
    P8[_P8_DST] = np.array(d)[_P8_SRC]
    t, stamp_ns = _stamp(sec, nsec)
    return t, eta, nu, P8.reshape(8, 8), stamp_ns


def odometry_motion_from_cdr(buf):
    """odometry_from_cdr without the covariance (its checks: the covariance has none)
    -> (t, eta, nu)."""
    sec, nsec, frame, d = _odometry_doubles(buf)
    eta, nu = _odometry_motion(frame, d[0:7], d[43:49])
    return sec + nsec * 1e-9, eta, nu


def _odometry_doubles(buf):
    """-> (sec, nanosec, frame_id, the 85 doubles) of a serialized odometry (one unpack for
    the suite's own frame ids, rov_msgs_py.cdr.decode_odometry_as)."""
    try:
        sec, nsec, frame, _child, d = cdr.decode_odometry_as(buf, c.WORLD_FRAME, c.BODY_FRAME)
    except cdr.CdrError as e:
        raise MessageError(str(e)) from None
    return sec, nsec, frame, d


#: the 85 doubles of an odometry (pose7, pose_cov36, twist6, twist_cov36): where the 4x4
#: blocks of x, y, z, yaw (u, v, w, r) are, and where they go in a flat 8x8 P8
_P8_SRC = np.concatenate((7 + _COV_FLAT4, 49 + _COV_FLAT4))
_P8_DST = np.array([8 * r + k for r in range(4) for k in range(4)] + [
    8 * r + k for r in range(4, 8) for k in range(4, 8)
])  # fmt: skip


def _odometry_motion(frame_id, pose7, twist6):
    """The checks of both odometry readers -> (eta, nu)."""
    _check_frame('odometry', frame_id, c.WORLD_FRAME)
    x, y, z, qx, qy, qz, qw = pose7
    isf = math.isfinite
    if not (isf(x) and isf(y) and isf(z)):
        _finite_values('odometry position', x, y, z)
    psi = quaternion_to_yaw(qx, qy, qz, qw)
    u, v, w, r = twist6[0], twist6[1], twist6[2], twist6[5]
    if not (isf(u) and isf(v) and isf(w) and isf(r)):
        _finite_values('odometry twist', u, v, w, r)
    return np.array([x, y, z, psi]), np.array([u, v, w, r])


def _odometry_values(frame_id, pose7, twist6, pose_cov, twist_cov):
    """The checks and the arrays of both odometry readers -> (eta, nu, P8)."""
    eta, nu = _odometry_motion(frame_id, pose7, twist6)
    P8 = np.zeros((8, 8))
    P8[:4, :4] = np.asarray(pose_cov, dtype=float)[_COV_FLAT4].reshape(4, 4)
    P8[4:, 4:] = np.asarray(twist_cov, dtype=float)[_COV_FLAT4].reshape(4, 4)
    return eta, nu, P8


_ZERO36 = (0.0,) * 36


#: the 72 covariance doubles of an odometry from a flat 8x8 P8 followed by (0.0, UNMEASURED):
#: the 4x4 blocks at x, y, z, yaw (u, v, w, r), roll and pitch unmeasured, zeros elsewhere
_COV72 = np.full(72, 64)
for _k in range(2):
    _COV72[36 * _k + _COV_FLAT4] = [
        8 * (4 * _k + a) + 4 * _k + b for a in range(4) for b in range(4)
    ]
    _COV72[36 * _k + _COV_UNMEASURED_RP] = 65


def odometry_to_cdr(stamp_ns: int, eta, nu, P8=None, quaternion=None, angular_xy=None) -> bytes:
    """odometry_to_msg in its wire form (rov_msgs_py.cdr), stamped exactly ``stamp_ns``, for a
    publisher to publish as it is. ``quaternion`` (x, y, z, w) and ``angular_xy`` (roll and
    pitch rates) replace the heading-only attitude (the 6-DOF plant's ground truth)."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    q = yaw_to_quaternion(float(eta[3])) if quaternion is None else tuple(map(float, quaternion))
    ax, ay = (0.0, 0.0) if angular_xy is None else (float(angular_xy[0]), float(angular_xy[1]))
    if P8 is None:
        pcov = tcov = _ZERO36
    else:
        flat = np.asarray(P8, dtype=float)[:8, :8].ravel()
        cov = np.concatenate((flat, (0.0, UNMEASURED_VARIANCE)))[_COV72].tolist()
        pcov, tcov = cov[:36], cov[36:]
    return cdr.encode_odometry_values(
        sec,
        nsec,
        c.WORLD_FRAME,
        c.BODY_FRAME,
        (float(eta[0]), float(eta[1]), float(eta[2]), *q, *pcov)
        + (float(nu[0]), float(nu[1]), float(nu[2]), ax, ay, float(nu[3]), *tcov),
    )


# ------------------------------------------------------------------------------------------
# wrench (commanded and achieved)
# ------------------------------------------------------------------------------------------
def wrench_to_msg(t: float, tau4) -> WrenchStamped:
    """tau [X, Y, Z, N] in the body frame (the nodes publish it as :func:`wrench_to_cdr`)."""
    m = WrenchStamped()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.BODY_FRAME
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = (
        float(tau4[0]),
        float(tau4[1]),
        float(tau4[2]),
    )
    m.wrench.torque.z = float(tau4[3])
    return m


def wrench_from_msg(m: WrenchStamped):
    """-> (t, tau[4]). Roll and pitch torques must be zero-ish (they are not controlled)."""
    f, q = m.wrench.force, m.wrench.torque
    tau = _wrench_values(m.header.frame_id, (f.x, f.y, f.z, q.x, q.y, q.z))
    return stamp_to_time(m.header.stamp), tau


def wrench_from_cdr(buf):
    """wrench_from_msg for the serialized message (rov_msgs_py.cdr) -> (t, tau, stamp_ns)."""
    sec, nsec, frame, w6 = _decoded(cdr.decode_wrench_stamped, buf)
    t, stamp_ns = _stamp(sec, nsec)
    return t, _wrench_values(frame, w6), stamp_ns


def _wrench_values(frame_id, w6) -> np.ndarray:
    _check_frame('wrench', frame_id, c.BODY_FRAME)
    tau = _finite_values('wrench', w6[0], w6[1], w6[2], w6[5])
    _finite_values('wrench roll/pitch torque', w6[3], w6[4])
    return tau


def wrench_to_cdr(stamp_ns: int, tau4) -> bytes:
    """wrench_to_msg in its wire form (rov_msgs_py.cdr), stamped exactly ``stamp_ns``."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    w6 = (float(tau4[0]), float(tau4[1]), float(tau4[2]), 0.0, 0.0, float(tau4[3]))
    return cdr.encode_wrench_stamped(sec, nsec, c.BODY_FRAME, w6)


# ------------------------------------------------------------------------------------------
# thruster commands: sensor_msgs/JointState, names thruster_1..6, effort = normalized u
# ------------------------------------------------------------------------------------------
def thruster_command_to_msg(t: float, u6, source: str = '') -> JointState:
    """``source``: the publishing node's fully qualified name, carried in ``header.frame_id``
    (the sim and the bridge obey only their ``command_source``; rov_msgs_py.command_source
    CommandSource). The allocator publishes it as :func:`thruster_command_to_cdr`."""
    m = JointState()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = source
    m.name = list(c.THRUSTER_NAMES)
    m.effort = [float(x) for x in u6]
    return m


_THRUSTER_NAMES_LIST = list(c.THRUSTER_NAMES)


def thruster_command_from_msg(m: JointState):
    """-> (t, u[6]) ordered thruster_1..6; validates names, length, finiteness and [-1, 1]."""
    return stamp_to_time(m.header.stamp), _thruster_command_values(list(m.name), list(m.effort))


def thruster_command_from_cdr(buf):
    """thruster_command_from_msg for the serialized message (rov_msgs_py.cdr)
    -> (t, u, stamp_ns, source: the header's frame_id)."""
    sec, nsec, frame, names, _pos, _vel, eff = _decoded(cdr.decode_joint_state, buf)
    u = _thruster_command_values(names, list(eff))
    t, stamp_ns = _stamp(sec, nsec)
    return t, u, stamp_ns, frame


def header_from_cdr(buf):
    """The header of any serialized stamped message (rov_msgs_py.cdr) -> (stamp_ns, frame_id).
    A thruster command's frame_id names the node that sent it (thruster_command_to_msg)."""
    sec, nsec, frame = _decoded(cdr.decode_header, buf)
    return _stamp(sec, nsec)[1], frame


def _thruster_command_values(names, eff) -> np.ndarray:
    if len(eff) != c.N_THRUSTERS:
        raise MessageError(f'thruster command has {len(eff)} efforts, expected {c.N_THRUSTERS}')
    in_order = names == _THRUSTER_NAMES_LIST
    if names and not in_order and sorted(names) != sorted(c.THRUSTER_NAMES):
        raise MessageError(f'thruster command names {names} are not {list(c.THRUSTER_NAMES)}')
    u = _finite_values('thruster command', *eff)
    if names and not in_order:
        u = np.array([u[names.index(n)] for n in c.THRUSTER_NAMES])
    if max(abs(x) for x in u.tolist()) > 1.0 + 1e-9:
        raise MessageError(f'thruster command outside [-1, 1]: {np.array2string(u, precision=3)}')
    return u


def thruster_command_to_cdr(stamp_ns: int, u6, source: str = '') -> bytes:
    """thruster_command_to_msg in its wire form (rov_msgs_py.cdr), stamped exactly
    ``stamp_ns``."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    eff = [float(x) for x in u6]
    return cdr.encode_joint_state(sec, nsec, source, _THRUSTER_NAMES_LIST, (), (), eff)


def thruster_health_to_msg(t: float, effort6, stuck6=None) -> JointState:
    """``thrusters/health``: effort = available fraction in [0, 1] per thruster_1..6; position =
    the stuck commands (left empty when no thruster is stuck)."""
    m = JointState()
    m.header.stamp = time_to_stamp(t)
    m.name = list(c.THRUSTER_NAMES)
    m.effort = [float(x) for x in effort6]
    if stuck6 is not None and any(float(x) != 0.0 for x in stuck6):
        m.position = [float(x) for x in stuck6]
    return m


def thruster_health_from_msg(m: JointState):
    """-> (t, effort[6], stuck[6]) ordered thruster_1..6. All six names required (any order,
    no duplicates), effort finite in [0, 1], position empty or six finite commands in [-1, 1],
    nonzero only where effort is 0 (a stuck thruster is not controllable)."""
    names = list(m.name)
    if len(names) != c.N_THRUSTERS or sorted(names) != sorted(c.THRUSTER_NAMES):
        raise MessageError(f'thruster health names {names} are not {list(c.THRUSTER_NAMES)}')
    eff = list(m.effort)
    if len(eff) != c.N_THRUSTERS:
        raise MessageError(f'thruster health has {len(eff)} efforts, expected {c.N_THRUSTERS}')
    e = _finite('thruster health effort', eff)
    pos = list(m.position)
    if pos and len(pos) != c.N_THRUSTERS:
        raise MessageError(
            f'thruster health has {len(pos)} positions (stuck commands), expected 0 or '
            f'{c.N_THRUSTERS}'
        )
    p = _finite('thruster health position', pos) if pos else np.zeros(c.N_THRUSTERS)
    order = [names.index(n) for n in c.THRUSTER_NAMES]
    e, p = e[order], p[order]
    if np.any(e < 0.0) or np.any(e > 1.0):
        raise MessageError(f'thruster health effort outside [0, 1]: {np.array2string(e)}')
    if np.any(np.abs(p) > 1.0):
        raise MessageError(f'thruster stuck command outside [-1, 1]: {np.array2string(p)}')
    if np.any((p != 0.0) & (e > 0.0)):
        raise MessageError('a stuck command (position) needs effort 0 on that thruster')
    return stamp_to_time(m.header.stamp), e, p


# ------------------------------------------------------------------------------------------
# sensors
# ------------------------------------------------------------------------------------------
def dvl_to_msg(t: float, v3, sigma: float, cov3=None) -> TwistWithCovarianceStamped:
    """DVL bottom-track velocity [u, v, w] in the body frame, isotropic sigma (m/s), or the
    full 3x3 velocity covariance ``cov3`` when given (a DVL that reports one)."""
    m = TwistWithCovarianceStamped()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.BODY_FRAME
    lin = m.twist.twist.linear
    lin.x, lin.y, lin.z = float(v3[0]), float(v3[1]), float(v3[2])
    if cov3 is None:
        s2 = max(float(sigma) ** 2, 1e-12)
        m.twist.covariance = _cov6(
            [s2, s2, s2, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE]
        )
    else:
        cov = np.zeros((6, 6))
        cov[:3, :3] = np.asarray(cov3, dtype=float).reshape(3, 3)
        cov[3:, 3:] = np.eye(3) * UNMEASURED_VARIANCE
        m.twist.covariance = cov.flatten().tolist()
    return m


def dvl_from_msg(m: TwistWithCovarianceStamped):
    """-> (t, v[3], R[3x3])."""
    _check_frame('DVL', m.header.frame_id, c.BODY_FRAME)
    lin = m.twist.twist.linear
    v = _finite('DVL velocity', [lin.x, lin.y, lin.z])
    R = np.asarray(m.twist.covariance, dtype=float).reshape(6, 6)[:3, :3]
    R = _finite('DVL covariance', R)
    return stamp_to_time(m.header.stamp), v, R


def usbl_to_msg(t: float, pos3, sigma_h: float, sigma_v: float) -> PoseWithCovarianceStamped:
    """USBL fix [N, E, D] in the world frame; orientation not measured."""
    m = PoseWithCovarianceStamped()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.WORLD_FRAME
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = float(pos3[0]), float(pos3[1]), float(pos3[2])
    p.orientation.w = 1.0
    sh, sv = max(float(sigma_h) ** 2, 1e-12), max(float(sigma_v) ** 2, 1e-12)
    m.pose.covariance = _cov6(
        [sh, sh, sv, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE]
    )
    return m


def usbl_from_msg(m: PoseWithCovarianceStamped):
    """-> (t, pos[3], R[3x3])."""
    _check_frame('USBL', m.header.frame_id, c.WORLD_FRAME)
    p = m.pose.pose.position
    pos = _finite('USBL position', [p.x, p.y, p.z])
    R = _finite('USBL covariance', np.asarray(m.pose.covariance, dtype=float).reshape(6, 6)[:3, :3])
    return stamp_to_time(m.header.stamp), pos, R


def pressure_to_msg(
    t: float,
    depth: float,
    sigma_depth: float,
    rho: float = c.SEAWATER_DENSITY,
    p_atm: float = c.ATMOSPHERIC_PRESSURE_PA,
) -> FluidPressure:
    """Absolute pressure (Pa) at `depth` (m); variance from the depth sigma."""
    return fluid_pressure_to_msg(
        t, depth_to_pressure(depth, rho, p_atm), (sigma_depth * rho * c.GRAVITY) ** 2
    )


def fluid_pressure_to_msg(t: float, pressure_pa: float, variance_pa2: float) -> FluidPressure:
    """A measured absolute pressure (Pa) and its variance (Pa^2), in the body frame."""
    m = FluidPressure()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.BODY_FRAME
    m.fluid_pressure = float(pressure_pa)
    m.variance = float(variance_pa2)
    return m


def pressure_from_msg(
    m: FluidPressure, rho: float = c.SEAWATER_DENSITY, p_atm: float = c.ATMOSPHERIC_PRESSURE_PA
):
    """-> (t, depth (m), depth variance (m^2))."""
    p = _finite('pressure', [m.fluid_pressure, m.variance])
    if p[0] <= 0.0:
        raise MessageError(f'absolute pressure {p[0]:.1f} Pa is not positive')
    k = rho * c.GRAVITY
    return stamp_to_time(m.header.stamp), pressure_to_depth(p[0], rho, p_atm), p[1] / (k * k)


def compass_to_msg(t: float, psi: float, sigma: float) -> Imu:
    """Heading psi (rad, NED) as an orientation-only Imu message (REP-145: -1 = not provided)."""
    m = Imu()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.BODY_FRAME
    qx, qy, qz, qw = yaw_to_quaternion(psi)
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = qx, qy, qz, qw
    oc = np.diag([UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, max(float(sigma) ** 2, 1e-12)])
    m.orientation_covariance = oc.flatten().tolist()
    m.angular_velocity_covariance[0] = -1.0
    m.linear_acceleration_covariance[0] = -1.0
    return m


def compass_from_msg(m: Imu):
    """-> (t, psi (rad), variance (rad^2))."""
    if m.orientation_covariance[0] == -1.0:
        raise MessageError('compass message carries no orientation (covariance[0] == -1)')
    o = m.orientation
    psi = quaternion_to_yaw(o.x, o.y, o.z, o.w)
    var = _finite('compass variance', [m.orientation_covariance[8]])[0]
    return stamp_to_time(m.header.stamp), psi, float(var)


# ------------------------------------------------------------------------------------------
# setpoints
# ------------------------------------------------------------------------------------------
def setpoint_to_msg(t: float, eta4) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.WORLD_FRAME
    p = m.pose
    p.position.x, p.position.y, p.position.z = float(eta4[0]), float(eta4[1]), float(eta4[2])
    qx, qy, qz, qw = yaw_to_quaternion(float(eta4[3]))
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
    return m


def setpoint_from_msg(m: PoseStamped, workspace_min=None, workspace_max=None) -> np.ndarray:
    """-> eta_r [N, E, D, psi (rad)], checked by :func:`validate_setpoint` (frame map_ned, finite
    position, a finite quaternion of norm 1 +- QUATERNION_NORM_TOL; the workspace when given)."""
    _check_frame('setpoint', m.header.frame_id, c.WORLD_FRAME)
    p = m.pose
    pos = _finite('setpoint position', [p.position.x, p.position.y, p.position.z])
    psi = quaternion_to_yaw(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
    return validate_setpoint([pos[0], pos[1], pos[2], psi], workspace_min, workspace_max)


# ------------------------------------------------------------------------------------------
# flying: dp/goto (a setpoint_from_msg pose), dp/path, dp/cmd_vel, joy
# ------------------------------------------------------------------------------------------
def path_to_msg(t: float, waypoints) -> Path:
    """Waypoints (N x 3 [N, E, D]) as a nav_msgs/Path in map_ned (identity orientations)."""
    m = Path()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.WORLD_FRAME
    for q in np.asarray(waypoints, dtype=float).reshape(-1, 3):
        ps = setpoint_to_msg(t, [q[0], q[1], q[2], 0.0])
        m.poses.append(ps)
    return m


def path_from_msg(m: Path) -> np.ndarray:
    """-> the waypoints (N x 3 [N, E, D]) of the poses' positions (their orientations are not
    used: the heading is the controller's path_heading). Frame map_ned (the header's and each
    pose's, '' = map_ned), 1 .. MAX_PATH_POSES poses, finite positions; MessageError else."""
    _check_frame('path', m.header.frame_id, c.WORLD_FRAME)
    n = len(m.poses)
    if not 1 <= n <= MAX_PATH_POSES:
        raise MessageError(f'path has {n} poses, needs 1 to {MAX_PATH_POSES}')
    wp = np.empty((n, 3))
    for k, ps in enumerate(m.poses):
        _check_frame(f'path pose {k}', ps.header.frame_id, c.WORLD_FRAME)
        p = ps.pose.position
        wp[k] = (p.x, p.y, p.z)
    return _finite('path positions', wp)


def cmd_vel_to_msg(t: float, vel4) -> TwistStamped:
    """Body velocity [u, v, w, r] (m/s, rad/s) as a TwistStamped in base_link_frd."""
    m = TwistStamped()
    m.header.stamp = time_to_stamp(t)
    m.header.frame_id = c.BODY_FRAME
    tw = m.twist
    tw.linear.x, tw.linear.y, tw.linear.z = float(vel4[0]), float(vel4[1]), float(vel4[2])
    tw.angular.z = float(vel4[3])
    return m


def cmd_vel_from_msg(m: TwistStamped) -> np.ndarray:
    """-> the body velocity [u, v, w, r] (m/s, rad/s; FRD: w down, r clockwise from above).
    Frame base_link_frd ('' = it), all six finite, roll and pitch rates zero (a 4-DOF vehicle
    cannot follow them); MessageError else."""
    _check_frame('cmd_vel', m.header.frame_id, c.BODY_FRAME)
    lin, ang = m.twist.linear, m.twist.angular
    v = _finite_values('cmd_vel', lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
    if v[3] != 0.0 or v[4] != 0.0:
        raise MessageError(f'cmd_vel asks roll / pitch rates {v[3]:g}, {v[4]:g} rad/s (4-DOF)')
    return v[[0, 1, 2, 5]]


def joy_from_msg(m: Joy):
    """-> (axes, buttons) as lists; the values are checked by rov_msgs_py.joy.JoyMapper."""
    return list(m.axes), list(m.buttons)


# ------------------------------------------------------------------------------------------
# adaptive estimates: Float64MultiArray, dim[0].label lists the labels
# ------------------------------------------------------------------------------------------
def estimates_to_msg(psi_hat) -> Float64MultiArray:
    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label=','.join(c.PSI_LABELS), size=c.N_PSI, stride=c.N_PSI)]
    m.data = [float(x) for x in psi_hat]
    return m


def estimates_from_msg(m: Float64MultiArray) -> dict:
    if len(m.data) != c.N_PSI:
        raise MessageError(f'estimates have {len(m.data)} values, expected {c.N_PSI}')
    labels = m.layout.dim[0].label.split(',') if m.layout.dim else list(c.PSI_LABELS)
    return dict(zip(labels, [float(x) for x in m.data]))


# ------------------------------------------------------------------------------------------
# DP state: DiagnosticStatus with labelled key/values (readable with `ros2 topic echo`)
# ------------------------------------------------------------------------------------------


def dp_state_to_msg(level: int, mode: str, values: dict) -> DiagnosticStatus:
    """level: DiagnosticStatus.OK/WARN/ERROR; values: the DP_STATE_KEYS (floats, ints or str;
    wrench_* = the commanded wrench [X, Y, Z, N] after the max_wrench clip) in that order, then
    any other key as given (nothing is dropped: the --trace columns read every key)."""
    m = DiagnosticStatus()
    m.level = bytes([level])
    m.name = 'dp'
    m.message = mode
    m.hardware_id = 'rov'
    m.values = [KeyValue(key=k, value=v) for k, v in dp_state_pairs(mode, values)]
    return m


def health_to_status(name: str, health) -> DiagnosticStatus:
    """A node's health (rov_msgs_py.health.Health) as its /diagnostics status ``name``."""
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = 'rov'
    st.level = bytes([int(health.level)])
    st.message = health.message
    st.values = [KeyValue(key=k, value=v) for k, v in health.values.items()]
    return st


def position_alarm_from_diagnostics(arr, name: str):
    """The EKF's position alarm out of a /diagnostics DiagnosticArray: (active, reason) from the
    status called ``name`` (the EKF node's fully qualified name, e.g. '/rov/ekf'; its keys
    ``position_alarm`` 'True' / 'False' and ``position_alarm_reason``), None when the array has
    no such status or it carries no alarm key (an older EKF)."""
    for st in arr.status:
        if st.name != name:
            continue
        kv = {v.key: v.value for v in st.values}
        if 'position_alarm' not in kv:
            return None
        return kv['position_alarm'] == 'True', kv.get('position_alarm_reason', '')
    return None


def dp_state_from_msg(m: DiagnosticStatus) -> dict:
    out = {}
    for kv in m.values:
        try:
            out[kv.key] = float(kv.value)
        except ValueError:
            out[kv.key] = kv.value
    out['mode'] = m.message
    return out
