"""Re-allocation over the thrusters left (thrusters/health): the DegradedAllocator, the pipeline's
set_health, and the health message conversion."""

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from rov_dp_controller.allocation import (
    AllocationPipeline,
    DegradedAllocator,
    holding_headings,
    make_allocator,
    validate_health,
)
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.vehicle import load_vehicle

VEH = load_vehicle()
# the station-keeping load in a 50/50 N current at heading 0, and a few more
TAUS = [
    np.array([-50.0, -50.0, -20.0, 0.0]),
    np.array([-50.0, 50.0, -20.0, 5.0]),
    np.array([30.0, -20.0, 10.0, -3.0]),
    np.array([0.0, 0.0, 40.0, 0.0]),
]


def _alloc(name='bounded-lsq'):
    return make_allocator(name, VEH.B, VEH.f_min, VEH.f_max, priority=[2, 2, 1, 1])


def _feasible(e, tau):
    """The demand can be met by the thrusters left (effort e) within their limits."""
    from scipy.optimize import linprog

    cols = np.flatnonzero(e > 0)
    res = linprog(
        np.zeros(cols.size),
        A_eq=VEH.B[:, cols],
        b_eq=tau,
        bounds=list(zip(e[cols] * VEH.f_min[cols], e[cols] * VEH.f_max[cols])),
    )
    return res.status == 0


@pytest.mark.parametrize('name', ['bounded-lsq', 'pseudo-inverse'])
@pytest.mark.parametrize('dead', range(6))
def test_dead_thruster_gets_zero_and_demand_met_when_feasible(name, dead):
    e = np.ones(6)
    e[dead] = 0.0
    d = DegradedAllocator(_alloc(name), e)
    n_feasible = 0
    for tau in TAUS:
        r = d.allocate(tau)
        assert r.f[dead] == 0.0
        assert np.all(r.f <= VEH.f_max + 1e-9) and np.all(r.f >= VEH.f_min - 1e-9)
        np.testing.assert_allclose(r.tau_achieved, VEH.B @ (e * r.f), atol=1e-9)
        if _feasible(e, tau) and name == 'bounded-lsq':
            n_feasible += 1
            np.testing.assert_allclose(r.tau_achieved, tau, atol=1e-6)
    if name == 'bounded-lsq':
        assert n_feasible >= 2


def test_dead_vertical_thruster_other_one_carries_heave():
    e = np.array([1, 1, 1, 1, 0, 1.0])
    r = DegradedAllocator(_alloc(), e).allocate(np.array([0.0, 0.0, 60.0, 0.0]))
    assert r.f[4] == 0.0 and r.f[5] == pytest.approx(60.0)


def test_half_efficiency_thruster_is_commanded_up():
    base = _alloc()
    tau = TAUS[0]
    healthy = base.allocate(tau)
    e = np.array([1.0, 0.5, 1, 1, 1, 1])
    r = DegradedAllocator(base, e).allocate(tau)
    delivered = e * r.f
    np.testing.assert_allclose(VEH.B @ delivered, tau, atol=1e-6)  # the allocation accounts
    np.testing.assert_allclose(r.tau_achieved, tau, atol=1e-6)
    assert abs(r.f[1]) > abs(delivered[1])  # commanded above what it delivers
    # the healthy command would fall short on the weak thruster
    assert np.linalg.norm(VEH.B @ (e * healthy.f) - tau) > 1.0
    # within its limits even when the demand saturates it
    big = DegradedAllocator(base, e).allocate(np.array([150.0, 100.0, 0.0, 10.0]))
    assert VEH.f_min[1] - 1e-9 <= big.f[1] <= VEH.f_max[1] + 1e-9


def test_stuck_thruster_force_is_subtracted():
    base = _alloc()
    stuck = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    e = np.array([1.0, 1.0, 0.0, 1.0, 1.0, 1.0])
    d = DegradedAllocator(base, e, stuck)
    f_s = 0.5 * VEH.f_max[2]
    tau = np.array([20.0, 10.0, -10.0, 2.0])
    r = d.allocate(tau)
    assert r.f[2] == 0.0  # no command to the stuck thruster
    np.testing.assert_allclose(VEH.B @ r.f + VEH.B[:, 2] * f_s, tau, atol=1e-6)
    np.testing.assert_allclose(r.tau_achieved, tau, atol=1e-6)


def test_all_dead_gives_zero():
    r = DegradedAllocator(_alloc(), np.zeros(6)).allocate(TAUS[0])
    assert np.all(r.f == 0.0)
    assert np.all(r.tau_achieved == 0.0)


@pytest.mark.parametrize(
    'effort, stuck',
    [
        ([1, 1, 1], None),
        ([1, 1, 1, 1, 1, np.nan], None),
        ([1, 1, 1, 1, 1, 1.5], None),
        ([1, 1, 1, 1, 1, -0.1], None),
        ([1, 1, 1, 1, 1, 1], [0.5, 0, 0, 0, 0, 0]),  # stuck but effort 1
        ([0, 1, 1, 1, 1, 1], [2.0, 0, 0, 0, 0, 0]),
    ],
)
def test_validate_health_rejects(effort, stuck):
    assert validate_health(effort, stuck, 6) is not None
    with pytest.raises(ValueError):
        DegradedAllocator(_alloc(), effort, stuck)


