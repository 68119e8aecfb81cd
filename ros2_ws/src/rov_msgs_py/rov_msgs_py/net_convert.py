"""The net topics' messages (issue 28; contract: the forward DVL's Range per beam and twist,
net/relative, net/locked, ground_truth/net). The value paths (``*_wire``, ``*_decode``) are pure
and shared by the message builders and the headless twin, so both give the same floats."""

import math
from dataclasses import dataclass

import numpy as np

from rov_msgs_py import contract as c
from rov_msgs_py.setpoint import MessageError
from rov_msgs_py.values import ns_to_time, quaternion_to_yaw, yaw_to_quaternion

NS = 1_000_000_000


@dataclass
class NetEstimate:
    """The net-relative estimate (rov_ekf.net_relative; the contract's fields, plus ``fresh``:
    this sample gave a fit, and ``residual_m``: its RMS residual, 0 with 3 beams). Defined here
    so that the controller's side (NetReceiver) builds the same type without rov_ekf."""

    t: float
    locked: bool
    distance_m: float
    rel_heading_rad: float
    cov: np.ndarray
    n_beams: int
    event: str = ''
    fresh: bool = False
    residual_m: float = math.nan


class NetReceiver:
    """The subscriber's side of net/relative and net/locked (the controller node, the headless
    twin): each message -> the NetEstimate to hand to the supervisor. net/relative: locked,
    the decoded values, ``fresh``; net/locked: the lock's change as ``event`` ('locked' /
    'lost') with the last values and the last stamp (a Bool has none). ``n_beams`` is not on
    the wire: -1."""

    def __init__(self):
        self.t = math.nan
        self.locked = False
        self.distance_m = math.nan
        self.rel_heading_rad = math.nan
        self.cov = np.full((2, 2), math.nan)

    def on_relative(self, t: float, d: float, r: float, cov2) -> NetEstimate:
        self.t, self.distance_m, self.rel_heading_rad = t, d, r
        self.cov = np.asarray(cov2, dtype=float).reshape(2, 2)
        return NetEstimate(t, self.locked, d, r, self.cov.copy(), -1, '', True)

    def on_locked(self, locked: bool) -> NetEstimate:
        self.locked = bool(locked)
        ev = 'locked' if self.locked else 'lost'
        return NetEstimate(
            self.t, self.locked, self.distance_m, self.rel_heading_rad, self.cov.copy(), -1, ev
        )


def _stamp(msg, t_ns: int):
    sec, nsec = divmod(int(t_ns), NS)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec


def range_wire(r: float) -> float:
    """The range as a reader of sensor_msgs/Range gets it (float32 on the wire)."""
    return float(np.float32(r))


def range_to_msg(t_ns: int, beam: int, r: float, geom):
    """Beam ``beam``'s range (m; +inf = no return within max range, REP 117; nan = invalid)."""
    from sensor_msgs.msg import Range

    m = Range()
    _stamp(m, t_ns)
    m.header.frame_id = c.DVL_FORWARD_BEAM_FRAMES[beam]
    m.radiation_type = Range.ULTRASOUND
    m.field_of_view = math.radians(geom.field_of_view_deg)
    m.min_range = float(geom.min_range_m)
    m.max_range = float(geom.max_range_m)
    m.range = float(r)
    return m


def range_from_msg(m):
    """-> (beam index, stamp ns, range). MessageError for an unknown frame."""
    try:
        beam = c.DVL_FORWARD_BEAM_FRAMES.index(m.header.frame_id)
    except ValueError:
        raise MessageError(f'Range frame "{m.header.frame_id}" is not a forward DVL beam') from None
    return beam, m.header.stamp.sec * NS + m.header.stamp.nanosec, float(m.range)


def forward_twist_to_msg(t_ns: int, v3, sigma: float):
    """The velocity relative to the net in the dvl_forward frame."""
    from geometry_msgs.msg import TwistWithCovarianceStamped

    m = TwistWithCovarianceStamped()
    _stamp(m, t_ns)
    m.header.frame_id = c.DVL_FORWARD_FRAME
    lin = m.twist.twist.linear
    lin.x, lin.y, lin.z = (float(x) for x in v3[:3])
    s2 = max(float(sigma) ** 2, 1e-12)
    cov = np.zeros(36)
    cov[[0, 7, 14]] = s2
    cov[[21, 28, 35]] = 1.0e6
    m.twist.covariance = cov.tolist()
    return m


