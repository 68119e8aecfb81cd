"""Sensor effects of the field / harsh profiles: latency (stamped at measurement, delivered late),
DVL dropouts, USBL multipath outliers and slant-range noise, compass bias, depth offset,
determinism."""

import math

import numpy as np
import pytest

from rov_msgs_py import contract as c
from rov_sim.sensors import FIELD_SPECS, HARSH_SPECS, SensorSuite

ETA = np.array([3.0, -2.0, 5.0, 0.4])
NU = np.array([0.1, -0.2, 0.05, 0.01])
DT = 10_000_000


def run(suite, seconds, eta=ETA):
    out = []
    for k in range(int(seconds * 1e9 / DT) + 1):
        t = k * DT
        for m in suite.sample(t, eta, NU):
            out.append((t, m))
    return out


@pytest.mark.parametrize('profile', ['field', 'harsh'])
def test_usbl_latency(profile):
    ms = [(t, m) for t, m in run(SensorSuite(profile, 3), 60.0) if m.name == 'usbl']
    spec = (FIELD_SPECS if profile == 'field' else HARSH_SPECS)['usbl']
    lat = np.array([(t - m.t_ns) / 1e9 for t, m in ms])
    assert len(ms) >= 50
    assert np.all(lat >= spec.latency_s - 1e-9)
    assert np.all(lat <= spec.latency_s + spec.latency_jitter_s + 0.01 + 1e-9)
    assert all(m.t_ns % 1_000_000_000 == 0 for _, m in ms)  # stamped at measurement time


def test_dvl_dropouts_harsh():
    s = SensorSuite('harsh', 5)
    ms = [m for _, m in run(s, 600.0) if m.name == 'dvl']
    st = s.stats()['dvl']
    assert st['dropped'] > 0 and len(ms) == st['fired'] - st['dropped']
    gaps = np.diff([m.t_ns for m in ms]) / 1e9
    assert np.max(gaps) >= 2.0  # loss of bottom lock for seconds
    assert np.median(gaps) == pytest.approx(0.2)


def test_usbl_outliers_and_range():
    s = SensorSuite('harsh', 9)
    ms = [m for _, m in run(s, 2000.0) if m.name == 'usbl']
    frac = np.mean([m.outlier for m in ms])
    assert 0.02 < frac < 0.09
    err = np.array([np.linalg.norm(m.value - ETA[:3]) for m in ms if m.outlier])
    assert np.median(err) > 3.0
    near = SensorSuite('field', 1, usbl_transceiver_ned=ETA[:3])
    far = SensorSuite('field', 1, usbl_transceiver_ned=[ETA[0] + 300.0, ETA[1], 0.0])
    s_near = [m for _, m in run(near, 3.0) if m.name == 'usbl'][0].sigma
    s_far = [m for _, m in run(far, 3.0) if m.name == 'usbl'][0].sigma
    assert s_far[0] > 1.5 * s_near[0]


def test_compass_bias_and_depth_offset():
    ms = run(SensorSuite('field', 2), 300.0)
    psi = np.array([m.value[0] for _, m in ms if m.name == 'compass'])
    assert np.mean(psi) - ETA[3] == pytest.approx(math.radians(0.5), abs=math.radians(0.05))
    d = np.array([m.value[0] for _, m in ms if m.name == 'depth'])
    off = FIELD_SPECS['depth'].extra['atm_offset_pa'] / (c.SEAWATER_DENSITY * c.GRAVITY)
    assert np.mean(d) - ETA[2] == pytest.approx(off, abs=0.003)


@pytest.mark.parametrize('profile', ['none', 'field', 'harsh'])
def test_deterministic(profile):
    a = [(t, m.name, m.t_ns, tuple(m.value)) for t, m in run(SensorSuite(profile, 4), 30.0)]
    b = [(t, m.name, m.t_ns, tuple(m.value)) for t, m in run(SensorSuite(profile, 4), 30.0)]
    assert a == b
