"""Every node's health on /diagnostics: the pure level / message decisions."""

from rov_dp_controller.health import allocator_health, controller_health
from rov_msgs_py.health import ERROR, OK, WARN, Health, kv
from rov_sim.health import sim_health


def _ctl(**kw):
    args = dict(
        mode='dp',
        enabled=True,
        law='adaptive-backstepping',
        odom_age_s=0.02,
        odom_timeout_s=0.5,
        position_alarm=False,
        position_alarm_reason='',
        adaptation_held=False,
        thruster_health='healthy',
        has_setpoint=True,
    )
    args.update(kw)
    return controller_health(**args)


def test_controller_health():
    h = _ctl()
    assert h.level == OK and h.message == 'DP holding' and h.values['mode'] == 'dp'
    assert _ctl(mode='off', enabled=False, odom_age_s=None).message == 'DP off'
    assert _ctl(mode='stale').level == ERROR
    assert _ctl(position_alarm=True, position_alarm_reason='usbl jump').level == WARN
    h = _ctl(adaptation_held=True, thruster_health='thruster_3 dead')
    assert h.level == WARN and 'adaptation held' in h.message and 'thruster_3' in h.message
    assert _ctl(has_setpoint=False).level == ERROR


def test_allocator_health():
    ok = allocator_health(True, True, True, 0.02, 0.4, 0, 'healthy', 0.3)
    assert ok.level == OK and ok.message == 'armed' and ok.values['max_abs_command'] == '0.3'
    assert allocator_health(False, False, False, None, 0.4, 0, 'healthy', 0.0).level == OK
    assert 'disarmed' in allocator_health(False, False, False, None, 0.4, 0, 'healthy', 0).message
    assert allocator_health(True, True, False, 0.6, 0.4, 0, 'healthy', 0.0).level == WARN
    assert allocator_health(True, False, False, 9.0, 0.4, 0, 'healthy', 0.0).level == OK
    assert allocator_health(True, True, True, 0.02, 0.4, 0, 'thruster_1 dead', 0.1).level == WARN


def test_sim_health():
    h = sim_health(True, False, 12.0, 600, 0, 0, 0, 0, 0, 'paper4dof')
    assert h.level == OK and h.message == 'running' and h.values['frames'] == '600'
    assert sim_health(False, True, 0.0, 0, 0, 0, 0, 0, 0, '6dof').message == 'paused'
    assert sim_health(True, False, 1.0, 50, 0, 0, 0, 0, 2, '6dof').level == WARN


def test_worse_keeps_the_worst_and_kv_formats():
    h = Health().worse(WARN, 'a').worse(WARN, 'b').worse(OK, 'c')
    assert h.level == WARN and h.message == 'a; b'
    assert h.worse(ERROR, 'x').message == 'x'
    assert kv(a=True, b=0.123456, c=3, d='s') == {'a': 'True', 'b': '0.1235', 'c': '3', 'd': 's'}
