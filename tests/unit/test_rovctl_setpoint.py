"""rovctl setpoint refuses garbage itself: the reason on stderr, exit status 1, no ROS session
(the controller applies the same check, convert.setpoint_from_param, with its workspace)."""

import pytest

from rov_bringup import rovctl


@pytest.mark.parametrize(
    'args,why',
    [
        (['0', '0', '5', '1e30'], 'beyond +-360 deg'),
        (['0', '0', '5', '-400'], 'beyond +-360 deg'),
        (['nan', '0', '5', '0'], 'non-finite'),
        (['0', 'inf', '5', '0'], 'non-finite'),
        (['1e9', '0', '5', '0'], 'hard limit'),
    ],
)
def test_rovctl_setpoint_rejects_with_reason_and_exit_1(capsys, args, why):
    assert rovctl.main(['setpoint', *args]) == 1
    err = capsys.readouterr().err
    assert err.startswith('setpoint rejected: ') and why in err, err


def test_set_setpoint_refuses_before_calling_the_controller():
    # node and executor are not touched for a value the check refuses
    ok, msg = rovctl.set_setpoint(None, None, 0.0, 0.0, 5.0, 1e30)
    assert not ok and msg.startswith('setpoint rejected: ') and '1e+30 deg' in msg, msg
