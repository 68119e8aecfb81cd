"""The wire form of the per-frame messages (rov_msgs_py.cdr) against rclpy's own serialization,
and the *_cdr conversions against the *_msg ones: the same values, the same refusals."""

import math
import struct

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from rov_msgs_py import cdr
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
anyfloat = st.floats(width=64)  # NaN and inf too: the codec carries them, convert refuses them
text = st.text(st.characters(codec='utf-8', exclude_characters='\x00'), max_size=12)
stamps = st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1))
SETTINGS = settings(max_examples=150, deadline=None)


def _same(a, b):
    return len(a) == len(b) and all(
        x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b)
    )


@SETTINGS
@given(stamps, text, text, st.lists(anyfloat, min_size=85, max_size=85))
def test_odometry_both_ways(stamp, frame, child, v):
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id, m.child_frame_id = frame, child
    p, tw = m.pose.pose, m.twist.twist
    p.position.x, p.position.y, p.position.z = v[0:3]
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = v[3:7]
    m.pose.covariance = v[7:43]
    tw.linear.x, tw.linear.y, tw.linear.z = v[43:46]
    tw.angular.x, tw.angular.y, tw.angular.z = v[46:49]
    m.twist.covariance = v[49:85]
    d = cdr.decode_odometry(serialize_message(m))
    assert d[:4] == (stamp[0], stamp[1], frame, child)
    assert _same(d[4] + d[5] + d[6] + d[7], v)
    back = deserialize_message(cdr.encode_odometry(*d), Odometry)
    assert back.header == m.header and back.child_frame_id == child
    assert _same(cdr.decode_odometry(serialize_message(back))[4], d[4])


@SETTINGS
@given(stamps, text, st.lists(anyfloat, min_size=6, max_size=6))
def test_wrench_stamped_both_ways(stamp, frame, v):
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame
    f, q = m.wrench.force, m.wrench.torque
    f.x, f.y, f.z, q.x, q.y, q.z = v
    d = cdr.decode_wrench_stamped(serialize_message(m))
    assert d[:3] == (stamp[0], stamp[1], frame) and _same(d[3], v)
    assert _same(cdr.decode_wrench_stamped(cdr.encode_wrench_stamped(*d))[3], v)
    assert deserialize_message(cdr.encode_wrench_stamped(*d), WrenchStamped).header == m.header


@SETTINGS
@given(
    stamps,
    text,
    st.lists(text, max_size=7),
    st.lists(finite, max_size=3),
    st.lists(finite, max_size=3),
    st.lists(finite, max_size=7),
)
def test_joint_state_both_ways(stamp, frame, names, pos, vel, eff):
    # the sequences' lengths shift every later field's alignment
    m = JointState(name=names, position=pos, velocity=vel, effort=eff)
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame
    d = cdr.decode_joint_state(serialize_message(m))
    assert d == (stamp[0], stamp[1], frame, names, tuple(pos), tuple(vel), tuple(eff))
    assert deserialize_message(cdr.encode_joint_state(*d), JointState) == m


