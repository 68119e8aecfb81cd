"""The interface contract: conversions round-trip, bad messages are rejected with a reason."""

import math

import numpy as np
import pytest

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.kinematics import wrap_angle_array
from rov_msgs_py.vehicle import appendix_a_B, load_vehicle


def test_names_are_relative_and_unique():
    topics = [v for k, v in vars(c).items() if k.startswith('TOPIC_')]
    assert len(topics) == len(set(topics))
    for t in topics:
        assert t.startswith('/') == (t in (c.TOPIC_CLOCK, c.TOPIC_DIAGNOSTICS)), t
    assert c.WORLD_FRAME == 'map_ned' and c.BODY_FRAME == 'base_link_frd'
    assert len(c.PSI_LABELS) == 15


def test_stamp_exact_in_nanoseconds():
    for ns in (0, 10_000_000, 123_456_789_012, 7 * 10_000_000):
        assert cv.stamp_to_ns(cv.ns_to_stamp(ns)) == ns
    assert cv.stamp_to_ns(cv.time_to_stamp(0.07)) == 70_000_000


@pytest.mark.parametrize('psi', [0.0, 1.0, -2.5, math.pi, -math.pi + 1e-6, 3.1])
def test_yaw_quaternion_round_trip(psi):
    q = cv.yaw_to_quaternion(psi)
    assert abs(wrap_angle_array(cv.quaternion_to_yaw(*q) - psi)) < 1e-12


def test_odometry_round_trip_with_covariance():
    eta = np.array([1.0, -2.0, 5.5, 0.3])
    nu = np.array([0.1, -0.2, 0.05, 0.01])
    P = np.diag(np.arange(1, 9) * 0.01)
    t, eta2, nu2, P2 = cv.odometry_from_msg(cv.odometry_to_msg(12.34, eta, nu, P))
    assert t == pytest.approx(12.34)
    np.testing.assert_allclose(eta2, eta, atol=1e-12)
    np.testing.assert_allclose(nu2, nu, atol=1e-12)
    np.testing.assert_allclose(P2, P, atol=1e-12)


def test_sensors_round_trip():
    t, v, R = cv.dvl_from_msg(cv.dvl_to_msg(1.0, [0.1, 0.2, 0.3], 0.01))
    np.testing.assert_allclose(v, [0.1, 0.2, 0.3])
    assert R[0, 0] == pytest.approx(1e-4)
    t, p, R = cv.usbl_from_msg(cv.usbl_to_msg(1.0, [3.0, 4.0, 5.0], 0.15, 0.3))
    np.testing.assert_allclose(p, [3, 4, 5])
    assert R[1, 1] == pytest.approx(0.0225) and R[2, 2] == pytest.approx(0.09)
    t, d, var = cv.pressure_from_msg(cv.pressure_to_msg(1.0, 7.5, 0.02))
    assert d == pytest.approx(7.5) and var == pytest.approx(0.0004)
    t, psi, var = cv.compass_from_msg(cv.compass_to_msg(1.0, -3.0, math.radians(0.5)))
    assert psi == pytest.approx(-3.0) and var == pytest.approx(math.radians(0.5) ** 2)


