"""The wire form of the sensors, dp/state, dp/estimates and /clock (rov_msgs_py.wire) against
rclpy's own serialization: every encoder gives the message the matching convert.*_to_msg builds
(the same bytes but for the padding, which rclpy leaves uninitialized), every decoder reads
rclpy's bytes to what convert.*_from_msg returns and refuses what it refuses."""

import math
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu
from std_msgs.msg import Float64MultiArray

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py import wire

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e6, max_value=1e6)
stamps = st.integers(0, 2**40)
SETTINGS = settings(max_examples=100, deadline=None)


def _stamped(msg, ns):
    msg.header.stamp = cv.ns_to_stamp(ns)
    return msg


def _same_but_padding(ours: bytes, theirs: bytes):
    """Our bytes are rclpy's but where ours are zero (the padding rclpy leaves uninitialized)."""
    assert len(ours) == len(theirs)
    assert all(a == b or a == 0 for a, b in zip(ours, theirs))


def _check(ours: bytes, msg, typ):
    assert deserialize_message(ours, typ) == msg
    _same_but_padding(ours, serialize_message(msg))


@SETTINGS
@given(stamps, st.lists(finite, min_size=3, max_size=3), finite, st.booleans())
def test_dvl(ns, v, sigma, full):
    cov3 = np.outer(v, v) + np.eye(3) if full else None
    msg = _stamped(cv.dvl_to_msg(0.0, v, sigma, cov3=cov3), ns)
    _check(wire.dvl_to_cdr(ns, v, sigma, cov3=cov3), msg, TwistWithCovarianceStamped)
    t, z, R = wire.dvl_from_cdr(serialize_message(msg))
    t2, z2, R2 = cv.dvl_from_msg(msg)
    assert t == t2 and np.array_equal(z, z2) and np.array_equal(R, R2)


@SETTINGS
@given(stamps, st.lists(finite, min_size=3, max_size=3), finite, finite)
def test_usbl(ns, p, sh, sv):
    msg = _stamped(cv.usbl_to_msg(0.0, p, sh, sv), ns)
    _check(wire.usbl_to_cdr(ns, p, sh, sv), msg, PoseWithCovarianceStamped)
    t, z, R = wire.usbl_from_cdr(serialize_message(msg))
    t2, z2, R2 = cv.usbl_from_msg(msg)
    assert t == t2 and np.array_equal(z, z2) and np.array_equal(R, R2)


@SETTINGS
@given(stamps, st.floats(0.0, 6000.0), st.floats(0.0, 1.0), st.floats(1000.0, 1030.0))
def test_pressure(ns, depth, sigma, rho):
    msg = _stamped(cv.pressure_to_msg(0.0, depth, sigma, rho=rho), ns)
    _check(wire.pressure_to_cdr(ns, depth, sigma, rho=rho), msg, FluidPressure)
    assert wire.pressure_from_cdr(serialize_message(msg), rho=rho) == cv.pressure_from_msg(
        msg, rho=rho
    )
    raw = _stamped(cv.fluid_pressure_to_msg(0.0, 2e5, 9.0), ns)
    _check(wire.fluid_pressure_to_cdr(ns, 2e5, 9.0), raw, FluidPressure)


@SETTINGS
@given(stamps, st.floats(-math.pi, math.pi), st.floats(0.0, 1.0))
def test_compass(ns, psi, sigma):
    msg = _stamped(cv.compass_to_msg(0.0, psi, sigma), ns)
    _check(wire.compass_to_cdr(ns, psi, sigma), msg, Imu)
    assert wire.compass_from_cdr(serialize_message(msg)) == cv.compass_from_msg(msg)


def _refusals():
    nan = math.nan
    dvl = cv.dvl_to_msg(1.0, [0.0, nan, 0.0], 0.01)
    dvl_frame = cv.dvl_to_msg(1.0, [0.0, 0.0, 0.0], 0.01)
    dvl_frame.header.frame_id = 'map_ned'
    dvl_cov = cv.dvl_to_msg(1.0, [0.0, 0.0, 0.0], 0.01)
    dvl_cov.twist.covariance[7] = math.inf
    usbl = cv.usbl_to_msg(1.0, [nan, nan, 5.0], 0.15, 0.3)
    usbl_frame = cv.usbl_to_msg(1.0, [0.0, 0.0, 5.0], 0.15, 0.3)
    usbl_frame.header.frame_id = 'base_link_frd'
    low = cv.fluid_pressure_to_msg(1.0, -5.0, 1.0)
    pnan = cv.fluid_pressure_to_msg(1.0, 2e5, nan)
    none = cv.compass_to_msg(1.0, 0.0, 0.01)
    none.orientation_covariance[0] = -1.0
    quat = cv.compass_to_msg(1.0, 0.0, 0.01)
    quat.orientation.w = 3.0
    var = cv.compass_to_msg(1.0, 0.0, 0.01)
    var.orientation_covariance[8] = nan
    return [
        (cv.dvl_from_msg, wire.dvl_from_cdr, m) for m in (dvl, dvl_frame, dvl_cov)
    ] + [(cv.usbl_from_msg, wire.usbl_from_cdr, m) for m in (usbl, usbl_frame)] + [
        (cv.pressure_from_msg, wire.pressure_from_cdr, m) for m in (low, pnan)
    ] + [(cv.compass_from_msg, wire.compass_from_cdr, m) for m in (none, quat, var)]  # fmt: skip


