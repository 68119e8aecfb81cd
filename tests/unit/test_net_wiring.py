"""The net wired into the simulator and the twin without ROS (issue 28): SimCore without the
net constructs none of it and with it leaves every other sensor's stream unchanged; the forward
DVL samples at 5 Hz from the plant's truth, its beam faults, the contact counter, the current
that deforms the net; the EKF side's beam collector, the wire values of net/relative and the
controller's NetReceiver; the report's net section, and a headless run at the net."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rov_bringup import headless
from rov_bringup.net_report import NetReport
from rov_ekf.net_relative import BeamCollector
from rov_msgs_py import contract as c
from rov_msgs_py import net_convert as nc
from rov_msgs_py.kinematics import Rzyx
from rov_sim.core import NS, SimCore
from rov_sim.net_sensing import NetSensing
from rov_sim.plant6dof import current_velocity_for_force
from rov_sim.sim_params import default_config, vehicle_path

AT_NET = [22.5, 0.0, 5.0, 0.0]


def _frames(core, n):
    out = [core.first_frame()]
    out += [core.frame() for _ in range(n)]
    return out


def test_off_constructs_nothing():
    core = SimCore({'noise': 'field'})
    assert core.net is None
    f = _frames(core, 20)
    assert all(x.net == [] and x.net_truth is None for x in f)


@pytest.mark.parametrize('plant', ['paper4dof', '6dof'])
def test_on_leaves_the_other_sensors_and_the_plant_unchanged(plant):
    cfg = {'noise': 'field', 'plant': plant, 'initial_pose': AT_NET, 'seed': 4}
    a = _frames(SimCore(cfg), 150)
    b = _frames(SimCore(dict(cfg, dvl_forward=True)), 150)
    for fa, fb in zip(a, b):
        assert fa.t_ns == fb.t_ns
        assert np.array_equal(fa.truth.eta, fb.truth.eta)
        assert [(s.name, s.t_ns) for s in fa.sensors] == [(s.name, s.t_ns) for s in fb.sensors]
        for sa, sb in zip(fa.sensors, fb.sensors):
            assert all(
                np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(sa.values, sb.values)
            )
        assert fa.net == [] and fb.net_truth is not None


def test_samples_at_5_hz_from_the_truth():
    core = SimCore({'noise': 'none', 'dvl_forward': True, 'initial_pose': AT_NET})
    frames = _frames(core, 100)
    got = [(f.t_ns, s) for f in frames for s in f.net]
    assert [s.t_ns for _, s in got] == [k * NS // 5 for k in range(11)]
    assert all(t == s.t_ns for t, s in got)  # taken at frame times (0.2 s = 10 frames)
    net = core.net.net
    g = core.net.geometry
    for f, (_, s) in zip([f for f in frames if f.net], got):
        eta = f.truth.eta
        R = Rzyx(0.0, 0.0, eta[3])
        o = eta[:3] + R @ g.origin_body
        cur = core.net.current_ne(core.plant, False)
        want = [net.ray(o, R @ b, cur, g.max_range_m) for b in g.beams_body]
        assert s.ranges == pytest.approx(want, abs=1e-12)
    t = frames[0].net_truth
    assert t.distance_m == pytest.approx(net.distance(AT_NET[:3], cur), abs=1e-12)
    assert (t.azimuth_rad, t.depth_m, t.contacts, t.in_contact) == (0.0, 5.0, 0, False)


def test_beam_faults_reach_the_samples():
    core = SimCore(
        {
            'noise': 'none',
            'dvl_forward': True,
            'initial_pose': AT_NET,
            'faults': ['dvlf_lost@0.2+0.4', 'dvlf_beam_lost:3@0.8'],
        }
    )
    s = {x.t_ns: x.ranges for f in _frames(core, 60) for x in f.net}
    assert np.isfinite(s[0]).all()
    assert np.isnan(s[NS // 5]).all() and np.isnan(s[2 * NS // 5]).all()
    assert np.isfinite(s[3 * NS // 5]).all()
    assert np.isnan(s[4 * NS // 5][2]) and np.isfinite(s[4 * NS // 5][[0, 1, 3]]).all()


def test_vehicle_file_flag_enables(tmp_path):
    text = open(vehicle_path('')).read().replace('  enabled: false', '  enabled: true')
    p = tmp_path / 'v.yaml'
    p.write_text(text)
    assert SimCore({'vehicle_file': str(p)}).net is not None


class _Plant:
    def __init__(self, n):
        self.eta = np.array([n, 0.0, 5.0, 0.0])
        self.tau_c_ned = np.zeros(4)


def test_contacts_count_entries():
    cfg = default_config()
    ns = NetSensing(cfg, vehicle_path(''), SimCore().vehicle, False)
    assert ns.clearance_m == 0.5
    seq = [23.0, 24.6, 24.7, 24.0, 24.8, 24.8, 23.0]  # in, stay, out, in, stay, out
    truths = [ns.truth(_Plant(n), False) for n in seq]
    assert [t.contacts for t in truths] == [0, 1, 1, 1, 2, 2, 2]
    assert [t.in_contact for t in truths] == [False, True, True, False, True, True, False]
    assert ns.min_distance_m == pytest.approx(0.2)


def test_the_current_that_deforms_the_net():
    c4 = SimCore({'dvl_forward': True})
    v = current_velocity_for_force(c4.vehicle, np.array([50.0, 50.0]))
    assert c4.net.current_ne(c4.plant, False) == pytest.approx(tuple(v[:2]))
    c6 = SimCore(
        {
            'dvl_forward': True,
            'plant': '6dof',
            'current_from_force': False,
            'current_velocity_ned': [0.2, 0.0, 0.0],
            'current_gm_sigma': 0.0,
        }
    )
    assert c6.net.current_ne(c6.plant, True) == pytest.approx((0.2, 0.0))


def test_beam_collector():
    bc = BeamCollector()
    assert bc.add(2, 100, 1.0) == [] and bc.add(0, 100, 2.0) == [] and bc.add(3, 100, 3.0) == []
    assert bc.add(1, 100, 4.0) == [(100, [2.0, 4.0, 1.0, 3.0])]
    # a lost message: the next stamp flushes the incomplete sample with nan
    bc.add(0, 200, 1.0)
    out = bc.add(0, 300, 5.0)
    assert out[0][0] == 200 and out[0][1][0] == 1.0 and all(math.isnan(x) for x in out[0][1][1:])
    assert bc.incomplete == 1
    assert bc.add(1, 250, 1.0) == []  # older than the one collected: dropped


def test_net_relative_wire_and_receiver():
    C = np.array([[1e-4, 3e-5], [3e-5, 4e-4]])
    t, d, r, cov = nc.net_relative_values(12 * NS + 5, 1.7, -0.3, C)
    assert (
        t == 12 + 5e-9
        and d == pytest.approx(1.7, abs=1e-15)
        and r == pytest.approx(-0.3, abs=1e-15)
    )
    assert cov == pytest.approx(C, rel=1e-9)
    m = nc.net_relative_to_msg(12 * NS + 5, 1.7, -0.3, C)
    assert m.header.frame_id == c.BODY_FRAME
    assert (m.pose.pose.position.x, m.pose.pose.position.y) == pytest.approx(
        (1.7 * math.cos(-0.3), 1.7 * math.sin(-0.3))
    )
    back = nc.net_relative_from_msg(m)
    assert back[:3] == (t, d, r) and np.array_equal(back[3], cov)  # the twin's values exactly
    rx = nc.NetReceiver()
    e = rx.on_locked(True)
    assert e.locked and e.event == 'locked' and math.isnan(e.distance_m)
    e = rx.on_relative(*back)
    assert e.locked and e.fresh and e.event == '' and e.distance_m == d and e.n_beams == -1
    e = rx.on_locked(False)
    assert not e.locked and e.event == 'lost' and e.distance_m == d and e.t == t
    rng = nc.range_to_msg(5, 2, math.inf, SimCore({'dvl_forward': True}).net.geometry)
    assert rng.header.frame_id == 'dvl_forward_beam_2' and math.isinf(rng.range)
    assert nc.range_from_msg(rng) == (2, 5, math.inf)
    assert nc.range_wire(1.1) == float(np.float32(1.1))


def test_net_report():
    nr = NetReport()
    for k, d in enumerate([2.0, 1.5, 1.2, 1.4]):
        nr.on_truth([k * 0.2, d, 0.0, 5.0, float(k > 1), 0.0])
    nr.on_relative(0.2, 1.6, 0.1)
    nr.on_relative(0.6, 1.3, 0.3)  # the last stamp: not counted (the end)
    nr.on_locked(True)
    rep = nr.report(0.6)
    assert rep['truth_frames'] == 3 and rep['distance_min_m'] == 1.2 and rep['contacts'] == 1
    assert rep['estimates'] == 1 and rep['locks'] == 1 and rep['losses'] == 0
    assert rep['distance_err_rms_m'] == pytest.approx(0.1) and rep[
        'rel_heading_mean_deg'
    ] == pytest.approx(math.degrees(0.1))


def _cfg(tmp_path, params, **kw):
    p = tmp_path / 'p.yaml'
    p.write_text(
        '/**/sim:\n  ros__parameters:\n' + ''.join(f'    {k}: {v}\n' for k, v in params.items())
    )
    base = dict(
        scenario='station-keeping',
        plant=None,
        controller=None,
        duration=30.0,
        speed=0.0,
        noise=None,
        seed=1,
        faults=[],
        thruster_health=False,
        params=[str(p)],
        report=None,
        trace=None,
        quiet=True,
        namespace='/rov',
    )
    base.update(kw)
    return SimpleNamespace(**base)


def test_headless_run_at_the_net(tmp_path):
    rep = headless.simulate(
        _cfg(tmp_path, {'dvl_forward': 'true', 'initial_pose': AT_NET}, faults=['dvlf_lost@15+3'])
    )
    n = rep['net']
    assert n['truth_frames'] == 1500 and n['contacts'] == 0
    assert (n['locks'], n['losses']) == (2, 1)  # lost 1 s into the fault, locked again after it
    # 5 Hz while locked: 30 s less the 3 s fault, the 1 s loss timeout and two 3-sample locks
    assert 120 <= n['estimates'] <= 5 * 30
    assert n['distance_err_rms_m'] < 0.02 and n['distance_min_m'] > 1.0
    off = headless.simulate(_cfg(tmp_path, {'initial_pose': AT_NET}))
    assert 'net' not in off
