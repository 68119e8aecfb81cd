"""The modes of rov_dp_controller.supervisor.DpSupervisor without ROS, closed with the paper's
4-DOF plant (rov_sim.dynamics, the commanded wrench applied directly) in a plain loop at 50 Hz:
go-to within its speed limit, dp/hold on a moving vehicle, assisted release without rebound,
manual flying with depth and heading held, bumpless switches, a lawnmower survey's cross-track,
the cage geofence, staleness and the stick timeout, and the dp/state content."""

import math

import numpy as np
import pytest

from rov_dp_controller import guidance as gd
from rov_dp_controller import supervisor as sv
from rov_dp_controller.controller_params import controller_specs
from rov_msgs_py.kinematics import wrap_angle
from rov_msgs_py.params import plain
from rov_msgs_py.site import Cage, Site
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle
from rov_sim.dynamics import Paper4DofPlant

NS = 1_000_000_000
DT = 0.02
VEHICLE = load_vehicle(DEFAULT_VEHICLE_FILE)
#: the law starts from the vehicle's model (a vehicle flown before), so that these tests measure
#: the references and the modes rather than the first minutes of adaptation
PRIOR = [float(x) for x in np.r_[VEHICLE.M, VEHICLE.D_l, VEHICLE.D_n, VEHICLE.g[2], 0.0, 0.0]]
MAX_WRENCH = np.array([800.0, 800.0, 400.0, 200.0])


class Loop:
    """The supervisor and the plant; ``log``: per step (t, eta, nu, wrench, mode)."""

    def __init__(self, current=(0.0, 0.0), eta0=(0.0, 0.0, 5.0, 0.0), site=None, **over):
        p = {s.name: plain(s.default) for s in controller_specs()}
        p.update(psi_hat_initial=PRIOR)
        p.update(over)
        self.sup = sv.DpSupervisor(p, ack_when_off=True, site=site)
        self.plant = Paper4DofPlant(VEHICLE, tau_c_ned=(*current, 0.0, 0.0), eta0=eta0)
        self.t = 0.0
        self.tau = np.zeros(4)
        self.log = []
        self.events = []
        self.stick = None
        self.step()

    def now(self):
        return round(self.t * NS)

    def step(self):
        if self.t > 0.0:  # RK4 over the step with the wrench held
            x, f, tau = self.plant._x, self.plant.derivative, self.tau
            k1 = f(x, tau)
            k2 = f(x + 0.5 * DT * k1, tau)
            k3 = f(x + 0.5 * DT * k2, tau)
            k4 = f(x + DT * k3, tau)
            x[:] = x + DT / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[3] = wrap_angle(x[3])
            if x[2] < 0.0:  # the plant's free surface (Paper4DofPlant.step)
                x[2], x[6] = 0.0, max(x[6], 0.0)
        if self.stick is not None:
            self.sup.on_stick(self.now(), self.stick)
        eta, nu = self.plant.eta, self.plant.nu
        ev = self.sup.on_odometry(self.now(), self.t, eta, nu, np.eye(8) * 1e-4, self.now())
        self.events += ev
        w = [e for e in ev if e[0] == sv.WRENCH]
        self.tau = np.array(w[-1][2]) if w else np.zeros(4)
        self.log.append((self.t, eta, nu, self.tau.copy(), self.sup.mode))
        self.t = round(self.t + DT, 9)

    def run(self, T):
        for _ in range(int(round(T / DT))):
            self.step()
        return self

    def call(self, name, *a, **kw):
        ok, msg, ev = getattr(self.sup, name)(self.now(), *a, **kw)
        self.events += ev
        return ok, msg

    def since(self, i0):
        rows = self.log[i0:]
        return (
            np.array([r[0] for r in rows]),
            np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]),
            np.array([r[3] for r in rows]),
        )


def _logs(events, level=None):
    return [e[2] for e in events if e[0] == sv.LOG and (level is None or e[1] == level)]


def _states(events):
    return [e for e in events if e[0] == sv.STATE]


def _speed(eta, nu):
    c, s = np.cos(eta[:, 3]), np.sin(eta[:, 3])
    return np.hypot(c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1])


