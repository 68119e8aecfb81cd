"""Run-time parameter validation through the remote SetParameters / SetParametersAtomically
services (what `ros2 param set` calls): a bad value is rejected with a reason, logged, and the
old value stays with its effect; a good one applies. Cross-parameter checks (psi_lo < psi_hi,
workspace_min < workspace_max) see the staged full set."""

import re

import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from rov_bringup import mission, suite
from rov_bringup.rovctl import call_service
from rov_msgs_py import contract as c


@pytest.fixture(scope='module')
def graph():
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(
        sc, suite.scenario_overrides(sc, noise='none', speed=0.0), with_operator=False
    )
    probe = Node('param_probe')
    probe.rosout = []  # every /rosout record, to check the rejection log lines
    probe.create_subscription(
        Log,
        '/rosout',
        probe.rosout.append,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    s.executor.add_node(probe)
    yield s, probe
    probe.destroy_node()
    s.close()


def _call(s, probe, srv_type, service, request):
    """One service call from the probe (a client of its own); -> the response."""
    cli = probe.create_client(srv_type, service)
    try:
        res, err = call_service(probe, s.executor, cli, request, 10.0)
    finally:
        probe.destroy_client(cli)
    assert err is None, err
    return res


def _set(s, probe, node, name, value):
    msg = Parameter(name, value=value).to_parameter_msg()
    req = SetParameters.Request(parameters=[msg])
    return _call(s, probe, SetParameters, f'{node}/set_parameters', req).results[0]


def _set_atomically(s, probe, node, values: dict):
    msgs = [Parameter(n, value=v).to_parameter_msg() for n, v in values.items()]
    req = SetParametersAtomically.Request(parameters=msgs)
    return _call(s, probe, SetParametersAtomically, f'{node}/set_parameters_atomically', req).result


def _get(s, probe, node, name):
    req = GetParameters.Request(names=[name])
    res = _call(s, probe, GetParameters, f'{node}/get_parameters', req)
    return Parameter.from_parameter_msg(
        type('P', (), {'name': name, 'value': res.values[0]})()
    ).value


BAD = [
    (c.NODE_CONTROLLER, 'K1', [-1.0, 0.5, 0.5, 10.0], 'below the minimum'),
    (c.NODE_CONTROLLER, 'K2', [30.0, 30.0], 'needs 4 values'),
    (c.NODE_CONTROLLER, 'gamma', [float('nan')] * 15, 'finite'),
    (c.NODE_CONTROLLER, 'controller', 'pid-from-the-internet', 'one of'),
    (c.NODE_CONTROLLER, 'setpoint', [0.0, 0.0, -3.0, 0.0], 'workspace|outside|below'),
    (c.NODE_CONTROLLER, 'odom_timeout_s', 0.0, 'out of range|below'),
    (c.NODE_ALLOCATOR, 'slew_rate', -1.5, 'out of range|below'),
    (c.NODE_ALLOCATOR, 'watchdog_timeout_s', 1e9, 'out of range|above'),
    (c.NODE_EKF, 'publish_rate_hz', 0.0, 'out of range|below'),
    (c.NODE_EKF, 'usbl.gate', -4.0, 'out of range|below'),
    (c.NODE_EKF, 'dvl.sigma', [0.1, 0.0, 0.1], 'all components'),
    (c.NODE_EKF, 'compass.fuse', [False], 'at least one'),
    (c.NODE_SIM, 'dt', 0.02, 'read-only'),
    (c.NODE_SIM, 'current_force_ned', [1.0, 2.0], 'needs 4 values'),
    (c.NODE_SIM, 'speed', -1.0, 'out of range|below'),
]


@pytest.mark.parametrize('node,name,value,why', BAD, ids=[f'{b[0]}.{b[1]}' for b in BAD])
def test_bad_value_rejected_with_reason_old_kept(graph, node, name, value, why):
    s, probe = graph
    before = _get(s, probe, node, name)
    r = _set(s, probe, node, name, value)
    assert not r.successful
    assert r.reason and re.search(why, r.reason), r.reason
    after = _get(s, probe, node, name)
    assert (
        (list(after) == list(before))
        if isinstance(before, (list, tuple)) or hasattr(before, 'tolist')
        else after == before
    )


def test_good_values_apply(graph):
    s, probe = graph
    assert _set(s, probe, c.NODE_CONTROLLER, 'setpoint', [1.0, 2.0, 6.0, 30.0]).successful
    assert list(_get(s, probe, c.NODE_CONTROLLER, 'setpoint')) == [1.0, 2.0, 6.0, 30.0]
    assert _set(s, probe, c.NODE_SIM, 'current_force_ned', [20.0, -10.0, 0.0, 0.0]).successful
    assert list(s.nodes[c.NODE_SIM].plant.tau_c_ned) == [20.0, -10.0, 0.0, 0.0]
    assert _set(s, probe, c.NODE_ALLOCATOR, 'slew_rate', 1.0).successful


def _warned(s, probe, node, text, since, timeout=5.0) -> bool:
    """A WARN record of `node` containing `text` on /rosout after record number `since`."""

    def found():
        return any(
            m.level == Log.WARN and m.name.endswith(f'.{node}') and text in m.msg
            for m in probe.rosout[since:]
        )

    return s.spin_until(found, timeout)


def _rejected(s, probe, node, name, value) -> str:
    """Set `name` to `value`, which must be rejected and the rejection logged; -> the reason."""
    mark = len(probe.rosout)
    r = _set(s, probe, node, name, value)
    assert not r.successful, (node, name)
    assert _warned(s, probe, node, f'rejected parameter: {r.reason}', mark), (node, name)
    return r.reason


def test_atomic_set_rejected_second_leaves_first_value_and_effect(graph):
    """The first parameter alone is fine; the second is rejected (ParamSet validation, not a
    descriptor range): nothing is applied, neither the first value nor its effect."""
    s, probe = graph
    ctrl = s.nodes[c.NODE_CONTROLLER]
    sp_before = list(_get(s, probe, c.NODE_CONTROLLER, 'setpoint'))
    eta_r_before = None if ctrl.sup.eta_r is None else ctrl.sup.eta_r.copy()
    ws_max_before = list(_get(s, probe, c.NODE_CONTROLLER, 'workspace_max'))
    new_sp = [3.0, -4.0, 7.0, 45.0]
    assert new_sp != sp_before
    r = _set_atomically(
        s, probe, c.NODE_CONTROLLER, {'setpoint': new_sp, 'workspace_max': [-60.0, 50.0, 100.0]}
    )
    assert not r.successful and 'workspace_min must be below workspace_max' in r.reason, r.reason
    assert list(_get(s, probe, c.NODE_CONTROLLER, 'setpoint')) == sp_before
    assert list(_get(s, probe, c.NODE_CONTROLLER, 'workspace_max')) == ws_max_before
    assert ctrl.params['setpoint'] == sp_before  # ParamSet's copy
    if eta_r_before is None:
        assert ctrl.sup.eta_r is None
    else:
        assert np.array_equal(ctrl.sup.eta_r, eta_r_before)  # the effect: the target

    # the EKF: a valid gate, then a sigma override with a zero component (all or none)
    ekf = s.nodes[c.NODE_EKF]
    gate_before = ekf.ekf.gates['usbl']
    param_before = _get(s, probe, c.NODE_EKF, 'usbl.gate')
    r = _set_atomically(s, probe, c.NODE_EKF, {'usbl.gate': 5.0, 'dvl.sigma': [0.1, 0.0, 0.1]})
    assert not r.successful and 'dvl.sigma' in r.reason, r.reason
    assert _get(s, probe, c.NODE_EKF, 'usbl.gate') == param_before
    assert ekf.ekf.gates['usbl'] == gate_before != 5.0  # the effect: the gate

    # the same pair, both valid, applies both
    r = _set_atomically(s, probe, c.NODE_EKF, {'usbl.gate': 5.0, 'dvl.sigma': [0.1, 0.1, 0.1]})
    assert r.successful, r.reason
    assert ekf.ekf.gates['usbl'] == 5.0 and ekf.ekf.sensor_cfg['dvl'].sigma == (0.1, 0.1, 0.1)
    assert _set_atomically(
        s, probe, c.NODE_EKF, {'usbl.gate': param_before, 'dvl.sigma': [0.0, 0.0, 0.0]}
    ).successful
    assert ekf.ekf.gates['usbl'] == gate_before and ekf.ekf.sensor_cfg['dvl'].sigma is None


def test_atomic_set_is_checked_as_a_whole(graph):
    """A setpoint outside the current workspace is accepted together with the workspace that
    contains it (the cross check sees the staged full set), and applied."""
    s, probe = graph
    ctrl = s.nodes[c.NODE_CONTROLLER]
    ws_max = list(_get(s, probe, c.NODE_CONTROLLER, 'workspace_max'))
    # a workspace inside the site's cage (radius 25 - margin 2), so that the far setpoint is
    # refused by the workspace alone
    small = [10.0] + ws_max[1:]
    assert _set(s, probe, c.NODE_CONTROLLER, 'workspace_max', small).successful
    far = [15.0, 0.0, 5.0, 0.0]
    r = _set(s, probe, c.NODE_CONTROLLER, 'setpoint', far)
    assert not r.successful and 'outside the workspace' in r.reason, r.reason
    wider = [20.0] + ws_max[1:]
    r = _set_atomically(s, probe, c.NODE_CONTROLLER, {'setpoint': far, 'workspace_max': wider})
    assert r.successful, r.reason
    assert ctrl.sup.eta_r[0] == far[0] and ctrl.params['workspace_max'] == wider
    # the workspace cannot shrink away from the active setpoint
    r = _set(s, probe, c.NODE_CONTROLLER, 'workspace_max', small)
    assert not r.successful and 'outside the workspace' in r.reason, r.reason
    back = [0.0, 0.0, 5.0, 0.0]
    assert _set_atomically(
        s, probe, c.NODE_CONTROLLER, {'setpoint': back, 'workspace_max': ws_max}
    ).successful
    assert ctrl.params['workspace_max'] == ws_max and ctrl.sup.eta_r[0] == 0.0


def test_psi_bounds_cross_check_rejects_with_reason_and_logs(graph):
    s, probe = graph
    law = s.nodes[c.NODE_CONTROLLER].sup.law
    lo = list(_get(s, probe, c.NODE_CONTROLLER, 'psi_lo'))
    hi = list(_get(s, probe, c.NODE_CONTROLLER, 'psi_hi'))
    assert np.array_equal(law.psi_lo, lo) and np.array_equal(law.psi_hi, hi)

    bad_lo = list(lo)
    bad_lo[0] = hi[0] + 1.0  # psi_lo above psi_hi
    why = _rejected(s, probe, c.NODE_CONTROLLER, 'psi_lo', bad_lo)
    assert 'psi_lo must be below psi_hi' in why and 'index [0]' in why, why

    bad_hi = list(hi)
    bad_hi[3] = lo[3] - 0.1  # psi_hi below psi_lo
    why = _rejected(s, probe, c.NODE_CONTROLLER, 'psi_hi', bad_hi)
    assert 'psi_lo must be below psi_hi' in why and 'index [3]' in why, why

    bad_eq = list(hi)
    bad_eq[14] = lo[14]  # equal bounds: no room for the estimate
    assert not _set(s, probe, c.NODE_CONTROLLER, 'psi_hi', bad_eq).successful

    assert list(_get(s, probe, c.NODE_CONTROLLER, 'psi_lo')) == lo
    assert list(_get(s, probe, c.NODE_CONTROLLER, 'psi_hi')) == hi
    assert np.array_equal(law.psi_lo, lo) and np.array_equal(law.psi_hi, hi)  # no effect

    # a consistent change applies to the law
    wider = list(hi)
    wider[0] = hi[0] + 500.0
    assert _set(s, probe, c.NODE_CONTROLLER, 'psi_hi', wider).successful
    assert law.psi_hi[0] == wider[0]
    assert _set(s, probe, c.NODE_CONTROLLER, 'psi_hi', hi).successful
    assert np.array_equal(law.psi_hi, hi)


def test_descriptor_rejections_are_logged_too(graph):
    """rclpy rejects read-only, wrongly typed and out-of-range values from the descriptors before
    ParamSet's validation runs; those rejections are logged with the returned reason as well."""
    s, probe = graph
    for node, name, value, why in (
        (c.NODE_EKF, 'publish_rate_hz', 0.0, 'out of range'),
        (c.NODE_SIM, 'dt', 0.0123, 'read-only'),
        (c.NODE_ALLOCATOR, 'slew_rate', 'fast', 'type'),
    ):
        reason = _rejected(s, probe, node, name, value)
        assert why in reason, reason


GAIN_ABOVE_MAX = [
    ('K1', [0.5, 0.5, 1.0, 1e6]),
    ('K2', [1e12, 30.0, 90.0, 0.5]),
    ('gamma', [1e12] * 15),
    ('K_I', [1e5, 50.0, 20.0, 50.0]),
    ('Kp', [1e5] * 4),
    ('Kd', [1e5] * 4),
    ('gamma_ext', [1e5, 10.0, 10.0]),
    ('smc_gain_rate', [1e7] * 4),
    ('smc_gain_max', [1e5] * 4),
    ('smc_boundary', [100.0] * 4),
    ('composite_gain', 1e4),
    ('psi_hi', [1e6] * 15),
    ('max_wrench', [1e6] * 4),
    ('workspace_max', [1e5, 50.0, 100.0]),
]


def test_absurd_gains_rejected_logged_and_without_effect(graph):
    """Every gain parameter has an upper bound (controller_node K1_MAX ...): a value above it
    is rejected with the reason logged and returned, and the law keeps its gains."""
    s, probe = graph
    law = s.nodes[c.NODE_CONTROLLER].sup.law
    K1, G = law.K1.copy(), law.Gamma.copy()
    for name, value in GAIN_ABOVE_MAX:
        before = _get(s, probe, c.NODE_CONTROLLER, name)
        why = _rejected(s, probe, c.NODE_CONTROLLER, name, value)
        assert re.search('above the maximum|out of range', why), (name, why)
        after = _get(s, probe, c.NODE_CONTROLLER, name)
        assert np.array_equal(np.asarray(after), np.asarray(before)), name
    assert np.array_equal(law.K1, K1) and np.array_equal(law.Gamma, G)
    # the descriptor tells the range (ros2 param describe)
    from rcl_interfaces.srv import DescribeParameters

    req = DescribeParameters.Request(names=['K1', 'gamma', 'composite_gain'])
    ds = _call(s, probe, DescribeParameters, f'{c.NODE_CONTROLLER}/describe_parameters', req)
    k1, gamma, comp = ds.descriptors
    assert '[0.0, 100.0]' in k1.additional_constraints, k1.additional_constraints
    assert '[0.0, 10000.0]' in gamma.additional_constraints, gamma.additional_constraints
    assert comp.floating_point_range and comp.floating_point_range[0].to_value == 1.0e3


def test_every_kind_of_rejection_is_logged(graph):
    """Type, range (descriptor and ParamSet), undeclared, read-only, cross check: each leaves a
    WARN line with its reason in the node's log (/rosout)."""
    s, probe = graph
    for name, value, why in (
        ('K1', 'fast', 'type'),  # type
        ('odom_timeout_s', 1e9, 'out of range'),  # descriptor range (scalar)
        ('gamma', [1e12] * 15, 'above the maximum'),  # ParamSet range (array)
        ('odometry_topic', c.TOPIC_GROUND_TRUTH, 'read-only'),  # read-only
        ('composite_gain', 1.0, 'needs disturbance_model paper'),  # cross check
        ('setpoint', [0.0, 0.0, 5.0, 1e30], 'beyond'),  # setpoint check
    ):
        reason = _rejected(s, probe, c.NODE_CONTROLLER, name, value)
        assert why in reason, (name, reason)
    # undeclared: rclpy's reason does not name it (rclpy 7.1), the log line does
    mark = len(probe.rosout)
    r = _set(s, probe, c.NODE_CONTROLLER, 'no_such_gain', 1.0)
    assert not r.successful and 'undeclared' in r.reason, r.reason
    assert _warned(s, probe, c.NODE_CONTROLLER, 'undeclared parameter(s): no_such_gain', mark)


def test_gain_change_resets_the_estimates_bounds_change_clamps_them(graph):
    """A real change of a gain of the active law resets its states to the prior (the same
    value again does not; reset_estimates_on_gain_change false does not); a change of the
    projection box clamps the estimates into it."""
    s, probe = graph
    ctrl = s.nodes[c.NODE_CONTROLLER]
    law = ctrl.sup.law
    prior = law.Psi_hat_0.copy()
    wound = np.asarray(law.psi_hi, dtype=float) * 0.9

    def wind_up():
        law.Psi_hat = wound.copy()
        law.Theta_hat = np.array([20.0, -150.0, 150.0])
        law.last = object()  # as after a control step

    k1 = list(_get(s, probe, c.NODE_CONTROLLER, 'K1'))
    wind_up()
    assert _set(s, probe, c.NODE_CONTROLLER, 'K1', k1).successful  # the same value
    assert np.array_equal(law.Psi_hat, wound)
    assert _set(s, probe, c.NODE_CONTROLLER, 'K1', [x * 2.0 for x in k1]).successful
    assert np.array_equal(law.Psi_hat, prior) and not np.any(law.Theta_hat)
    wind_up()
    assert _set(s, probe, c.NODE_CONTROLLER, 'reset_estimates_on_gain_change', False).successful
    assert _set(s, probe, c.NODE_CONTROLLER, 'K1', k1).successful
    assert np.array_equal(law.Psi_hat, wound)  # kept: the operator asked for it
    assert _set(s, probe, c.NODE_CONTROLLER, 'reset_estimates_on_gain_change', True).successful
    gamma = list(_get(s, probe, c.NODE_CONTROLLER, 'gamma'))
    assert _set(s, probe, c.NODE_CONTROLLER, 'gamma', [g * 2.0 for g in gamma]).successful
    assert np.array_equal(law.Psi_hat, prior)
    assert _set(s, probe, c.NODE_CONTROLLER, 'gamma', gamma).successful
    assert np.array_equal(law.Psi_hat, prior)

    # a narrower box: the estimates are clamped into it at once
    hi = list(_get(s, probe, c.NODE_CONTROLLER, 'psi_hi'))
    wind_up()
    narrow = [x * 0.5 for x in hi]
    assert _set(s, probe, c.NODE_CONTROLLER, 'psi_hi', narrow).successful
    assert np.all(law.Psi_hat <= np.asarray(narrow)) and np.all(law.Psi_hat >= law.psi_lo)
    assert _set(s, probe, c.NODE_CONTROLLER, 'psi_hi', hi).successful
    ext = list(_get(s, probe, c.NODE_CONTROLLER, 'ext_bound'))
    assert _set(s, probe, c.NODE_CONTROLLER, 'ext_bound', [10.0, 100.0, 100.0]).successful
    assert np.array_equal(law.Theta_hat, [10.0, -100.0, 100.0])
    assert _set(s, probe, c.NODE_CONTROLLER, 'ext_bound', ext).successful
    law.reset()


def test_inconsistent_configured_bounds_stop_the_start(graph):
    """At start-up a configured psi_lo above psi_hi is refused as a pair: the node does not
    start (ParamConfigError names the node, the pair, the values and why); no default in its
    place."""
    from rov_dp_controller.controller_node import ControllerNode
    from rov_dp_controller.laws.adaptive_backstepping import PSI_HI_DEFAULT, PSI_LO_DEFAULT
    from rov_msgs_py.node_utils import ParamConfigError

    bad_lo = list(PSI_LO_DEFAULT)
    bad_lo[2] = PSI_HI_DEFAULT[2] + 1.0
    with pytest.raises(ParamConfigError, match=r'/startup_check/dp_controller: .*psi_lo,psi_hi'):
        # its own namespace and no global arguments: no clash with the suite's controller
        ControllerNode(
            namespace='/startup_check',
            use_global_arguments=False,
            start_parameter_services=False,
            parameter_overrides=[Parameter('psi_lo', value=bad_lo)],
        )


@pytest.mark.parametrize(
    'name, value, reason',
    [
        ('max_wrench', [1.0e6] * 4, 'above the maximum 100000.0'),
        ('K1', 'fast', 'Wrong parameter type|must be'),
        ('odom_timeout_s', 0.0, 'out of range|below'),
    ],
)
def test_a_refused_configured_value_stops_the_start(graph, name, value, reason):
    """A configured value that fails its declaration raises ParamConfigError: one line with
    the node, the parameter, the value and the reason."""
    from rov_dp_controller.controller_node import ControllerNode
    from rov_msgs_py.node_utils import ParamConfigError

    with pytest.raises(ParamConfigError) as e:
        ControllerNode(
            namespace='/startup_check',
            use_global_arguments=False,
            start_parameter_services=False,
            parameter_overrides=[Parameter(name, value=value)],
        )
    line = str(e.value)
    assert '\n' not in line and line.startswith('/startup_check/dp_controller: parameter ' + name)
    assert re.search(reason, line), line


def test_integers_where_doubles_are_declared(graph):
    """K1: [1, 1, 1, 10] as a ROS user writes it: taken as doubles, at start-up and at run
    time (ros2 param set with integers)."""
    from rov_dp_controller.controller_node import ControllerNode

    n = ControllerNode(
        namespace='/startup_check',
        use_global_arguments=False,
        start_parameter_services=False,
        parameter_overrides=[
            Parameter('K1', value=[1, 1, 1, 10]),
            Parameter('engage_brake_s', value=3),
        ],
    )
    try:
        assert n.params['K1'] == [1.0, 1.0, 1.0, 10.0]
        assert all(isinstance(v, float) for v in n.params['K1'])
        assert n.params['engage_brake_s'] == 3.0
        assert n.get_parameter('K1').type_ == Parameter.Type.DOUBLE_ARRAY
    finally:
        n.destroy_node()
    s, probe = graph
    old = list(_get(s, probe, c.NODE_CONTROLLER, 'K2'))
    try:
        r = _set(s, probe, c.NODE_CONTROLLER, 'K2', [30, 30, 90, 1])
        assert r.successful, r.reason
        assert list(_get(s, probe, c.NODE_CONTROLLER, 'K2')) == [30.0, 30.0, 90.0, 1.0]
    finally:
        assert _set(s, probe, c.NODE_CONTROLLER, 'K2', old).successful