@pytest.mark.parametrize(
    'kind, e, a8', [(b'\x00\x00', '>', 8), (b'\x00\x06', '>', 4), (b'\x00\x07', '<', 4)]
)
def test_big_endian_and_xcdr2_are_read(kind, e, a8):
    # big endian (XCDR1) and XCDR2 (8-byte primitives aligned to 4), as other middlewares or
    # hosts may send them; frame ids of 3 and 5 bytes put the doubles off an 8-byte boundary
    for frame in ('ab', 'base'):
        f = frame.encode() + b'\x00'
        body = struct.pack(e + 'iII', 7, 20_000_000, len(f)) + f
        body += b'\x00' * (-len(body) % a8) + struct.pack(e + '6d', 1, 2, 3, 4, 5, 6)
        d = cdr.decode_wrench_stamped(kind + b'\x00\x00' + body)
        assert d == (7, 20_000_000, frame, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
        names = b''.join(struct.pack(e + 'I', 3) + b'th\x00' + b'\x00' for _ in range(2))
        js = struct.pack(e + 'iII', 7, 0, len(f)) + f
        js += b'\x00' * (-len(js) % 4) + struct.pack(e + 'I', 2) + names
        js += struct.pack(e + 'I', 0) + struct.pack(e + 'I', 0) + struct.pack(e + 'I', 1)
        js += b'\x00' * (-len(js) % a8) + struct.pack(e + 'd', 0.5)
        assert cdr.decode_joint_state(kind + b'\x00\x00' + js) == (
            7, 0, frame, ['th', 'th'], (), (), (0.5,)
        )  # fmt: skip


@pytest.mark.parametrize(
    'mutate, why',
    [
        (lambda b: b[:10], 'shorter than'),
        (lambda b: b[:14], 'malformed'),
        (lambda b: b[:30], 'runs past the end'),
        (lambda b: b'\x00\x03' + b[2:], 'not plain CDR'),  # PL_CDR (parameter list)
        (lambda b: b[:12] + struct.pack('<I', 10**6) + b[16:], 'runs past the end'),
        (lambda b: b[:16] + b'x' * 4 + b[20:], 'NUL'),
    ],
)
def test_malformed_buffers_are_refused_with_a_reason(mutate, why):
    good = serialize_message(cv.thruster_command_to_msg(1.0, [0.1] * 6, 'abc'))
    with pytest.raises(cdr.CdrError, match=why):
        cdr.decode_joint_state(mutate(good))
    with pytest.raises(cv.MessageError):
        cv.thruster_command_from_cdr(mutate(good))


def test_joint_state_count_beyond_the_buffer():
    good = bytearray(serialize_message(cv.thruster_command_to_msg(1.0, [0.1] * 6, '')))
    # the frame_id is empty ('' + NUL: 4 + 1 bytes, 3 of padding): the name count is at 20
    good[20:24] = struct.pack('<I', 2**31)
    with pytest.raises(cdr.CdrError, match='runs past the end'):
        cdr.decode_joint_state(bytes(good))


# ------------------------------------------------------------------------------------------
# convert: the *_cdr functions give what the *_msg ones give
# ------------------------------------------------------------------------------------------
ETA = np.array([1.5, -2.25, 5.125, 0.7])
NU = np.array([0.1, -0.2, 0.05, -0.03])


def test_odometry_cdr_matches_the_message_path():
    P = np.diag(np.arange(1.0, 11.0))
    P[0, 1] = P[1, 0] = 0.25
    ns = 123_456_789_012
    msg = cv.odometry_to_msg(ns * 1e-9, ETA, NU, P)
    msg.header.stamp = cv.ns_to_stamp(ns)
    raw = cv.odometry_to_cdr(ns, ETA, NU, P)
    assert deserialize_message(raw, Odometry) == msg
    t, eta, nu, P8, stamp_ns = cv.odometry_from_cdr(serialize_message(msg))
    t2, eta2, nu2, P82 = cv.odometry_from_msg(msg)
    assert stamp_ns == ns and t == t2 == cv.ns_to_time(ns)
    assert np.array_equal(eta, eta2) and np.array_equal(nu, nu2) and np.array_equal(P8, P82)
    # ground truth of the 6-DOF plant: its attitude and roll / pitch rates
    q = (0.1, -0.05, math.sin(0.35), math.sqrt(1 - 0.1**2 - 0.05**2 - math.sin(0.35) ** 2))
    back = deserialize_message(cv.odometry_to_cdr(ns, ETA, NU, None, q, (0.01, -0.02)), Odometry)
    o = back.pose.pose.orientation
    assert (o.x, o.y, o.z, o.w) == q
    assert (back.twist.twist.angular.x, back.twist.twist.angular.y) == (0.01, -0.02)
    assert not np.any(back.pose.covariance) and back.header.frame_id == c.WORLD_FRAME


@pytest.mark.parametrize(
    'field, value, why',
    [
        ('frame', 'map', 'frame_id'),
        ('x', math.nan, 'position'),
        ('qw', 0.0, 'quaternion'),
        ('u', math.inf, 'twist'),
    ],
)
def test_odometry_cdr_refuses_what_the_message_path_refuses(field, value, why):
    msg = cv.odometry_to_msg(2.0, ETA, NU)
    p = msg.pose.pose
    if field == 'frame':
        msg.header.frame_id = value
    elif field == 'x':
        p.position.x = value
    elif field == 'qw':
        p.orientation.z = p.orientation.w = value
    else:
        msg.twist.twist.linear.x = value
    with pytest.raises(cv.MessageError, match=why) as by_msg:
        cv.odometry_from_msg(msg)
    with pytest.raises(cv.MessageError, match=why) as by_cdr:
        cv.odometry_from_cdr(serialize_message(msg))
    assert str(by_msg.value) == str(by_cdr.value)


def test_wrench_and_thruster_command_cdr_match_the_message_path():
    ns = 40_020_000_000
    tau = np.array([10.0, -20.5, 3.25, 1.5])
    msg = cv.wrench_to_msg(ns * 1e-9, tau)
    assert deserialize_message(cv.wrench_to_cdr(ns, tau), WrenchStamped) == msg
    t, tau2, s = cv.wrench_from_cdr(serialize_message(msg))
    assert (t, s) == (cv.ns_to_time(ns), ns) and np.array_equal(tau2, tau)
    msg.wrench.torque.x = math.nan
    with pytest.raises(cv.MessageError, match='roll/pitch'):
        cv.wrench_from_cdr(serialize_message(msg))

    u = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
    cmd = cv.thruster_command_to_msg(ns * 1e-9, u, '/rov/thrust_allocator')
    raw = cv.thruster_command_to_cdr(ns, u, '/rov/thrust_allocator')
    assert deserialize_message(raw, JointState) == cmd
    t, u2, s, source = cv.thruster_command_from_cdr(raw)
    assert (s, source) == (ns, '/rov/thrust_allocator') and list(u2) == u
    assert cv.header_from_cdr(raw) == (ns, '/rov/thrust_allocator')
    # names in another order are re-ordered; a value outside [-1, 1] is refused
    cmd.name, cmd.effort = list(reversed(cmd.name)), list(reversed(u))
    assert list(cv.thruster_command_from_cdr(serialize_message(cmd))[1]) == u
    cmd.effort = [2.0] + u[1:]
    with pytest.raises(cv.MessageError, match=r'outside \[-1, 1\]'):
        cv.thruster_command_from_cdr(serialize_message(cmd))