def _engaged(warm_up=10.0, **kw):
    """Engaged at rest; in a current the law needs about 30 s to learn it."""
    lp = Loop(**kw)
    assert lp.call('enable', True)[0]
    return lp.run(warm_up)


def test_goto_within_its_speed_limit_and_at_rest_on_the_goal():
    lp = _engaged(current=(50.0, 50.0), warm_up=30.0)
    ok, msg = lp.call('goto', [10.0, 0.0, 5.0, 0.0], speed=0.3)
    assert ok and msg.startswith('goto [10.00, 0.00, 5.00, 0.0 deg] at 0.3 m/s: 10.00 m in')
    assert lp.sup.mode == 'goto' and lp.sup.plan.duration == pytest.approx(38.05, abs=0.01)
    i0 = len(lp.log)
    lp.run(5.0)
    st = lp.sup.state(lp.t)[2]
    assert st['leg'] == 0 and st['legs'] == 1 and 0.0 < st['along_track_m'] < 1.0
    assert st['time_to_go_s'] == pytest.approx(lp.sup.plan.duration - 5.0, abs=0.05)
    assert abs(st['cross_track_m']) < 0.05 and st['in_position'] == 0
    lp.run(45.0)
    t, eta, nu, tau = lp.since(i0)
    peak = _speed(eta, nu).max()
    overshoot = eta[:, 0].max() - 10.0
    assert 0.29 < peak <= 0.33 and overshoot <= 0.05  # measured: 0.315 m/s, 0.041 m
    assert lp.sup.mode == 'dp' and 'goto done: holding [10.00, 0.00, 5.00, 0.0 deg]' in _logs(
        lp.events
    )
    np.testing.assert_allclose(lp.sup.eta_r, [10.0, 0.0, 5.0, 0.0])
    assert lp.sup.in_position and lp.sup.state(lp.t)[2]['in_position'] == 1
    assert np.hypot(*(eta[-1, :2] - [10.0, 0.0])) < 0.02


def test_goto_refused_outside_the_cage_or_the_workspace():
    lp = _engaged()
    ok, msg = lp.call('goto', [40.0, 0.0, 30.0, 0.0])
    assert not ok and msg.startswith('goto goal [40.00, 0.00] N-E is 40.00 m from the cage')
    assert _logs(lp.events, 'warn')[-1] == f'goto refused: {msg}'
    assert lp.sup.mode == 'dp' and lp.sup.plan is None
    ok, msg = lp.call('goto', [0.0, 0.0, 19.0, 0.0])
    assert not ok and 'depth 19.00 m is below 18 m' in msg
    ok, msg = lp.call('goto', [1.0, 0.0, 5.0, 0.0], speed=-1.0)
    assert not ok and 'speed' in msg
    # the setpoint topic and parameter check the cage too
    ev = lp.sup.on_setpoint(np.array([0.0, 30.0, 5.0, 0.0]))
    assert _logs(ev, 'warn')[0].startswith('setpoint rejected: setpoint [0.00, 30.00] N-E is 30')
    assert 'beyond 23 m' in lp.sup.check_setpoint(
        {
            'setpoint': [0.0, 24.0, 5.0, 0.0],
            'workspace_min': [-50.0, -50.0, 0.0],
            'workspace_max': [50.0, 50.0, 100.0],
        }
    )


def test_hold_while_moving_brakes_to_the_stop_point():
    lp = _engaged()
    assert lp.call('goto', [10.0, 0.0, 5.0, 0.0], speed=0.3)[0]
    lp.run(20.0)
    eta, nu = lp.plant.eta, lp.plant.nu
    assert nu[0] > 0.28
    ok, msg = lp.call('hold')
    assert ok and lp.sup.mode == 'dp' and lp.sup.plan is None
    stop = eta[0] + nu[0] * 2.0  # engage_brake_s
    assert lp.sup.eta_r[0] == pytest.approx(stop, abs=1e-9) and lp.sup.ref_model.braking
    i0 = len(lp.log)
    lp.run(25.0)
    t, e, _nu, _tau = lp.since(i0)
    overshoot = e[:, 0].max() - stop
    err = np.hypot(e[:, 0] - stop, e[:, 1])
    out = np.flatnonzero(err > 0.05)
    settle = t[out[-1] + 1] - t[0] if len(out) else 0.0
    assert overshoot <= 0.10 and settle <= 10.0  # measured: 0.001 m, 5.1 s


