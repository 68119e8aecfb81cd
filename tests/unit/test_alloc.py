"""Unit tests of thrust allocation and the Appendix A slew limiter."""

import numpy as np
import pytest

from rov_dp_controller.allocation import PseudoInverseAllocator, make_allocator
from rov_dp_controller.slew import RateLimiter
from rov_msgs_py.vehicle import appendix_a_B, load_vehicle

VEH = load_vehicle()


@pytest.fixture
def alloc():
    return PseudoInverseAllocator(VEH.B, VEH.f_min, VEH.f_max)


def test_vehicle_B_matches_appendix():
    np.testing.assert_allclose(VEH.B, appendix_a_B()[[0, 1, 2, 3]], atol=1e-12)


def test_exact_when_unsaturated(alloc):
    rng = np.random.default_rng(0)
    for _ in range(100):
        tau = rng.uniform(-1, 1, 4) * np.array([60.0, 60.0, 60.0, 10.0])
        res = alloc.allocate(tau)
        assert not res.saturated
        assert res.scale == 1.0
        np.testing.assert_allclose(VEH.B @ res.f, tau, atol=1e-9)
        np.testing.assert_allclose(res.tau_achieved, tau, atol=1e-9)


def test_saturation_keeps_direction_and_limits(alloc):
    rng = np.random.default_rng(1)
    for _ in range(100):
        tau = rng.normal(size=4) * np.array([800.0, 800.0, 400.0, 200.0])
        res = alloc.allocate(tau)
        assert np.all(res.f <= VEH.f_max + 1e-9)
        assert np.all(res.f >= VEH.f_min - 1e-9)
        np.testing.assert_allclose(res.tau_achieved, res.scale * tau, atol=1e-7)
        if res.saturated:
            # at least one thruster exactly at its (asymmetric) limit
            at = np.isclose(res.f, VEH.f_max) | np.isclose(res.f, VEH.f_min)
            assert at.any()
    # pure heave down beyond the limit: vertical thrusters at +117 each
    res = alloc.allocate([0.0, 0.0, 1000.0, 0.0])
    assert res.saturated
    np.testing.assert_allclose(res.tau_achieved, [0, 0, 234.0, 0], atol=1e-9)
    res = alloc.allocate([0.0, 0.0, -1000.0, 0.0])
    np.testing.assert_allclose(res.tau_achieved, [0, 0, -190.0, 0], atol=1e-9)


def test_normalization_asymmetric(alloc):
    f = np.array([117.0, -95.0, 58.5, -47.5, 0.0, 10.0])
    u = alloc.normalize(f)
    np.testing.assert_allclose(u, [1.0, -1.0, 0.5, -0.5, 0.0, 10.0 / 117.0])
    np.testing.assert_allclose(u, VEH.thrust_to_normalized(f))
    np.testing.assert_allclose(alloc.denormalize(u), f)
    assert isinstance(
        make_allocator('pseudo-inverse', VEH.B, VEH.f_min, VEH.f_max), PseudoInverseAllocator
    )


@pytest.mark.parametrize('hz', [10.0, 50.0, 200.0])
def test_slew_rate_independent_of_loop_rate(hz):
    sl = RateLimiter(1.5, 6)
    dt = 1.0 / hz
    n = int(round(0.5 / dt))
    target = np.array([1.0, -1.0, 1.0, -1.0, 0.3, 0.0])
    ts, ys = [], []
    for k in range(n + 1):
        t = 100.0 + k * dt
        ys.append(sl.update(t, target))
        ts.append(t)
    ys = np.array(ys)
    rate = (ys[-1] - ys[0]) / (ts[-1] - ts[0])
    np.testing.assert_allclose(rate[:4], [1.5, -1.5, 1.5, -1.5], rtol=1e-9)
    # small change passes once reached
    assert ys[-1, 4] == pytest.approx(0.3)
    assert np.all(np.abs(np.diff(ys, axis=0)) <= 1.5 * dt + 1e-12)


def test_slew_reset_and_out_of_order():
    sl = RateLimiter(1.5, 6)
    sl.update(0.0, np.ones(6))
    y = sl.update(0.1, np.ones(6))
    np.testing.assert_allclose(y, 0.15)
    np.testing.assert_allclose(sl.update(0.1, np.ones(6)), 0.15)  # duplicate: hold
    np.testing.assert_allclose(sl.update(0.05, np.ones(6)), 0.15)  # out of order: hold
    np.testing.assert_allclose(sl.update(0.2, np.ones(6)), 0.30)
    sl.reset()
    np.testing.assert_allclose(sl.y, 0.0)
    np.testing.assert_allclose(sl.update(5.0, np.ones(6)), 0.0)  # first after reset: hold
    np.testing.assert_allclose(sl.update(5.1, np.ones(6)), 0.15)
