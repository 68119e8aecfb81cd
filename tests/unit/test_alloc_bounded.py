"""Unit tests of the bounded (prioritized) least-squares allocator, thrust curves and the
allocation pipeline (issue 7). Timing is measured by scripts/bench_allocation.py, not here."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from rov_dp_controller.allocation import (
    AllocationPipeline,
    BoundedLsqAllocator,
    PseudoInverseAllocator,
    ThrustCurve,
    VehicleCurve,
    load_thrust_curves,
    make_allocator,
    make_thrust_curve,
)
from rov_msgs_py.vehicle import load_vehicle

VEH = load_vehicle()
B, LO, HI = VEH.B, VEH.f_min, VEH.f_max
PRIO = [2, 2, 1, 1]
L1 = [2, 3]  # Z, N
L2 = [0, 1]  # X, Y


@pytest.fixture(scope='module')
def blsq():
    return BoundedLsqAllocator(B, LO, HI, priority=PRIO)


@pytest.fixture(scope='module')
def pinv():
    return PseudoInverseAllocator(B, LO, HI, priority=PRIO)


def _ref(A, b):
    r = lsq_linear(A, b, bounds=(LO, HI), method='bvls', tol=1e-13, lsq_solver='exact')
    return r.x, float(np.linalg.norm(r.fun))


def _infeasible(rng, n):
    out = []
    while len(out) < n:
        tau = rng.uniform(-1, 1, 4) * np.array([700.0, 700.0, 400.0, 250.0])
        if _ref(B, tau)[1] > 1e-6 * np.linalg.norm(tau):
            out.append(tau)
    return out


def test_factory_and_choices():
    assert isinstance(make_allocator('bounded-lsq', B, LO, HI), BoundedLsqAllocator)
    with pytest.raises(ValueError):
        make_allocator('nope', B, LO, HI)
    with pytest.raises(ValueError):
        BoundedLsqAllocator(B, LO, HI, priority=[0, 1, 1, 1])


def test_blocks_split_heave_from_horizontal(blsq):
    got = sorted((tuple(b.rows), tuple(b.cols)) for b in blsq.blocks)
    assert got == [((0, 1, 3), (0, 1, 2, 3)), ((2,), (4, 5))]


def test_feasible_reproduced_exactly_min_norm(blsq):
    rng = np.random.default_rng(0)
    for _ in range(300):
        tau = B @ (rng.uniform(LO, HI) * rng.uniform(0, 1))
        res = blsq.allocate(tau)
        np.testing.assert_allclose(B @ res.f, tau, atol=1e-6 * max(1.0, np.linalg.norm(tau)))
        assert np.all(res.f <= HI + 1e-9) and np.all(res.f >= LO - 1e-9)


def test_feasible_but_pinv_infeasible_is_exact(blsq):
    """Wrenches the min-norm solution cannot reach within bounds, but other thrust vectors can:
    the enumeration finds an exact one (pseudo-inverse scaling would shrink them)."""
    rng = np.random.default_rng(1)
    n = 0
    for _ in range(3000):
        f = rng.uniform(LO, HI)
        tau = B @ f
        if np.all((blsq.B_pinv @ tau <= HI) & (blsq.B_pinv @ tau >= LO)):
            continue
        res = blsq.allocate(tau)
        np.testing.assert_allclose(B @ res.f, tau, atol=1e-6 * np.linalg.norm(tau))
        n += 1
    assert n > 50


def test_limits_always_respected_asymmetric(blsq):
    rng = np.random.default_rng(2)
    for tau in _infeasible(rng, 200):
        f = blsq.allocate(tau).f
        assert np.all(f <= HI + 1e-12) and np.all(f >= LO - 1e-12)
    # pure heave beyond the limits: 2 x 117 down, 2 x 95 up
    np.testing.assert_allclose(
        blsq.allocate([0, 0, 1000.0, 0]).tau_achieved, [0, 0, 234, 0], atol=1e-9
    )
    np.testing.assert_allclose(
        blsq.allocate([0, 0, -1000.0, 0]).tau_achieved, [0, 0, -190, 0], atol=1e-9
    )


def test_priority_level_is_optimal_and_met_when_feasible_alone(blsq):
    rng = np.random.default_rng(3)
    alone = 0
    for tau in _infeasible(rng, 300):
        f = blsq.allocate(tau).f
        e1 = np.linalg.norm(B[L1] @ f - tau[L1])
        _, e1_ref = _ref(B[L1], tau[L1])
        assert e1 <= e1_ref + 1e-7 * max(1.0, np.linalg.norm(tau[L1]))
        if e1_ref < 1e-9:
            alone += 1
            assert e1 <= 1e-6 * max(1.0, np.linalg.norm(tau[L1]))
    assert alone > 50


def test_second_level_optimal_given_first(blsq):
    """Level 2 is minimal among thrusts that keep level 1: compare with scipy on the stacked
    problem with a very heavy level-1 weight (its level-2 error cannot be lower by more than
    the tiny level-1 slack it buys)."""
    rng = np.random.default_rng(4)
    for tau in _infeasible(rng, 100):
        f = blsq.allocate(tau).f
        e1, e2 = (np.linalg.norm(B[ix] @ f - tau[ix]) for ix in (L1, L2))
        wt = np.array([1.0, 1.0, 1e5, 1e5])
        x, _ = _ref(wt[:, None] * B, wt * tau)
        r1, r2 = (np.linalg.norm(B[ix] @ x - tau[ix]) for ix in (L1, L2))
        assert e1 <= r1 + 1e-6
        assert e2 <= r2 + 1e-3 * max(1.0, np.linalg.norm(tau))


def test_never_worse_than_clip_and_better_on_average(blsq, pinv):
    rng = np.random.default_rng(5)
    imp = []
    for tau in _infeasible(rng, 300):
        eb = blsq.weighted_error(tau, blsq.allocate(tau).f)
        ep = pinv.weighted_error(tau, pinv.allocate(tau).f)
        assert eb <= ep * (1 + 1e-9) + 1e-9
        imp.append(1 - eb / ep)
    assert np.mean(imp) >= 0.3


def test_null_space_min_norm_regularisation(blsq):
    """Among thrusts achieving the same wrench within bounds, ours has the least norm: random
    null-space perturbations that stay within the bounds never reduce ||f||."""
    rng = np.random.default_rng(6)
    _, _, vt = np.linalg.svd(B)
    N = vt[4:].T  # (6, 2) null space of B
    for tau in _infeasible(rng, 50):
        f = blsq.allocate(tau).f
        for _ in range(50):
            g = f + N @ rng.normal(size=2) * rng.uniform(0.01, 5)
            if np.all(g <= HI) and np.all(g >= LO):
                assert g @ g >= f @ f - 1e-6


def test_no_nan_for_4dof_commands(blsq):
    for tau in ([0, 0, 0, 0], [1e-12, 0, 0, 0], [2000, 2000, 2000, 1000], [-5, 0, 0, 0]):
        r = blsq.allocate(tau)
        assert np.all(np.isfinite(r.f))


def test_linear_curve_matches_vehicle():
    c = ThrustCurve.linear(LO, HI)
    u = np.array([-1.0, -0.5, 0.0, 0.3, 1.0, 0.7])
    np.testing.assert_allclose(c.to_thrust(u), VEH.normalized_to_thrust(u))
    np.testing.assert_allclose(c.to_normalized(VEH.normalized_to_thrust(u)), u)
    assert load_thrust_curves(None, LO, HI).is_linear
    assert make_thrust_curve('linear', VEH).is_linear


def test_table_thrust_curve(tmp_path):
    import yaml

    from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

    d = yaml.safe_load(open(DEFAULT_VEHICLE_FILE))
    d['thrusters'][0]['thrust_curve'] = {
        'u': [-1, -0.5, 0, 0.5, 1],
        'thrust_n': [-95, -30, 0, 40, 117],
    }
    p = tmp_path / 'v.yaml'
    p.write_text(yaml.safe_dump(d))
    c = load_thrust_curves(str(p), LO, HI)
    assert not c.is_linear
    np.testing.assert_allclose(c.to_thrust([0.5, 0.5, 0, 0, 0, 0])[:2], [40.0, 58.5])
    np.testing.assert_allclose(
        c.to_normalized([40.0, 58.5, 0, 0, 0, -95])[[0, 1, 5]], [0.5, 0.5, -1.0]
    )
    u = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(c.to_normalized(c.to_thrust(u)), u, atol=1e-12)
    d['thrusters'][0]['thrust_curve']['thrust_n'][-1] = 100
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError):
        load_thrust_curves(str(p), LO, HI)


def test_vehicle_six_dof_curve_roundtrip():
    if getattr(VEH, 'six_dof', None) is None:
        pytest.skip('vehicle file has no 6-DOF thruster model')
    c = make_thrust_curve('vehicle', VEH)
    assert isinstance(c, VehicleCurve)
    f = np.array([100.0, -80.0, 5.0, -3.0, 117.0, -95.0])
    np.testing.assert_allclose(c.to_thrust(c.to_normalized(f)), f, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize('hz', [10.0, 50.0, 200.0])
def test_pipeline_slew_on_output(hz):
    pipe = AllocationPipeline(make_allocator('bounded-lsq', B, LO, HI, priority=PRIO), 1.5)
    dt = 1.0 / hz
    us = []
    for k in range(int(round(0.4 / dt)) + 1):
        u, ach, reason = pipe.step(5.0 + k * dt, [400.0, 0.0, 200.0, 0.0])
        assert reason is None
        us.append(u)
    us = np.array(us)
    assert np.max(np.abs(np.diff(us, axis=0))) <= 1.5 * dt * (1 + 1e-9)
    rate = np.max(np.abs(us[-1] - us[0])) / 0.4
    assert rate == pytest.approx(1.5, rel=0.01)
    np.testing.assert_allclose(ach, B @ VEH.normalized_to_thrust(us[-1]))


def test_pipeline_safety_and_gate():
    pipe = AllocationPipeline(
        make_allocator('bounded-lsq', B, LO, HI, priority=PRIO),
        1.5,
        [2000.0, 2000.0, 2000.0, 1000.0],
    )
    pipe.step(0.0, [100.0, 0, 0, 0])
    u, _, r = pipe.step(0.1, [100.0, 0, 0, 0])
    assert r is None and np.any(u != 0)
    for bad in ([np.nan, 0, 0, 0], [np.inf, 0, 0, 0], [0, 0, 0, 1e4]):
        u, ach, r = pipe.step(0.2, bad)
        assert r and np.all(u == 0) and np.all(ach == 0)
        assert np.all(pipe.slew.y == 0)
    pipe.thrusters_enabled = False
    u, _, r = pipe.step(0.3, [100.0, 0, 0, 0])
    assert r == 'thrusters disabled' and np.all(u == 0)
    pipe.thrusters_enabled = True
    pipe.step(0.4, [100.0, 0, 0, 0])  # first after reset: holds zero
    u, _, _ = pipe.step(0.5, [100.0, 0, 0, 0])
    assert np.max(np.abs(u)) == pytest.approx(0.15)


def test_achieved_wrench_follows_the_thruster_lag():
    """With the 6-DOF plant's first-order thruster lag, the achieved wrench rises as
    1 - exp(-t / T) after a step, independent of the update rate; without it, at once."""
    import math

    from rov_dp_controller.allocation import AllocationPipeline, make_allocator
    from rov_msgs_py.vehicle import load_vehicle

    v = load_vehicle()
    alloc = make_allocator('pseudo-inverse', v.B, v.f_min, v.f_max)
    tau = np.array([40.0, 0.0, 0.0, 0.0])
    for rate in (10.0, 50.0, 200.0):
        pipe = AllocationPipeline(alloc, slew_rate=1e6, lag_time_constant_s=0.2)
        pipe.zero()
        n = int(round(0.4 * rate))
        for k in range(n + 1):
            _, ach, reason = pipe.step(k / rate, tau)
        assert reason is None
        # the first sample after a reset starts the lag from zero thrust at t = 0
        np.testing.assert_allclose(ach[0], 40.0 * (1.0 - math.exp(-0.4 / 0.2)), rtol=1e-9)
    pipe = AllocationPipeline(alloc, slew_rate=1e6)
    pipe.zero()
    _, ach, _ = pipe.step(0.0, tau)
    _, ach, _ = pipe.step(0.02, tau)
    np.testing.assert_allclose(ach, tau, atol=1e-9)
