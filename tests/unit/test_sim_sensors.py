"""Sensor models (rov_sim.sensors): rates, noise levels, seeded determinism, the `none` profile."""

import math

import numpy as np
import pytest

from rov_sim.sensors import NONE_SIGMA, SensorSuite

DT_NS = 10_000_000
ETA = np.array([1.0, -2.0, 5.0, 0.7])
NU = np.array([0.3, -0.1, 0.05, 0.02])


def _run(suite, seconds=10.0, eta=ETA, nu=NU, dt_ns=DT_NS):
    out = []
    for k in range(int(round(seconds * 1e9 / dt_ns))):
        out.extend(suite.sample(k * dt_ns, eta, nu))
    return out


def test_rates_over_10_s():
    ms = _run(SensorSuite('field', 1))
    counts = {n: sum(1 for m in ms if m.name == n) for n in ('usbl', 'dvl', 'depth', 'compass')}
    assert counts == {'usbl': 10, 'dvl': 50, 'depth': 100, 'compass': 100}
    # exactly on the multiples of the period
    assert all(m.t_ns % 1_000_000_000 == 0 for m in ms if m.name == 'usbl')
    assert all(m.t_ns % 200_000_000 == 0 for m in ms if m.name == 'dvl')
    assert all(m.t_ns % 100_000_000 == 0 for m in ms if m.name in ('depth', 'compass'))


def test_due_is_pure_and_consistent():
    s = SensorSuite('field', 1)
    assert s.due(0) == ['usbl', 'dvl', 'depth', 'compass']
    assert s.due(0) == s.due(0)
    s.sample(0, ETA, NU)
    assert s.due(0) == []
    assert s.due(DT_NS) == []
    assert s.due(100_000_000) == ['depth', 'compass']


def test_coarse_step_still_fires_once_per_period():
    # dt 0.03 s does not divide 0.2 s: the DVL still fires once per 0.2 s slot
    ms = _run(SensorSuite('field', 1), seconds=9.99, dt_ns=30_000_000)
    assert sum(1 for m in ms if m.name == 'dvl') == 50
    assert sum(1 for m in ms if m.name == 'usbl') == 10


def test_noise_std_field():
    # the white noise of the field profile (biases, dropouts and outliers off: tested below)
    import dataclasses

    from rov_sim.sensors import FIELD_SPECS

    specs = {
        n: dataclasses.replace(
            sp,
            outlier_prob=0.0,
            bias_rw=(),
            dropout_every_s=0.0,
            extra={k: v for k, v in sp.extra.items() if k == 'range_coeff'},
        )
        for n, sp in FIELD_SPECS.items()
    }
    ms = _run(SensorSuite('field', 7, specs=specs), seconds=1000.0, dt_ns=100_000_000)
    expected = {
        'usbl': [0.15, 0.15, 0.30],
        'dvl': [0.01] * 3,
        'depth': [0.02],
        'compass': [math.radians(0.5)],
    }
    truth = {'usbl': ETA[:3], 'dvl': NU[:3], 'depth': ETA[2:3], 'compass': ETA[3:4]}
    for name, sig in expected.items():
        vals = np.array([m.value for m in ms if m.name == name])
        assert len(vals) >= 1000
        err = vals - truth[name]
        std = err.std(axis=0)
        np.testing.assert_allclose(std, sig, rtol=0.10)
        assert np.all(np.abs(err.mean(axis=0)) < 4 * np.array(sig) / math.sqrt(len(vals)))
        reported = [m for m in ms if m.name == name][0].sigma
        np.testing.assert_allclose(reported, sig, rtol=0.01)  # USBL: grows with range


def test_seeded_determinism_and_independence():
    a = _run(SensorSuite('field', 42), seconds=3)
    b = _run(SensorSuite('field', 42), seconds=3)
    c = _run(SensorSuite('field', 43), seconds=3)
    assert len(a) == len(b) == len(c)
    for x, y in zip(a, b):
        assert x.name == y.name and x.t_ns == y.t_ns
        np.testing.assert_array_equal(x.value, y.value)
    assert any(not np.array_equal(x.value, z.value) for x, z in zip(a, c))


def test_none_is_exact():
    s = SensorSuite('none', 3)
    ms = _run(s, seconds=2)
    for m in ms:
        truth = {'usbl': ETA[:3], 'dvl': NU[:3], 'depth': ETA[2:3], 'compass': ETA[3:4]}[m.name]
        np.testing.assert_array_equal(m.value, truth)
        assert np.all(m.sigma == NONE_SIGMA)


def test_compass_wrapped():
    eta = np.array([0, 0, 5, math.pi - 1e-4])
    ms = [m for m in _run(SensorSuite('field', 5), seconds=100, eta=eta) if m.name == 'compass']
    vals = np.array([m.value[0] for m in ms])
    assert np.all(vals <= math.pi) and np.all(vals > -math.pi)
    assert np.any(vals < 0)  # some samples wrapped across +-pi


def test_bad_profile():
    with pytest.raises(ValueError):
        SensorSuite('lab', 1)