def _stick_for(v, axis=0):
    lim = gd.assisted.AssistLimits()
    g = v / lim.velocity[axis]
    s = np.zeros(4)
    s[axis] = lim.deadband + g * (1.0 - lim.deadband)
    return s


@pytest.mark.parametrize(
    'current, warm_up, rebound_max', [((0.0, 0.0), 10.0, 0.01), ((50.0, 50.0), 30.0, 0.05)]
)
def test_assisted_release_stops_ahead_without_rebound(current, warm_up, rebound_max):
    lp = _engaged(current=current, warm_up=warm_up)
    assert lp.call('set_mode', 'assisted')[0] and lp.sup.mode == 'assisted'
    lp.stick = _stick_for(0.3)
    i0 = len(lp.log)
    lp.run(10.0)
    n_rel, v_rel = lp.plant.eta[0], lp.plant.nu[0]
    assert v_rel == pytest.approx(0.3, abs=0.02)
    lp.stick = np.zeros(4)
    i1 = len(lp.log)
    lp.run(20.0)
    _t, eta, _nu, _tau = lp.since(i1)
    stop_distance = eta[-1, 0] - n_rel
    rebound = eta[:, 0].max() - eta[-1, 0]
    # measured: 0.24 m and 0.005 m (no current), 0.24 m and 0.044 m in 50 N N and E (the law's
    # overshoot in a current: station and go-to stops show the same)
    assert 0.2 < stop_distance <= 0.5 and rebound <= rebound_max
    _t, eta, _nu, _tau = lp.since(i0)
    assert np.abs(eta[:, 2] - 5.0).max() <= 0.05
    assert np.degrees(np.abs(eta[:, 3])).max() <= 1.5
    assert lp.sup.assist.state == ['hold'] * 4


def test_manual_stick_to_wrench_and_with_depth_and_heading_held():
    lp = _engaged()
    law_tau = lp.tau.copy()
    assert lp.call('set_mode', 'manual')[0]
    lp.step()  # from an engaged mode the law's last wrench fades out over MANUAL_TRIM_S
    np.testing.assert_allclose(lp.tau, law_tau, atol=1e-9)
    lp.run(sv.MANUAL_TRIM_S)
    lp.stick = np.array([0.2, -0.1, 0.3, 0.4])
    target = lp.stick * sv.STICK_WRENCH_FRACTION * MAX_WRENCH
    lp.run(0.1)  # the stick's wrench through its first-order lag: no thrust step
    frac = lp.tau / target
    assert np.all(frac > 0.05) and np.all(frac < 0.5) and np.ptp(frac) < 1e-9
    lp.run(8.0 * sv.MANUAL_STICK_TAU_S)
    np.testing.assert_allclose(lp.tau, target, rtol=1e-3)
    assert lp.sup.state(lp.t)[2]['depth_hold'] == 0
    ok, msg = lp.call('set_mode', 'manual', depth_hold=True, heading_hold=True)
    assert ok and msg == 'mode manual (depth hold, heading hold)'
    lp.run(10.0)  # the holds capture heave and yaw where they stop
    d0, psi0 = lp.plant.eta[2], lp.plant.eta[3]
    lp.stick = np.array([0.3, 0.2, 0.8, -0.8])  # heave and yaw sticks are ignored now
    i0 = len(lp.log)
    lp.run(20.0)
    t, eta, _nu, tau = lp.since(i0)
    # it flew (forward along the held heading; the yaw stick above turned it first)
    assert (eta[-1, :2] - eta[0, :2]) @ [np.cos(psi0), np.sin(psi0)] > 5.0
    late = t >= t[0] + 8.0 * sv.MANUAL_STICK_TAU_S
    np.testing.assert_allclose(
        tau[late, :2], np.tile(lp.stick[:2] * 0.5 * MAX_WRENCH[:2], (int(late.sum()), 1)), rtol=1e-3
    )
    assert np.abs(eta[:, 2] - d0).max() <= 0.05
    assert np.degrees(np.abs(eta[:, 3] - psi0)).max() <= 1.5


