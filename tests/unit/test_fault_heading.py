"""Fault heading (rov_dp_controller/fault_heading.py): the heading to hold after a flagged
thruster fault, and the environmental force estimate it uses."""

import math

import numpy as np
import pytest

from rov_dp_controller.allocation import DegradedAllocator, holding_headings, make_allocator
from rov_dp_controller.fault_heading import (
    EnvironmentForceFilter,
    body_to_ned_force,
    fault_heading,
    forced_yaw_moment,
    holdable_heading,
    wrap_deg,
)
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

CURRENT = [50.0, 50.0]  # the station-keeping scenario's current (NED force, N)


@pytest.fixture(scope='module')
def base():
    v = load_vehicle(DEFAULT_VEHICLE_FILE)
    return make_allocator('bounded-lsq', v.B, v.f_min, v.f_max, priority=[2, 2, 1, 1])


def _dead(base, i):
    e = np.ones(6)
    e[i - 1] = 0.0
    return DegradedAllocator(base, e, priority=[1, 1, 1, 2])


def test_sectors_rule():
    sec = [(-145.0, -73.0), (49.0, 98.0)]
    assert holdable_heading(sec, 0.0, 15.0) == 64.0  # nearest: 49 + 15
    assert holdable_heading(sec, 70.0, 15.0) == 70.0  # inside with margin: unchanged
    assert holdable_heading(sec, 90.0, 15.0) == 83.0  # holdable, but within the margin
    assert holdable_heading(sec, -170.0, 15.0) == -130.0
    assert holdable_heading(sec, -20.0, 15.0) == pytest.approx(-88.0)  # -73 - 15
    assert holdable_heading(sec, 170.0, 15.0) == -130.0  # across +-180
    assert holdable_heading(sec, 0.0, 0.0) == 49.0
    assert holdable_heading([], 0.0, 15.0) is None
    assert holdable_heading([(-180.0, 179.0)], 33.0, 15.0) == 33.0  # the whole circle
    # a sector narrower than 2 margins: its centre
    assert holdable_heading([(-175.0, -163.0)], 0.0, 15.0) == -169.0
    # a sector across +-180 (lo below -180)
    assert holdable_heading([(-208.0, -152.0)], 150.0, 15.0) == 167.0
    assert holdable_heading([(-208.0, -152.0)], -100.0, 15.0) == -167.0
    with pytest.raises(ValueError):
        holdable_heading([], 0.0, -1.0)


def test_wrap():
    assert wrap_deg(190.0) == -170.0
    assert wrap_deg(-180.0) == -180.0
    assert wrap_deg(180.0) == -180.0


@pytest.mark.parametrize('i', [1, 2, 3, 4])
def test_fault_heading_holds(base, i):
    alloc = _dead(base, i)
    h = fault_heading(alloc, CURRENT, 0.0, 15.0)
    sec = holding_headings(alloc, CURRENT)
    if i in (2, 3):
        assert h == 0.0  # holdable at heading 0 already
        return
    assert h != 0.0
    assert any(lo + 15.0 - 1e-9 <= h <= hi - 15.0 + 1e-9 for lo, hi in sec), (h, sec)
    # the demand at the new heading is met exactly
    c, s = math.cos(math.radians(h)), math.sin(math.radians(h))
    tau = np.array([-(c * 50 + s * 50), -(-s * 50 + c * 50), 0.0, 0.0])
    assert np.allclose(alloc.allocate(tau).tau_achieved, tau, atol=1e-6)
    assert h == (64.0 if i == 1 else -72.0)


def test_fault_heading_none_and_zero_force(base):
    alloc = _dead(base, 1)
    assert fault_heading(alloc, [5000.0, 0.0], 0.0) is None  # far beyond every thruster
    assert fault_heading(alloc, [0.0, 0.0], 12.0) == 12.0


def test_stuck_thruster(base):
    e = np.ones(6)
    e[0] = 0.0
    s = np.zeros(6)
    s[0] = 0.5
    h = fault_heading(DegradedAllocator(base, e, s), CURRENT, 0.0, 15.0)
    assert h is not None and abs(abs(h) - 167.0) < 1e-9


