"""The net modes of DpSupervisor (net_follow, net_survey) and the keep-out, without ROS: the
paper's 4-DOF plant of test_dp_supervisor_modes.Loop, the net a cylinder of radius NET_R
inside the site's 25 m cage (a net pushed in by the current), seen through synthetic
NetEstimates of its exact local plane."""

import math

import numpy as np
from test_dp_supervisor_modes import Loop, _logs, _states
from test_net_follow import cyl_estimate

from rov_dp_controller import supervisor as sv

NET_R = 23.0


class NetLoop(Loop):
    """Loop with a net estimate every 5th step (10 Hz) from the true pose; ``lock(t)``."""

    def __init__(self, lock=lambda t: True, radius=NET_R, **kw):
        self.lock, self.radius, self._k = lock, radius, 0
        super().__init__(**kw)

    def step(self):
        if self._k % 5 == 0:
            est = cyl_estimate(self.plant.eta, self.t, self.lock(self.t), self.radius)
            self.events += self.sup.on_net(est)
        self._k += 1
        super().step()


def _net_engaged(**kw):
    lp = NetLoop(eta0=(19.0, 0.0, 5.0, 0.0), **kw)
    assert lp.call('enable', True)[0]
    return lp.run(5.0)


def _dist(eta, radius=NET_R):
    return radius - np.hypot(eta[:, 0], eta[:, 1])


def _rel_deg(eta):
    az = np.arctan2(eta[:, 1], eta[:, 0])
    return np.degrees((az - eta[:, 3] + math.pi) % (2 * math.pi) - math.pi)


def test_net_follow_holds_the_distance_faces_the_net_and_traverses():
    lp = _net_engaged()
    ok, msg = lp.call('set_mode', 'net_follow')
    assert ok, msg
    assert lp.sup.mode == 'net_follow' and lp.sup.enabled
    i0 = len(lp.log)
    lp.run(150.0)
    t, eta, nu, _tau = lp.since(i0)
    late = t >= t[0] + 60.0
    d = _dist(eta[late])
    assert np.sqrt(np.mean((d - 1.5) ** 2)) < 0.05
    assert np.sqrt(np.mean(_rel_deg(eta[late]) ** 2)) < 2.0
    c, s = np.cos(eta[late, 3]), np.sin(eta[late, 3])
    vn, ve = c * nu[late, 0] - s * nu[late, 1], s * nu[late, 0] + c * nu[late, 1]
    assert abs(np.mean(np.hypot(vn, ve)) - 0.2) < 0.02
    assert np.arctan2(eta[-1, 1], eta[-1, 0]) > 0.3  # right: increasing azimuth
    st = _states(lp.events)[-1][3]
    assert st['net_state'] == 'follow' and st['net_lock'] == 1
    assert abs(st['net_distance_m'] - 1.5) < 0.1


def test_net_modes_need_a_lock():
    lp = NetLoop(lock=lambda t: False, eta0=(19.0, 0.0, 5.0, 0.0))
    lp.call('enable', True)
    lp.run(1.0)
    ok, msg = lp.call('set_mode', 'net_follow')
    assert not ok and 'no net lock' in msg
    assert lp.sup.mode == 'dp'
    why = lp.sup.check_mode_param(lp.now(), dict(lp.sup.params, mode='net_survey'))
    assert why and 'no net lock' in why


def test_lost_lock_backs_off_holds_and_resumes():
    lost = (60.0, 70.0)
    lp = _net_engaged(lock=lambda t: not (lost[0] <= t < lost[1]))
    assert lp.call('set_mode', 'net_follow')[0]
    i0 = len(lp.log)
    lp.run(110.0)
    t, eta, _nu, _tau = lp.since(i0)
    d = _dist(eta)
    in_loss = (t >= lost[0]) & (t < lost[1])
    assert np.min(d[t > 20.0]) > 1.3
    assert d[in_loss][-1] > 2.0  # backed off
    assert abs(d[-1] - 1.5) < 0.1  # resumed
    logs = _logs(lp.events)
    assert any('net lock lost' in x for x in logs) and any('resumes' in x for x in logs)


def test_keep_out_refuses_setpoints_and_limits_the_stick():
    lp = _net_engaged()
    assert lp.call('set_mode', 'net_follow')[0]
    lp.run(40.0)
    # a setpoint 0.5 m from the net (inside the cage's radius - margin): refused
    ev = lp.sup.on_setpoint(np.array([22.4, 1.0, 5.0, 0.0]))
    assert any('keep-out' in x for x in _logs(ev, 'warn'))
    assert lp.sup.mode == 'net_follow'
    ok, msg = lp.call('goto', [22.6, 0.5, 5.0, 0.0])
    assert not ok and 'keep-out' in msg
    # full surge toward the net for 20 s: the distance stops at the keep-out + buffer
    lp.stick = [1.0, 0.0, 0.0, 0.0]
    i0 = len(lp.log)
    lp.run(20.0)
    lp.stick = None
    _t, eta, _nu, _tau = lp.since(i0)
    assert np.min(_dist(eta)) > 1.0
    assert lp.sup.net.distance_ref == 1.2
    assert any('limited' in x for x in _logs(lp.events, 'warn'))
    # assisted: a stick toward the net fades before the keep-out, with its reason
    assert lp.call('set_mode', 'assisted')[0]
    lp.stick = [1.0, 0.0, 0.0, 0.0]
    i0 = len(lp.log)
    lp.run(25.0)
    _t, eta, _nu, _tau = lp.since(i0)
    assert np.min(_dist(eta)) > 1.0
    assert any('stick toward the net limited' in x for x in _logs(lp.events, 'warn'))


def test_net_survey_flies_its_rows():
    lp = _net_engaged(
        net_sector_azimuth_deg=[0.0, 10.0], net_sector_depth_m=[4.0, 6.0], net_speed=0.3
    )
    ok, msg = lp.call('set_mode', 'net_survey')
    assert ok and '2 rows' in msg
    lp.run(200.0)
    st = _states(lp.events)[-1][3]
    assert st['net_state'] == 'done' and st['net_rows'] == 2
    eta = lp.plant.eta
    assert abs(eta[2] - 5.5) < 0.05
    assert abs(math.degrees(math.atan2(eta[1], eta[0]))) < 1.0
    assert abs(_dist(eta[None, :])[0] - 1.5) < 0.1


def test_no_net_input_changes_nothing():
    """Without a net estimate the keep-out checks nothing and dp/state has no net fields."""
    lp = Loop()
    assert lp.call('enable', True)[0]
    lp.run(2.0)
    st = _states(lp.events)[-1][3]
    assert not any(k.startswith('net_') for k in st)
    assert lp.sup.keep_out.plane is None
    assert sv.MODES['net_follow'].kind == 'net'