# -------------------------------------------------------------------------- net/relative
def net_relative_wire(d: float, r: float, cov2):
    """(x, y, qz, qw, cov36) that net/relative carries for distance d, relative heading r and
    their 2x2 covariance."""
    cr, sr = math.cos(r), math.sin(r)
    J = np.array([[cr, -d * sr], [sr, d * cr]])
    C = np.asarray(cov2, dtype=float).reshape(2, 2)
    cxy = J @ C @ J.T
    cov = np.zeros((6, 6))
    cov[:2, :2] = cxy
    cov[2, 2] = cov[3, 3] = cov[4, 4] = 1.0e6
    cov[5, 5] = C[1, 1]
    cov[:2, 5] = cov[5, :2] = J @ C[:, 1]
    _, _, qz, qw = yaw_to_quaternion(r)
    return d * cr, d * sr, qz, qw, cov.reshape(-1)


def net_relative_decode(x: float, y: float, qx, qy, qz: float, qw: float, cov36):
    """-> (distance, relative heading, cov 2x2) from net/relative's values."""
    r = quaternion_to_yaw(qx, qy, qz, qw)
    d = math.hypot(x, y)
    if not (math.isfinite(d) and d > 0.0):
        raise MessageError('net/relative position must be finite and nonzero')
    cov = np.asarray(cov36, dtype=float).reshape(6, 6)
    cr, sr = math.cos(r), math.sin(r)
    Jinv = np.array([[cr, sr], [-sr / d, cr / d]])
    C = Jinv @ cov[:2, :2] @ Jinv.T
    C[1, 1] = cov[5, 5]
    return d, r, C


def net_relative_values(t_ns: int, d: float, r: float, cov2):
    """(t, distance, relative heading, cov 2x2) as the subscriber of net/relative gets them."""
    x, y, qz, qw, cov = net_relative_wire(d, r, cov2)
    return (ns_to_time(t_ns), *net_relative_decode(x, y, 0.0, 0.0, qz, qw, cov))


def net_relative_to_msg(t_ns: int, d: float, r: float, cov2):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    m = PoseWithCovarianceStamped()
    _stamp(m, t_ns)
    m.header.frame_id = c.BODY_FRAME
    x, y, qz, qw, cov = net_relative_wire(d, r, cov2)
    p = m.pose.pose
    p.position.x, p.position.y = x, y
    p.orientation.z, p.orientation.w = qz, qw
    m.pose.covariance = cov.tolist()
    return m


def net_relative_from_msg(m):
    """-> (t, distance, relative heading, cov 2x2). MessageError when malformed."""
    if m.header.frame_id != c.BODY_FRAME:
        raise MessageError(f'net/relative frame "{m.header.frame_id}" is not {c.BODY_FRAME}')
    p = m.pose.pose
    o = p.orientation
    t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    return (
        t,
        *net_relative_decode(p.position.x, p.position.y, o.x, o.y, o.z, o.w, m.pose.covariance),
    )


def net_locked_to_msg(locked: bool):
    from std_msgs.msg import Bool

    return Bool(data=bool(locked))


def net_truth_values(t_ns: int, truth) -> list:
    """ground_truth/net's values (NET_TRUTH_LABELS): the frame time, then the NetTruth."""
    return [ns_to_time(t_ns)] + [float(x) for x in truth]


def net_truth_to_msg(t_ns: int, truth):
    """ground_truth/net: the values of NET_TRUTH_LABELS (rov_sim.net_sensing.NetTruth)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    n = len(c.NET_TRUTH_LABELS)
    m.layout.dim = [MultiArrayDimension(label=','.join(c.NET_TRUTH_LABELS), size=n, stride=n)]
    m.data = net_truth_values(t_ns, truth)
    return m
