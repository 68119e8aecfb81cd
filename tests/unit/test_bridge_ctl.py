"""rov_bringup.bridgectl's pure helpers: the discovery range of a run (scripts/run
--discovery-range) and the time of the bridge status line."""

import time

import pytest

from rov_bringup.bridgectl import USER_RANGE_VAR, clock_label, discovery_range

RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


@pytest.mark.parametrize(
    'option, vehicle, environ, want',
    [
        # the defaults: one machine for the sim, the subnet for a vehicle with a topside
        (None, 'sim', {}, ('LOCALHOST', 'default of --vehicle sim')),
        (None, 'bridge', {}, ('SUBNET', 'default of --vehicle bridge')),
        # scripts/_bootstrap.sh found no variable of the caller's ('') and set LOCALHOST itself
        (None, 'bridge', {USER_RANGE_VAR: '', RANGE: 'LOCALHOST'}, ('SUBNET', None)),
        # the caller's own variable wins over the default, through the bootstrap or without it
        (None, 'bridge', {USER_RANGE_VAR: 'LOCALHOST', RANGE: 'LOCALHOST'}, ('LOCALHOST', None)),
        (None, 'bridge', {RANGE: 'LOCALHOST'}, ('LOCALHOST', 'environment')),
        (None, 'sim', {USER_RANGE_VAR: 'SUBNET', RANGE: 'SUBNET'}, ('SUBNET', 'environment')),
        # the option wins over both
        ('subnet', 'sim', {RANGE: 'LOCALHOST'}, ('SUBNET', '--discovery-range')),
        ('localhost', 'bridge', {}, ('LOCALHOST', '--discovery-range')),
    ],
)
def test_discovery_range(option, vehicle, environ, want):
    value, source = discovery_range(option, vehicle, environ)
    assert value == want[0]
    if want[1] is not None:
        assert source == want[1]


def test_clock_label_is_a_clock_time_not_epoch_seconds():
    t = time.mktime((2026, 12, 22, 14, 2, 31, 0, 0, -1)) + 0.7  # local time 14:02:31.7
    assert clock_label(t, 125.4) == '14:02:31 +  125s'
    assert clock_label(None, 3.0) == '--:--:-- +    3s'
    assert str(int(t)) not in clock_label(t, 0.0)


def test_status_line_shows_the_clock_on_system_time():
    """rovctl status / watch in a bridge run: the dp/state time is system time, shown as the
    clock time, not epoch seconds; on sim time the sim seconds."""
    import time

    from rov_bringup.operator_node import status_line

    t = 1797909757.7
    line = status_line({'time': t, 'mode': 'dp'})
    assert line.startswith('t=' + time.strftime('%H:%M:%S', time.localtime(t)) + ' mode=dp')
    assert '1797909757' not in line
    assert status_line({'time': 40.0, 'mode': 'dp'}).startswith('t=    40.0s mode=dp')