@pytest.mark.parametrize('by_msg, by_cdr, msg', _refusals())
def test_the_sensor_decoders_refuse_what_the_message_path_refuses(by_msg, by_cdr, msg):
    with pytest.raises(cv.MessageError) as a:
        by_msg(msg)
    with pytest.raises(cv.MessageError) as b:
        by_cdr(serialize_message(msg))
    assert str(a.value) == str(b.value)


@pytest.mark.parametrize(
    'decode, typ',
    [
        (wire.dvl_from_cdr, TwistWithCovarianceStamped),
        (wire.usbl_from_cdr, PoseWithCovarianceStamped),
        (wire.pressure_from_cdr, FluidPressure),
        (wire.compass_from_cdr, Imu),
    ],
)
def test_truncated_or_foreign_buffers_are_refused(decode, typ):
    good = serialize_message(typ())
    for bad in (good[:10], good[:-8], b'\x00\x03' + good[2:]):
        with pytest.raises(cv.MessageError):
            decode(bad)


def test_big_endian_sensor_is_read():
    body = struct.pack('>iII', 3, 5, 14) + b'base_link_frd\x00' + b'\x00' * 6
    body += struct.pack('>2d', 2e5, 4.0)
    t, depth, var = wire.pressure_from_cdr(b'\x00\x00\x00\x00' + body)
    msg = _stamped(cv.fluid_pressure_to_msg(0.0, 2e5, 4.0), 3 * 10**9 + 5)
    assert (t, depth, var) == cv.pressure_from_msg(msg)


STATE_VALUES = st.dictionaries(
    st.sampled_from(list(cv.DP_STATE_KEYS) + ['in_position', 'depth_hold', 'extra_key']),
    st.one_of(finite, st.integers(-5, 5), st.sampled_from(['', 'reason with spaces', 'é'])),
    max_size=40,
)


@SETTINGS
@given(st.sampled_from([0, 1, 2]), st.sampled_from(['dp', 'off', 'stale', 'goto']), STATE_VALUES)
def test_dp_state(level, mode, values):
    msg = cv.dp_state_to_msg(level, mode, values)
    _check(wire.dp_state_to_cdr(level, mode, values), msg, DiagnosticStatus)
    assert wire.dp_state_from_cdr(serialize_message(msg)) == cv.dp_state_from_msg(msg)


@SETTINGS
@given(st.lists(st.floats(width=64, allow_nan=False), min_size=c.N_PSI, max_size=c.N_PSI))
def test_estimates(psi):
    msg = cv.estimates_to_msg(psi)
    _check(wire.estimates_to_cdr(psi), msg, Float64MultiArray)
    assert wire.estimates_from_cdr(serialize_message(msg)) == cv.estimates_from_msg(msg)


def test_estimates_of_the_wrong_length_are_refused():
    msg = cv.estimates_to_msg([0.0] * c.N_PSI)
    msg.data = [1.0, 2.0]
    with pytest.raises(cv.MessageError) as a:
        cv.estimates_from_msg(msg)
    with pytest.raises(cv.MessageError) as b:
        wire.estimates_from_cdr(serialize_message(msg))
    assert str(a.value) == str(b.value)
    assert wire.estimates_from_cdr(serialize_message(Float64MultiArray(data=[0.5] * c.N_PSI)))


@given(stamps)
def test_clock(ns):
    msg = Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9))
    assert wire.clock_to_cdr(ns) == serialize_message(msg)  # no padding: byte for byte


def test_a_layout_seen_before_reads_the_same_as_the_walk():
    """cdr._Seen: the second buffer of a layout is read in one unpack; another frame id of the
    same size, or rclpy's bytes (uninitialized padding), walk again: the same values."""
    from rov_msgs_py import cdr

    a = cv.thruster_command_to_cdr(10**9, [0.1] * 6, '/rov/a')
    b = cv.thruster_command_to_cdr(2 * 10**9 + 7, [-0.5, 0.25, 0, 0, 1, -1], '/rov/a')
    other = cv.thruster_command_to_cdr(3 * 10**9, [0.2] * 6, '/rov/b')  # the same size
    cdr._SEEN_JOINTS.by_size.clear()
    first = cdr.decode_joint_state(a)
    assert cdr._SEEN_JOINTS.get(b) is not None and cdr._SEEN_JOINTS.get(other) is None
    assert cdr.decode_joint_state(b) == (2, 7, '/rov/a', list(c.THRUSTER_NAMES), (), (),
                                         (-0.5, 0.25, 0.0, 0.0, 1.0, -1.0))  # fmt: skip
    assert cdr.decode_joint_state(other)[2] == '/rov/b' and first[6] == (0.1,) * 6
    msg = cv.thruster_command_to_msg(0.0, [0.3] * 6, '/rov/a')
    assert cdr.decode_joint_state(serialize_message(msg))[6] == (0.3,) * 6
    w = cv.wrench_to_cdr(10**9, [1.0, 2.0, 3.0, 4.0])
    w2 = cv.wrench_to_cdr(5 * 10**9, [-1.0, 0.5, 0.0, 9.0])
    assert cdr.decode_wrench_stamped(w)[3] == (1.0, 2.0, 3.0, 0.0, 0.0, 4.0)
    assert cdr.decode_wrench_stamped(w2) == (5, 0, c.BODY_FRAME, (-1.0, 0.5, 0.0, 0.0, 0.0, 9.0))
    with pytest.raises(cdr.CdrError):
        cdr.decode_wrench_stamped(w2[:-8])  # another size: the walk, which refuses it