def test_thruster_command_validation():
    m = cv.thruster_command_to_msg(2.0, [0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    t, u = cv.thruster_command_from_msg(m)
    np.testing.assert_allclose(u, [0.1, -0.2, 0.3, -0.4, 0.5, -0.6])
    m.name = list(reversed(m.name))  # names define the order
    _, u2 = cv.thruster_command_from_msg(m)
    np.testing.assert_allclose(u2, u[::-1])
    for bad in ([0.0] * 5, [float('nan')] + [0.0] * 5, [1.5] + [0.0] * 5):
        with pytest.raises(cv.MessageError):
            cv.thruster_command_from_msg(cv.thruster_command_to_msg(0.0, bad))


def test_bad_messages_rejected_with_reason():
    m = cv.dvl_to_msg(1.0, [float('nan'), 0, 0], 0.01)
    with pytest.raises(cv.MessageError, match='non-finite'):
        cv.dvl_from_msg(m)
    sp = cv.setpoint_to_msg(0.0, [1, 2, 3, 0])
    sp.pose.orientation.w = 0.0
    with pytest.raises(cv.MessageError, match='zero norm'):
        cv.setpoint_from_msg(sp)
    sp = cv.setpoint_to_msg(0.0, [1, 2, 3, 0])
    sp.header.frame_id = 'map'
    with pytest.raises(cv.MessageError, match='frame_id'):
        cv.setpoint_from_msg(sp)
    with pytest.raises(cv.MessageError):
        cv.setpoint_from_param([1.0, 2.0, float('inf'), 0.0])
    with pytest.raises(cv.MessageError):
        cv.setpoint_from_param([1.0, 2.0])
    w = cv.wrench_to_msg(0.0, [1, 2, 3, 4])
    w.wrench.force.y = float('inf')
    with pytest.raises(cv.MessageError):
        cv.wrench_from_msg(w)


SETPOINT_BAD = [
    ([0.0, 0.0, 5.0, 1e30], 'beyond \\+-360 deg'),
    ([0.0, 0.0, 5.0, -361.0], 'beyond \\+-360 deg'),
    ([0.0, 0.0, 5.0, float('nan')], 'non-finite'),
    ([float('inf'), 0.0, 5.0, 0.0], 'non-finite'),
    ([1e30, 0.0, 5.0, 0.0], 'hard limit'),
    ([0.0, -2e4, 5.0, 0.0], 'hard limit'),
    ([1.0, 2.0], 'needs 4 values'),
    (['a', 0.0, 5.0, 0.0], 'numbers'),
]


@pytest.mark.parametrize('values,why', SETPOINT_BAD)
def test_setpoint_param_check_rejects_with_reason(values, why):
    with pytest.raises(cv.MessageError, match=why):
        cv.setpoint_from_param(values)


def test_setpoint_check_limits_workspace_and_wrap():
    """The one setpoint check: the limits are inclusive, the workspace applies when given and
    the yaw comes back wrapped to (-pi, pi]."""
    for yaw in (360.0, -360.0, 359.0, 190.0, -180.0):
        eta = cv.setpoint_from_param([1.0, 2.0, 3.0, yaw])
        assert -math.pi < eta[3] <= math.pi
        assert eta[3] == pytest.approx(wrap_angle_array(math.radians(yaw)), abs=1e-12)
    lim = cv.SETPOINT_POSITION_LIMIT_M
    assert cv.validate_setpoint([lim, -lim, lim, 0.0])[0] == lim
    ws = ([-50.0, -50.0, 0.0], [50.0, 50.0, 100.0])
    with pytest.raises(cv.MessageError, match='outside the workspace'):
        cv.setpoint_from_param([0.0, 0.0, -1.0, 0.0], *ws)
    with pytest.raises(cv.MessageError, match='outside the workspace'):
        cv.validate_setpoint([60.0, 0.0, 5.0, 0.0], *ws)
    assert cv.validate_setpoint([50.0, -50.0, 0.0, 0.0], *ws)[0] == 50.0
    with pytest.raises(cv.MessageError, match='beyond'):
        cv.validate_setpoint([0.0, 0.0, 5.0, math.radians(400.0)])


def test_setpoint_msg_check():
    """The topic path: finite position, a quaternion of norm 1 within QUATERNION_NORM_TOL
    (normalized), the workspace when given."""
    ws = ([-50.0, -50.0, 0.0], [50.0, 50.0, 100.0])
    sp = cv.setpoint_to_msg(0.0, [1.0, 2.0, 3.0, 0.5])
    np.testing.assert_allclose(cv.setpoint_from_msg(sp, *ws), [1.0, 2.0, 3.0, 0.5])
    o = sp.pose.orientation
    o.z, o.w = o.z * 1.04, o.w * 1.04  # near 1: normalized
    assert cv.setpoint_from_msg(sp)[3] == pytest.approx(0.5)
    for scale, why in ((1.2, 'not normalized'), (1e30, 'not normalized'), (0.0, 'zero norm')):
        m = cv.setpoint_to_msg(0.0, [1.0, 2.0, 3.0, 0.5])
        m.pose.orientation.z *= scale
        m.pose.orientation.w *= scale
        with pytest.raises(cv.MessageError, match=why):
            cv.setpoint_from_msg(m)
    m = cv.setpoint_to_msg(0.0, [1.0, 2.0, 3.0, 0.5])
    m.pose.orientation.x = float('nan')
    with pytest.raises(cv.MessageError, match='non-finite'):
        cv.setpoint_from_msg(m)
    with pytest.raises(cv.MessageError, match='outside the workspace'):
        cv.setpoint_from_msg(cv.setpoint_to_msg(0.0, [1e3, 0.0, 5.0, 0.0]), *ws)
    with pytest.raises(cv.MessageError, match='hard limit'):
        cv.setpoint_from_msg(cv.setpoint_to_msg(0.0, [1e9, 0.0, 5.0, 0.0]))


def test_estimates_and_state_labelled():
    d = cv.estimates_from_msg(cv.estimates_to_msg(np.arange(15.0)))
    assert list(d) == list(c.PSI_LABELS) and d['tau_cE'] == 14.0
    st = cv.dp_state_from_msg(cv.dp_state_to_msg(0, 'dp', {'setpoint_n': 1.5, 'controller': 'x'}))
    assert st['mode'] == 'dp' and st['setpoint_n'] == 1.5 and st['controller'] == 'x'


def test_vehicle_file_matches_appendix_a():
    v = load_vehicle()
    np.testing.assert_allclose(v.B, appendix_a_B(), atol=1e-12)
    np.testing.assert_allclose(
        v.psi_true(), [144, 162, 450, 18.2, 250, 200, 175, 15, 350, 350, 400, 75, 98.1, 50, 50]
    )
    np.testing.assert_allclose(
        v.normalized_to_thrust([1, -1, 0.5, -0.5, 0, 0]), [117, -95, 58.5, -47.5, 0, 0]
    )


def test_dvl_full_covariance_round_trip():
    R = np.array([[1e-4, 2e-5, 0.0], [2e-5, 2e-4, 1e-5], [0.0, 1e-5, 3e-4]])
    m = cv.dvl_to_msg(1.5, [0.1, -0.2, 0.03], 0.0, cov3=R)
    t, v, R2 = cv.dvl_from_msg(m)
    assert t == pytest.approx(1.5)
    np.testing.assert_allclose(v, [0.1, -0.2, 0.03])
    np.testing.assert_array_equal(R2, R)
    full = np.asarray(m.twist.covariance).reshape(6, 6)
    assert np.all(np.diag(full)[3:] == cv.UNMEASURED_VARIANCE)


def test_throttle_per_key():
    from rov_msgs_py.node_utils import Throttle

    now = [0.0]
    th = Throttle(2.0, clock=lambda: now[0])
    assert th.ok('usbl') and not th.ok('usbl') and not th.ok('usbl')
    assert th.ok('dvl'), 'another key is not hidden by the first'
    assert th.ok(('usbl', 'gate')) and not th.ok(('usbl', 'gate'))
    now[0] = 2.5
    assert th.ok('usbl') and th.note('usbl') == ' (2 similar lines suppressed)'
    assert th.note('dvl') == ''


def test_dp_state_carries_the_wrench_and_every_key():
    """The controller's wrench_* keys reach the operator (the --trace tau_* columns were NaN
    because dp_state_to_msg dropped every key outside DP_STATE_KEYS); unknown keys pass too."""
    v = dict(
        time=12.5,
        wrench_x=-51.25,
        wrench_y=3.5,
        wrench_z=123.0,
        wrench_n=0.0625,
        anti_windup_dofs=5,
        some_future_key=2.0,
    )
    st = cv.dp_state_from_msg(cv.dp_state_to_msg(0, 'dp', v))
    keys = ('wrench_x', 'wrench_y', 'wrench_z', 'wrench_n', 'anti_windup_dofs')
    for k in keys + ('some_future_key',):
        assert st[k] == pytest.approx(float(v[k]), abs=1e-6), k
    assert set(keys) <= set(cv.DP_STATE_KEYS)


def test_position_alarm_from_the_ekf_diagnostics_into_dp_state():
    """The controller reads the EKF's alarm off /diagnostics (its own status by name only) and
    forwards it into dp/state."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    def status(name, alarm, reason=''):
        st = DiagnosticStatus(name=name)
        st.values = [KeyValue(key='position_alarm', value=str(alarm))]
        st.values.append(KeyValue(key='position_alarm_reason', value=reason))
        return st

    arr = DiagnosticArray()
    arr.status = [status('/other/ekf', True, 'not ours'), status('/rov/ekf', True, 'USBL rejected')]
    assert cv.position_alarm_from_diagnostics(arr, '/rov/ekf') == (True, 'USBL rejected')
    arr.status = [status('/rov/ekf', False)]
    assert cv.position_alarm_from_diagnostics(arr, '/rov/ekf') == (False, '')
    arr.status = [DiagnosticStatus(name='/rov/ekf'), status('bridge/usbl', True)]
    assert cv.position_alarm_from_diagnostics(arr, '/rov/ekf') is None
    v = dict(time=1.0, position_alarm=1, position_alarm_reason='USBL rejected: 3 fixes')
    st = cv.dp_state_from_msg(cv.dp_state_to_msg(1, 'dp', v))
    assert st['position_alarm'] == 1.0 and st['position_alarm_reason'] == v['position_alarm_reason']
    assert {'position_alarm', 'position_alarm_reason'} <= set(cv.DP_STATE_KEYS)
