"""The forward DVL without ROS (rov_msgs_py.dvl_forward, rov_sim.sensors.sensor_dvl_forward):
the A50 geometry of the vehicle file, beam ranges by ray intersection against hand-derived
values, inf beyond the maximum range, nan at grazing incidence and on beam faults
(rov_sim.faults dvlf_*), the velocity at the mount, the noise level and the seeded stream."""

import math

import numpy as np
import pytest

from rov_msgs_py.dvl_forward import DEFAULTS, geometry, load_geometry
from rov_msgs_py.kinematics import Rzyx
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE
from rov_sim.faults import FaultInjector, check_faults, parse_fault
from rov_sim.net import NetCage
from rov_sim.sensors.sensor_dvl_forward import ForwardDvlModel

T = math.radians(22.5)
G = geometry()
NET = NetCage(0.0, 0.0, 25.0, 20.0)


def _model(net=NET, noisy=False, seed=1, **kw):
    return ForwardDvlModel(geometry(kw) if kw else G, net, np.random.default_rng(seed), noisy)


def test_vehicle_file_geometry():
    enabled, g = load_geometry(DEFAULT_VEHICLE_FILE)
    assert enabled is False  # off by default: existing runs unchanged
    b = g.beams_body
    # 4 unit beams, 22.5 deg from the boresight, which is body +x (mounted forward)
    assert np.allclose(np.linalg.norm(b, axis=1), 1.0)
    assert np.allclose(g.boresight_body, [1.0, 0.0, 0.0])
    assert np.allclose(b @ g.boresight_body, math.cos(T))
    # the X pattern: one beam in each quadrant (up/down x left/right)
    assert sorted(zip(np.sign(b[:, 1]), np.sign(b[:, 2]))) == [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    assert np.allclose(g.origin_body, [0.35, 0.0, 0.0])


def test_bad_geometry():
    with pytest.raises(ValueError, match='unknown keys'):
        geometry({'beams': 5})
    with pytest.raises(ValueError, match='beam_tilt'):
        geometry({'beam_tilt_deg': 95.0})
    with pytest.raises(ValueError, match='4'):
        geometry({'beam_azimuths_deg': [0.0, 90.0]})
    assert set(DEFAULTS) >= {'position', 'rpy_deg', 'max_range_m'}


def test_ranges_facing_a_far_flat_net():
    # a cage of 10 km radius is a plane at this scale: the net 1.5 m ahead of the body origin,
    # 1.15 m ahead of the sensor: each beam 1.15 / cos(22.5 deg)
    big = NetCage(-1.0e4 + 1.5, 0.0, 1.0e4, 20.0)
    s = _model(big).measure(0, [0.0, 0.0, 5.0], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert s.ranges == pytest.approx([1.15 / math.cos(T)] * 4, abs=1e-4)
    assert s.velocity_valid


def test_ranges_on_the_cage_by_hand():
    # at N = 23.5, facing north: beam i from (23.85, 0, 5) along (cos T, sy, sz) with
    # |sy| = |sz| = sin T / sqrt 2 hits the circle n^2 + e^2 = 625 where
    # (23.85 + s cos T)^2 + (s sy)^2 = 625 (horizontal part only)
    c, sy = math.cos(T), math.sin(T) / math.sqrt(2)
    a, b, cc = c * c + sy * sy, 2 * 23.85 * c, 23.85**2 - 625.0
    s_hand = (-b + math.sqrt(b * b - 4 * a * cc)) / (2 * a)
    s = _model().measure(0, [23.5, 0.0, 5.0], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert s.ranges == pytest.approx([s_hand] * 4, abs=1e-12)
    assert s.truth_ranges == pytest.approx(s.ranges)


def test_beyond_max_range_is_inf():
    # from the centre at 5 m the two upward beams leave through the surface (no target)
    s = _model().measure(0, [0.0, 0.0, 5.0], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert np.isinf(s.ranges[[0, 3]]).all() and np.isfinite(s.ranges[[1, 2]]).all()
    s = _model().measure(0, [0.0, 0.0, 10.0], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert np.all(np.isfinite(s.ranges))  # about 25.6 m < 50 m
    s = _model(max_range_m=20.0).measure(0, [0.0, 0.0, 10.0], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert np.all(np.isinf(s.ranges)) and not s.velocity_valid


@pytest.mark.parametrize('north', [23.5, 24.0, 24.5, 24.8])
@pytest.mark.parametrize('heading_deg', [90.0, 60.0, 45.0])
def test_grazing_incidence_is_nan(north, heading_deg):
    # close to the net and running (nearly) along it: the beams meet the net at grazing angles;
    # a beam is nan exactly when its incidence on the net exceeds max_incidence_deg (70)
    # or the net is nearer than min_range_m
    m = _model()
    R = Rzyx(0.0, 0.0, math.radians(heading_deg))
    pos = np.array([north, 0.0, 5.0])
    s = m.measure(0, pos, R, [0, 0, 0], [0, 0, 0])
    origin = pos + R @ G.origin_body
    dirs = G.beams_body @ R.T
    for i in range(4):
        r = s.truth_ranges[i]
        if math.isinf(r):  # up through the surface: no target
            assert math.isinf(s.ranges[i])
            continue
        n = NET.normal(origin + r * dirs[i])
        inc = math.degrees(math.acos(abs(float(np.dot(n, dirs[i])))))
        assert math.isnan(s.ranges[i]) == (inc > 70.0 or r < G.min_range_m), (i, inc, r)


def test_grazing_by_hand():
    # heading east 0.5 m inside the net: every beam's incidence is above 70 deg (70.3, 71.6)
    s = _model().measure(0, [24.5, 0, 5], Rzyx(0, 0, math.pi / 2), [0, 0, 0], [0, 0, 0])
    assert np.isnan(s.ranges).all() and not s.velocity_valid
    # 1.5 m inside: 65-66 deg, all valid
    s = _model().measure(0, [23.5, 0, 5], Rzyx(0, 0, math.pi / 2), [0, 0, 0], [0, 0, 0])
    assert np.isfinite(s.ranges).all()


def test_beam_faults():
    assert check_faults(['dvlf_beam_lost:2@10+5', 'dvlf_lost@30+10']) is None
    assert 'beam 1..4' in check_faults(['dvlf_beam_lost:5@10'])
    assert 'beam 1..4' in check_faults(['dvlf_beam_lost@10'])
    assert parse_fault('dvlf_beam_lost:2@10+5').spec() == 'dvlf_beam_lost:2@10+5'
    inj = FaultInjector.from_specs(['dvlf_beam_lost:2@10+5', 'dvlf_lost@30+10'])
    ns = 1_000_000_000
    assert inj.forward_beams_lost(5 * ns) is None
    assert inj.forward_beams_lost(12 * ns) == (False, True, False, False)
    assert inj.forward_beams_lost(15 * ns) is None
    assert inj.forward_beams_lost(35 * ns) == (True,) * 4
    assert not inj.has_sensor_faults  # the SensorSuite's measurements are untouched
    m = _model()
    s = m.measure(
        0, [23.5, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0], beams_lost=(False, True, False, False)
    )
    assert np.isnan(s.ranges[1]) and np.isfinite(s.ranges[[0, 2, 3]]).all() and s.velocity_valid
    s = m.measure(1, [23.5, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0], beams_lost=(True,) * 4)
    assert np.isnan(s.ranges).all() and not s.velocity_valid


def test_velocity_at_the_mount():
    m = _model()
    # 0.2 m/s ahead: along the boresight, the sensor's z
    s = m.measure(0, [0, 0, 5], np.eye(3), [0.2, 0.0, 0.0], [0, 0, 0])
    assert s.velocity == pytest.approx([0.0, 0.0, 0.2], abs=1e-12)
    # a yaw rate r moves the mount 0.35 m ahead sideways: (0, 0.35 r, 0) in the body,
    # the sensor's y (y is kept by the 90 deg pitch)
    s = m.measure(1, [0, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0.1])
    assert s.velocity == pytest.approx([0.0, 0.035, 0.0], abs=1e-12)
    # heave down is the sensor's -x (its x points up)
    s = m.measure(2, [0, 0, 5], np.eye(3), [0, 0, 0.1], [0, 0, 0])
    assert s.velocity == pytest.approx([-0.1, 0.0, 0.0], abs=1e-12)


def test_noise_level_and_seed():
    pos, R = [23.5, 0.0, 5.0], np.eye(3)
    m = _model(noisy=True, seed=3)
    rs = np.array([m.measure(k, pos, R, [0, 0, 0], [0, 0, 0]).ranges for k in range(4000)])
    truth = _model().measure(0, pos, R, [0, 0, 0], [0, 0, 0]).ranges
    sig = G.range_sigma(truth[0])
    err = rs - truth
    assert np.abs(err.mean(axis=0)).max() < 4 * sig / math.sqrt(4000)
    assert err.std(axis=0) == pytest.approx([sig] * 4, rel=0.06)
    # the same seed gives the same stream; a faulted beam does not shift the later noise
    a, b = _model(noisy=True, seed=7), _model(noisy=True, seed=7)
    a.measure(0, pos, R, [0, 0, 0], [0, 0, 0])
    b.measure(0, pos, R, [0, 0, 0], [0, 0, 0], beams_lost=(True,) * 4)
    sa, sb = (x.measure(1, pos, R, [0, 0, 0], [0, 0, 0]) for x in (a, b))
    assert np.array_equal(sa.ranges, sb.ranges) and np.array_equal(sa.velocity, sb.velocity)


def test_random_dropouts():
    m = _model(noisy=True, seed=2, dropout_prob=0.25)
    rs = np.array(
        [m.measure(k, [23.5, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0]).ranges for k in range(2000)]
    )
    assert np.isnan(rs).mean() == pytest.approx(0.25, abs=0.03)
    assert m.beam_drops == list(np.isnan(rs).sum(axis=0))
    # none profile: no random dropouts
    m = _model(noisy=False, dropout_prob=0.25)
    assert np.isfinite(m.measure(0, [23.5, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0]).ranges).all()


def test_timing():
    m = _model()
    assert m.period_ns == 200_000_000
    assert m.due(0)
    m.measure(0, [0, 0, 5], np.eye(3), [0, 0, 0], [0, 0, 0])
    assert not m.due(100_000_000) and m.due(200_000_000)