def _munk_loop(k_true):
    """An engaged loop whose plant also feels the added-mass (Munk) yaw moment
    -k_true u v (no current: the relative velocity is the vehicle's), as the 6-DOF plant does."""
    lp = _engaged()
    f = lp.plant.derivative
    lp.plant.derivative = lambda x, tau: f(x, tau - np.r_[0.0, 0.0, 0.0, k_true * x[4] * x[5]])
    return lp


def _manual_oblique(lp):
    """Manual with depth and heading held, an oblique stick for 20 s: (heading errors (deg)
    over the last 10 s of it, the learnt coefficient)."""
    assert lp.call('set_mode', 'manual', depth_hold=True, heading_hold=True)[0]
    lp.run(2.0)
    psi0 = lp.sup.last_ref[0][3]
    lp.stick = np.array([0.3, 0.2, 0.0, 0.0])
    lp.run(10.0)
    i0 = len(lp.log)
    lp.run(10.0)
    _t, eta, _nu, _tau = lp.since(i0)
    return np.degrees(np.abs((eta[:, 3] - psi0 + np.pi) % (2 * np.pi) - np.pi)), lp.sup._munk_k


def test_flying_learns_the_munk_moment(monkeypatch):
    k_true = float(VEHICLE.M_A[1] - VEHICLE.M_A[0])
    err, k = _manual_oblique(_munk_loop(k_true))
    # the coefficient is learnt from zero (MUNK_PRIOR) and the heading holds with it
    assert sv.MUNK_PRIOR == 0.0 and 0.5 * k_true <= k <= 1.5 * k_true
    monkeypatch.setattr(sv, 'MUNK_GAIN', 0.0)  # the same without the learning
    err0, k0 = _manual_oblique(_munk_loop(k_true))
    assert k0 == 0.0 and err.max() < 0.5 * err0.max()
    # a plant without the moment (the paper's): nothing is learnt that is not there
    err_p, k_p = _manual_oblique(_engaged())
    assert k_p <= 0.1 * k_true and err_p.max() <= 1.0


def test_mode_switches_are_bumpless():
    lp = _engaged()
    steps = []

    def switch(name, *a, **kw):
        assert lp.call(name, *a, **kw)[0], name
        before = lp.tau.copy()
        lp.step()
        steps.append((name, a, np.abs(lp.tau - before) / MAX_WRENCH))

    lp.stick = np.zeros(4)
    switch('set_mode', 'assisted', depth_hold=True, heading_hold=True)
    lp.run(2.0)
    switch('set_mode', 'manual')
    lp.run(2.0)
    switch('set_mode', 'assisted')
    lp.stick = _stick_for(0.3)
    lp.run(8.0)
    switch('set_mode', 'dp')  # moving at 0.3 m/s: braked from the reference
    lp.run(5.0)
    switch('goto', [6.0, 3.0, 6.0, 0.5], speed=0.3)
    lp.run(15.0)
    switch('follow_path', [[6.0, 6.0, 6.0], [0.0, 6.0, 6.0]], 0.25)  # mid-goto
    lp.run(15.0)
    lp.stick = np.zeros(4)
    switch('set_mode', 'assisted')  # mid-path
    lp.run(5.0)
    switch(
        'survey',
        'lawnmower',
        origin=(0, 0),
        length=3.0,
        width=1.0,
        heading_deg=0.0,
        spacing=1.0,
        depth=5.0,
        speed=0.25,
    )
    lp.run(10.0)
    switch('hold')
    lp.run(5.0)
    switch('set_mode', 'station')
    worst = max(s[2].max() for s in steps)
    assert worst <= 0.10, [(s[0], s[1], s[2].round(3)) for s in steps]