def test_pipeline_set_health_and_back():
    base = _alloc()
    p = AllocationPipeline(base, slew_rate=1000.0)
    tau = TAUS[0]
    p.step(0.0, tau)
    u0, _, _ = p.step(1.0, tau)
    assert p.set_health([1, 0, 1, 1, 1, 1]) == 'thruster_2 dead'
    u1, ach, reason = p.step(1.02, tau)
    assert reason is None and u1[1] == 0.0 and p.slew.y[1] == 0.0  # 0 at once, not slewed
    np.testing.assert_allclose(ach, tau, atol=1e-6)
    with pytest.raises(ValueError):
        p.set_health([1, np.nan, 1, 1, 1, 1])
    assert p.alloc.describe() == 'thruster_2 dead'  # the previous health stays
    assert p.set_health(np.ones(6)) == 'healthy'
    assert p.alloc is base
    u2, _, _ = p.step(2.0, tau)
    np.testing.assert_array_equal(u2, u0)
    assert p.set_health([0.5, 1, 1, 1, 1, 1]) == 'thruster_1 at 0.50'
    assert p.set_health([0, 1, 1, 1, 1, 1], [0.5, 0, 0, 0, 0, 0]) == 'thruster_1 stuck at +0.50'


# ------------------------------------------------------------------ the message
def test_health_message_round_trip_and_order():
    m = cv.thruster_health_to_msg(3.5, [1, 0.5, 0, 1, 1, 1], [0, 0, 0.5, 0, 0, 0])
    assert list(m.name) == list(c.THRUSTER_NAMES)
    t, e, s = cv.thruster_health_from_msg(m)
    assert t == 3.5
    np.testing.assert_array_equal(e, [1, 0.5, 0, 1, 1, 1])
    np.testing.assert_array_equal(s, [0, 0, 0.5, 0, 0, 0])
    assert list(cv.thruster_health_to_msg(0.0, np.ones(6)).position) == []
    r = JointState(name=list(reversed(c.THRUSTER_NAMES)), effort=[0.0, 1, 1, 1, 1, 1])
    _, e, s = cv.thruster_health_from_msg(r)
    np.testing.assert_array_equal(e, [1, 1, 1, 1, 1, 0.0])
    np.testing.assert_array_equal(s, np.zeros(6))


@pytest.mark.parametrize(
    'kw',
    [
        dict(name=[], effort=[1.0] * 6),
        dict(name=list(c.THRUSTER_NAMES[:5]) + ['thruster_9'], effort=[1.0] * 6),
        dict(name=list(c.THRUSTER_NAMES[:5]) + ['thruster_1'], effort=[1.0] * 6),
        dict(name=list(c.THRUSTER_NAMES), effort=[1.0] * 5),
        dict(name=list(c.THRUSTER_NAMES), effort=[1.0] * 5 + [float('nan')]),
        dict(name=list(c.THRUSTER_NAMES), effort=[1.0] * 5 + [1.2]),
        dict(name=list(c.THRUSTER_NAMES), effort=[1.0] * 6, position=[0.0] * 3),
        dict(name=list(c.THRUSTER_NAMES), effort=[1.0] * 6, position=[0.5] + [0.0] * 5),
        dict(name=list(c.THRUSTER_NAMES), effort=[0.0] + [1.0] * 5, position=[1.5] + [0.0] * 5),
    ],
)
def test_bad_health_messages_rejected(kw):
    with pytest.raises(cv.MessageError):
        cv.thruster_health_from_msg(JointState(**kw))


def test_holding_headings_after_a_dead_thruster():
    base = _alloc()
    assert holding_headings(base, [50.0, 50.0], step_deg=5.0) == [(-180.0, 175.0)]
    e = np.ones(6)
    e[1] = 0.0  # thruster 2: the 50/50 N current can be held at every heading
    assert holding_headings(DegradedAllocator(base, e), [50.0, 50.0], step_deg=5.0) == [
        (-180.0, 175.0)
    ]
    e = np.ones(6)
    e[0] = 0.0  # thruster 1: only two heading sectors, heading 0 is not one of them
    r = holding_headings(DegradedAllocator(base, e), [50.0, 50.0], step_deg=1.0)
    assert r == [(-145.0, -73.0), (49.0, 98.0)]
    stuck = np.array([0.5, 0, 0, 0, 0, 0])
    (w,) = holding_headings(DegradedAllocator(base, e, stuck), [50.0, 50.0], step_deg=1.0)
    assert w[0] < -180.0 < w[1]  # one sector across +-180 deg


def test_degraded_priority_gives_way_in_yaw_when_out_of_reach():
    e = np.array([0.0, 1, 1, 1, 1, 1])
    tau = TAUS[0]  # out of reach of thrusters 2-4 with zero yaw moment
    held = DegradedAllocator(_alloc(), e).allocate(tau)  # the base priorities: yaw first
    assert held.tau_achieved[3] == pytest.approx(0.0, abs=1e-9)
    p = AllocationPipeline(_alloc(), degraded_priority=[1, 1, 1, 2])
    p.set_health(e)
    pos = p.alloc.allocate(tau)  # position first: the force comes closer, yaw gives way
    err = np.linalg.norm
    assert err(pos.tau_achieved[:2] - tau[:2]) < 0.5 * err(held.tau_achieved[:2] - tau[:2])
    assert abs(pos.tau_achieved[3]) > 1.0
    reach = np.array([-50.0, 50.0, -20.0, 0.0])  # within reach: the same either way
    assert _feasible(e, reach)
    ok = DegradedAllocator(_alloc(), e).allocate(reach)
    np.testing.assert_allclose(ok.tau_achieved, reach, atol=1e-6)
    np.testing.assert_allclose(p.alloc.allocate(reach).f, ok.f, atol=1e-6)