def test_environment_filter():
    f = EnvironmentForceFilter(30.0)
    assert f.force is None
    psi = math.radians(30.0)
    F = np.array([50.0, 50.0])
    # the command that balances F at heading psi: [X, Y] = -R^T F
    c, s = math.cos(psi), math.sin(psi)
    xy = -np.array([c * F[0] + s * F[1], -s * F[0] + c * F[1]])
    assert np.allclose(-body_to_ned_force(psi, *xy), F)
    rng = np.random.default_rng(1)
    for k in range(3000):
        n = rng.normal(0.0, 10.0, 2)
        f.update(0.02 * k, psi, xy[0] + n[0], xy[1] + n[1])
    assert np.allclose(f.force, F, atol=2.0)
    # a fresh filter is the mean from the start (no bias towards 0)
    g = EnvironmentForceFilter(30.0)
    for k in range(50):
        g.update(0.02 * k, psi, *xy)
    assert np.allclose(g.force, F)
    # frozen: no updates; a gap restarts the time base without a jump
    g.freeze()
    g.update(10.0, 0.0, 1000.0, 0.0)
    assert np.allclose(g.force, F)
    g.thaw()
    g.update(20.0, psi, 0.0, 0.0)
    assert np.allclose(g.force, F)
    g.update(20.02, psi, 0.0, 0.0)
    assert not np.allclose(g.force, F)
    with pytest.raises(ValueError):
        EnvironmentForceFilter(0.0)


def test_direction():
    sec = [(-145.0, -73.0), (49.0, 98.0)]
    assert holdable_heading(sec, 0.0, 15.0, direction=-1) == pytest.approx(-88.0)
    assert holdable_heading(sec, 0.0, 15.0, direction=1) == 64.0
    assert holdable_heading(sec, 70.0, 15.0, direction=-1) == 70.0  # holdable: unchanged
    # the first sector that way is more than 180 deg away: the nearest
    assert holdable_heading([(49.0, 98.0)], 40.0, 15.0, direction=-1) == 64.0


def test_forced_direction(base):
    # thruster 4 dead at heading 0: the forced yaw moment turns the vehicle negative, into the
    # sector -148..-57 (not the nearer 52..110)
    alloc = _dead(base, 4)
    assert forced_yaw_moment(alloc, CURRENT, 0.0) < -1.0
    assert fault_heading(alloc, CURRENT, 0.0, 15.0) == -72.0
    alloc = _dead(base, 1)
    assert forced_yaw_moment(alloc, CURRENT, 0.0) > 1.0
    assert fault_heading(alloc, CURRENT, 0.0, 15.0) == 64.0
    assert forced_yaw_moment(alloc, CURRENT, 75.0) == pytest.approx(0.0, abs=1e-6)


def test_least_residual_heading_when_no_heading_holds(base):
    """Thruster 4 stuck at +50 % in the 70 N current of station keeping (issue 17): no heading
    holds the force exactly, and then fault_heading(best_effort) is where the thrusters left
    come closest, a residual of a fraction of a newton (the vehicle drifted 0.85 m at the
    setpoint heading kept before)."""
    from rov_dp_controller.allocation import least_residual_heading

    e, st = np.ones(6), np.zeros(6)
    e[3], st[3] = 0.0, 0.5
    d = DegradedAllocator(base, e, st, priority=[1, 1, 1, 1])
    F = [48.2, 50.1]
    assert holding_headings(d, F) == []
    assert fault_heading(d, F, 0.3) is None
    h, rf, rn = least_residual_heading(d, F)
    assert fault_heading(d, F, 0.3, best_effort=True) == h
    assert -180.0 <= h < 180.0 and rf < 0.5 and rn < 0.5, (h, rf, rn)
    # and it is the minimum: every other heading leaves more
    for deg in range(-180, 180, 10):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        tau = np.array([-(c * F[0] + s * F[1]), -(-s * F[0] + c * F[1]), 0.0, 0.0])
        res = d.allocate(tau).tau_achieved - tau
        assert np.hypot(res[0], res[1]) >= rf - 1e-9 or abs(res[3]) >= rn - 1e-9
    # a holdable case is unchanged by best_effort
    d5 = _dead(base, 1)
    assert fault_heading(d5, CURRENT, 0.0, best_effort=True) == fault_heading(d5, CURRENT, 0.0)