def test_survey_lawnmower_cross_track_on_the_plant():
    lp = _engaged(current=(50.0, 50.0))
    s = gd.lawnmower((0.0, 0.0), 10.0, 3.0, 0.0, 1.0, 5.0, 0.25)
    ok, msg = lp.call('survey', s)
    assert ok and lp.sup.mode == 'survey' and msg.startswith('survey: 8 waypoints at 0.25 m/s')
    rows = []
    while lp.sup.mode == 'survey':
        lp.step()
        pr = lp.sup.progress
        if pr['leg_length_m'] == 10.0 and 1.0 < pr['along_track_m'] < 9.0:
            speed = _speed(lp.plant.eta[None], lp.plant.nu[None])[0]
            rows.append((pr['cross_track_m'], lp.plant.eta[3], speed))
        assert lp.t < 260.0
    ct, psi, speed = np.array(rows).T
    assert len(rows) > 4 * 20 / DT  # four 10 m lines
    rms, worst = np.sqrt(np.mean(ct**2)), np.abs(ct).max()
    assert rms <= 0.10 and worst <= 0.25  # measured: 0.016 m, 0.12 m
    assert np.degrees(np.sqrt(np.mean(psi**2))) <= 2.0
    cruise = np.abs(speed - 0.25) < 0.1
    assert np.sqrt(np.mean(((speed[cruise] - 0.25) / 0.25) ** 2)) <= 0.10
    assert lp.sup.mode == 'dp' and 'survey done' in _logs(lp.events)[-1]


def test_geofence_refuses_paths_and_fades_sticks():
    site = Site(Cage(radius_m=6.0, depth_m=20.0, margin_m=1.0, fade_m=1.0))
    lp = _engaged(site=site)
    ok, msg = lp.call('follow_path', [[2.0, 0.0, 5.0], [6.0, 0.0, 5.0]], 0.3)
    assert not ok and msg.startswith('path waypoint 1 [6.00, 0.00] N-E is 6.00 m')
    ok, msg = lp.call(
        'survey',
        'lawnmower',
        origin=(0, 0),
        length=8.0,
        width=2.0,
        heading_deg=0.0,
        spacing=1.0,
        depth=5.0,
        speed=0.3,
    )
    assert not ok and msg.startswith('survey waypoint 1 [8.00, 0.00]')
    assert lp.sup.mode == 'dp'
    # assisted: full stick at the net for 40 s
    assert lp.call('set_mode', 'assisted')[0]
    lp.stick = np.array([1.0, 0.0, 0.0, 0.0])
    i0 = len(lp.log)
    lp.run(40.0)
    _t, eta, _nu, _tau = lp.since(i0)
    excursion = max(site.cage.excursion(p) for p in eta)
    assert eta[-1, 0] > 4.5 and excursion <= 0.10  # measured: 0.0 m (stops at 4.95 m)
    # manual: the push toward the net fades out; the vehicle coasts to a stop
    assert lp.call('set_mode', 'manual')[0]
    lp.run(30.0)
    _t, eta, _nu, tau = lp.since(i0)
    assert max(site.cage.excursion(p) for p in eta) <= 0.10
    assert abs(lp.tau[0]) < 1.0


def test_stale_odometry_in_a_plan_ends_it_at_the_stop_point():
    lp = _engaged()
    assert lp.call('goto', [5.0, 0.0, 5.0, 0.0])[0]
    lp.run(10.0)
    ev = lp.sup.tick(lp.now() + round(0.6 * NS))
    assert lp.sup.mode == 'stale' and _logs(ev, 'warn')
    lp.t += 0.6
    lp.step()
    eta, nu = lp.log[-1][1], lp.log[-1][2]  # the odometry it came back with
    assert nu[0] > 0.1
    assert lp.sup.mode == 'dp' and lp.sup.plan is None
    assert 'odometry is back: goto ended, DP holds the stop point' in _logs(lp.events)
    assert lp.sup.eta_r[0] == pytest.approx(eta[0] + 2.0 * nu[0])  # braked as dp/hold
    assert lp.sup.ref_model.braking
    # a pilot mode resumes itself
    assert lp.call('set_mode', 'assisted')[0]
    lp.run(1.0)
    lp.sup.tick(lp.now() + round(0.6 * NS))
    assert lp.sup.mode == 'stale'
    lp.t += 0.6
    lp.step()
    assert lp.sup.mode == 'assisted' and 'odometry is back: assisted resumes' in _logs(lp.events)


