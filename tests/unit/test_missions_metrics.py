"""The mission metrics (rov_bringup.missions.metrics) on synthetic traces, each on both sides of
its limit: they can fail."""

import math

import numpy as np
import pytest

from rov_bringup.missions import cases
from rov_bringup.missions import metrics as mt

pytestmark = pytest.mark.unit

T = np.arange(0.0, 60.0, 0.02)


def _pose(n, e=None, d=None, psi=None):
    z = np.zeros_like(T)
    return np.c_[n, z if e is None else e, 5.0 + z if d is None else d, z if psi is None else psi]


def test_stop_and_rebound():
    # moving N at 0.3 m/s until 30 s, then stopping 0.2 m further (clean) ...
    n = np.where(T < 30, 0.3 * T, 9.0 + 0.2 * (1 - np.exp(-(T - 30) / 0.5)))
    stop, rebound = mt.stop_and_rebound(T, _pose(n), 30.0, (1.0, 0.0))
    assert stop == pytest.approx(0.2, abs=1e-3) and rebound < 1e-3
    # ... or 0.8 m further and bouncing back 0.3 m
    n2 = np.where(T < 30, 0.3 * T, 9.0 + 0.8 * np.exp(-(((T - 33) / 2.0) ** 2)) * (T < 33))
    n2 = np.where((T >= 33), 9.5 + 0.3 * np.exp(-(T - 33) / 2.0), n2)
    stop, rebound = mt.stop_and_rebound(T, _pose(n2), 30.0, (1.0, 0.0))
    assert stop > 0.5 and rebound > 0.05


def test_deviations():
    d = 5.0 + 0.02 * np.sin(T)
    assert mt.max_deviation(T, d, 10.0) <= 0.05
    assert mt.max_deviation(T, d + 0.1 * (T > 40), 10.0) > 0.05
    psi = np.radians(179.5) + np.radians(1.0) * np.sin(T)  # across +-180 deg
    assert mt.heading_deviation_deg(T, psi, 0.0, psi0=math.radians(179.5)) == pytest.approx(
        1.0, abs=1e-3
    )
    assert mt.heading_deviation_deg(T, psi + np.radians(2.0) * (T > 30), 0.0) > 1.5


def test_overshoot_and_settle():
    n = 10.0 - 10.0 * np.exp(-np.maximum(T - 10, 0) / 3.0)
    assert mt.overshoot(T, _pose(n), (10.0, 0.0), (1.0, 0.0), 10.0) == pytest.approx(0.0, abs=1e-9)
    n_over = n + 0.3 * np.exp(-(((T - 25) / 3.0) ** 2))
    assert mt.overshoot(T, _pose(n_over), (10.0, 0.0), (1.0, 0.0), 10.0) > 0.05
    err = np.abs(10.0 - n)
    s = mt.settle_time(T, err, 0.05, 10.0)
    assert s == pytest.approx(3.0 * math.log(10.0 / 0.05), abs=0.05)
    assert mt.settle_time(T, err + 0.1 * (T > 50), 0.05, 10.0) > 10.0


def test_speed_and_lines():
    nu = np.c_[0.3 + 0.0 * T, 0.0 * T, 0.0 * T, 0.0 * T]
    assert mt.peak_speed(nu) == pytest.approx(0.3)
    nu[1000, :2] = [0.3, 0.2]
    assert mt.peak_speed(nu) > 0.33
    n = np.linspace(0.0, 10.0, 500)
    eta = np.c_[n, 0.05 * np.sin(n), 5.0 + 0 * n, 0.01 + 0 * n]
    nub = np.c_[0.25 + 0 * n, 0 * n, 0 * n, 0 * n]
    xt, ve, he = mt.line_following(eta, nub, (0, 0, 5), (10, 0, 5), 0.25, 0.0)
    assert mt.rms(xt) < 0.1 and np.max(np.abs(xt)) < 0.25 and mt.rms(ve) < 0.1
    assert mt.rms(he) < 2.0
    eta[:, 1] += 0.2
    xt, ve, he = mt.line_following(eta, nub * 0.8, (0, 0, 5), (10, 0, 5), 0.25, 0.0)
    assert mt.rms(xt) > 0.1 and mt.rms(ve) > 0.1


def test_cage_and_thrust_steps():
    eta = _pose(np.linspace(18.0, 23.05, len(T)))
    assert mt.cage_excursion(eta, 23.0, 18.0) == pytest.approx(0.05, abs=1e-6)
    assert mt.cage_excursion(_pose(np.linspace(18, 23.2, len(T))), 23.0, 18.0) > 0.1
    assert mt.cage_excursion(_pose(0 * T, d=19.0 + 0 * T), 23.0, 18.0) == pytest.approx(1.0)
    fmax = np.array([100.0, 100.0, 100.0, 20.0])
    wt = np.arange(0, 10, 0.02)
    tau = np.zeros((len(wt), 4))
    tau[wt >= 5.0, 0] = 5.0  # a 5 % step at 5 s
    assert mt.thrust_steps(wt, tau, [5.0], fmax)[0] == pytest.approx(0.05)
    tau[wt >= 7.0, 3] = 4.0  # a 20 % step in yaw at 7 s
    assert mt.thrust_steps(wt, tau, [7.0], fmax)[0] > 0.10


def test_judge_and_sequence():
    c = cases.CASES['goto-speed-limit']
    assert c.judge(dict(peak_speed_mps=0.30, overshoot_m=0.01))
    assert not c.judge(dict(peak_speed_mps=0.40, overshoot_m=0.01))
    assert not c.judge(dict(peak_speed_mps=float('nan'), overshoot_m=0.01))
    g = cases.CASES['geofence']
    assert not g.judge(dict(cage_excursion_m=0.0, all_refused=False))
    seq = cases.switch_sequence()
    pairs = set(zip(seq[:-1], seq[1:]))
    m = cases.SWITCH_MODES
    assert pairs == {(a, b) for a in m for b in m if a != b} and len(seq) == len(pairs) + 1
