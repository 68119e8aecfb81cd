"""Unit tests of the 3rd-order reference model (eq. 43, corrected)."""

import math

import numpy as np
import pytest

from rov_dp_controller.reference_model import ReferenceModel


def analytic_step(w, t):
    """Step response of w^3/(s+w)^3 (zeta = 1): 1 - e^{-wt}(1 + wt + (wt)^2/2)."""
    x = w * t
    return 1.0 - np.exp(-x) * (1.0 + x + x * x / 2.0)


def run(dt, T, omega=(0.2, 0.2, 0.2, 0.5), target=(1.0, 1.0, 1.0, 1.0)):
    rm = ReferenceModel(omega, (1, 1, 1, 1))
    rm.reset(np.zeros(4))
    n = int(round(T / dt))
    out = np.zeros((n + 1, 3, 4))
    out[0] = np.array(rm.output())
    for k in range(n):
        out[k + 1] = np.array(rm.step(np.array(target), dt))
    return np.arange(n + 1) * dt, out


def test_step_dc_gain_no_overshoot_and_analytic():
    t, out = run(0.01, 120.0)
    pos = out[:, 0, :]
    assert pos[-1, 0] == pytest.approx(1.0, abs=1e-6)  # DC gain 1
    assert pos[-1, 3] == pytest.approx(1.0, abs=1e-9)
    assert np.all(pos[:, :] <= 1.0 + 1e-12)  # no overshoot with zeta = 1
    assert np.all(np.diff(pos[:, 0]) >= -1e-15)  # monotone
    np.testing.assert_allclose(pos[:, 0], analytic_step(0.2, t), atol=1e-9)
    np.testing.assert_allclose(pos[:, 3], analytic_step(0.5, t), atol=1e-9)
    # velocity is the derivative of the analytic response: w^3 t^2/2 e^{-wt}
    w = 0.2
    np.testing.assert_allclose(out[:, 1, 0], w**3 * t**2 / 2 * np.exp(-w * t), atol=1e-9)


def test_independent_of_dt():
    t1, a = run(0.01, 30.0)
    t2, b = run(0.001, 30.0)
    np.testing.assert_allclose(a[-1], b[-1], atol=1e-10)
    np.testing.assert_allclose(a[::10][: len(b[::100])], b[::100], atol=1e-10)
    # irregular steps end at the same state (each new step length costs an expm: 250 of
    # them, 5 ms .. 0.22 s)
    rm = ReferenceModel((0.2, 0.2, 0.2, 0.5), (1, 1, 1, 1))
    rm.reset(np.zeros(4))
    rng = np.random.default_rng(0)
    steps = rng.uniform(0.001, 0.05, size=250)
    steps *= 30.0 / steps.sum()
    for h in steps:
        rm.step(np.ones(4), float(h))
    np.testing.assert_allclose(np.array(rm.output()), a[-1], atol=1e-9)


def test_reset_bumpless():
    rm = ReferenceModel()
    rm.reset([3.0, -2.0, 7.0, 0.4])
    eta_d, eta_d_dot, eta_d_ddot = rm.step([3.0, -2.0, 7.0, 0.4], 0.01)
    np.testing.assert_allclose(eta_d, [3.0, -2.0, 7.0, 0.4], atol=1e-12)
    np.testing.assert_allclose(eta_d_dot, 0, atol=1e-12)
    np.testing.assert_allclose(eta_d_ddot, 0, atol=1e-12)


def test_heading_shortest_turn():
    rm = ReferenceModel()
    rm.reset([0, 0, 0, math.radians(170)])
    target = [0, 0, 0, math.radians(-170)]
    yaws = []
    for _ in range(6000):
        eta_d, eta_d_dot, _ = rm.step(target, 0.01)
        yaws.append(eta_d[3])
        assert eta_d_dot[3] >= -1e-12  # turns positive (through 180), never the long way
    assert math.cos(yaws[-1] - math.radians(-170)) == pytest.approx(1.0, abs=1e-8)
    assert all(-math.pi < y <= math.pi for y in yaws)