def test_stick_timeout_releases_the_axes():
    lp = _engaged()
    assert lp.call('set_mode', 'assisted')[0]
    lp.sup.on_stick(lp.now(), [1.0, 0.0, 0.0, 0.0])
    lp.run(0.4)
    assert lp.sup.assist.state[0] == 'active'
    lp.run(0.2)  # 0.6 s without a new stick
    assert lp.sup.assist.state[0] == 'brake'
    assert _logs(lp.sup.on_stick(lp.now(), [1.0, math.nan, 0.0, 0.0]), 'warn')


def test_a_setpoint_ends_a_plan_or_pilot_mode_in_station():
    lp = _engaged()
    assert lp.call('goto', [5.0, 0.0, 5.0, 0.0])[0]
    lp.run(10.0)
    ref = lp.sup.last_ref
    ev = lp.sup.on_setpoint(np.array([2.0, 2.0, 5.0, 0.0]))
    assert lp.sup.mode == 'dp' and 'setpoint: goto ends, DP to the new setpoint' in _logs(ev)
    np.testing.assert_allclose(lp.sup.ref_model.x[:, 0], ref[0])  # continues from there
    np.testing.assert_allclose(lp.sup.ref_model.x[:, 1], ref[1])


def test_set_mode_refusals_and_alias():
    lp = Loop()
    ok, msg, _ev = lp.sup.set_mode(NS, 'assisted')  # 1 s after the only odometry
    assert not ok and msg == 'no fresh odometry: cannot start assisted'
    lp = Loop().run(0.1)
    ok, msg = lp.call('set_mode', 'warp')
    assert not ok and msg.startswith(
        "'warp': not one of off, manual, assisted, dp, net_follow, net_survey, station"
    )
    ok, msg = lp.call('set_mode', 'goto')
    assert not ok and msg == "'goto': started by its own command"
    ok, msg = lp.call('set_mode', 'station')
    assert ok and lp.sup.mode == 'dp' and lp.sup.enabled
    assert [e[1] for e in lp.events if e[0] == sv.ENABLED] == [True]
    ok, msg = lp.call('set_mode', 'off')
    assert ok and lp.sup.mode == 'off' and not lp.sup.enabled


def test_off_to_a_plan_engages_from_the_vehicle():
    lp = Loop().run(0.1)
    ok, _msg = lp.call('goto', [1.0, 1.0, 5.0, 0.0], speed=0.2)
    assert ok and lp.sup.mode == 'goto' and lp.sup.enabled
    lp.run(30.0)
    assert lp.sup.mode == 'dp' and np.hypot(*(lp.plant.eta[:2] - 1.0)) < 0.05
    st = _states(lp.events)[-1]
    assert st[2] == 'dp' and st[3]['in_position'] in (0, 1)


def _onset_peak(k_true):
    """The largest heading error (deg) from an oblique stick's onset on a plant with the Munk
    moment -k_true u v, the learnt coefficient at its end."""
    lp = _munk_loop(k_true)
    assert lp.call('set_mode', 'manual', depth_hold=True, heading_hold=True)[0]
    lp.run(2.0)
    psi0 = lp.sup.last_ref[0][3]
    lp.stick = np.array([0.3, 0.2, 0.0, 0.0])
    i0 = len(lp.log)
    lp.run(20.0)
    _t, eta, _nu, _tau = lp.since(i0)
    err = np.degrees(np.abs((eta[:, 3] - psi0 + np.pi) % (2 * np.pi) - np.pi))
    return float(err.max()), lp.sup._munk_k


def test_munk_learning_is_normalised_from_the_stick_onset(monkeypatch):
    """The normalised gradient learns the moment as the vehicle speeds up: the heading's peak
    from the stick's onset is below that of the plain gradient (1000 e phi, the limit
    of the normalised law for MUNK_PHI_EPS >> phi^2), which learns slowly at low speed."""
    k_true = float(VEHICLE.M_A[1] - VEHICLE.M_A[0])
    peak, k = _onset_peak(k_true)
    monkeypatch.setattr(sv, 'MUNK_PHI_EPS', 1e6)
    monkeypatch.setattr(sv, 'MUNK_GAIN', 1000.0 * 1e6)
    peak_plain, k_plain = _onset_peak(k_true)
    assert 0.5 * k_true <= k <= 1.5 * k_true
    assert peak < 0.85 * peak_plain  # 1.21 vs 1.54 deg here (6-DOF mission: 1.40 vs 3.90)
