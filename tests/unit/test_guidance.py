"""rov_dp_controller.guidance without ROS: the speed profiles, the go-to and path references
(limits, smoothness, ending at rest, staying on the path, headings, progress), the survey
patterns and the assisted-flying reference (ramp, braking capture without going back, holds,
free axes, the fence)."""

import math

import numpy as np
import pytest

from rov_dp_controller import guidance as gd
from rov_dp_controller.guidance.profile import MIN_BRAKE_S, CosineBrake, RestToRest
from rov_msgs_py.kinematics import wrap_angle

DT = 0.02


def _sample(plan, dt=DT, extra=2.0):
    ts = np.arange(0.0, plan.duration + extra, dt)
    r = [plan.at(t) for t in ts]
    return ts, np.array([x[0] for x in r]), np.array([x[1] for x in r]), np.array([x[2] for x in r])


def _unwrap(eta):
    out = eta.copy()
    out[:, 3] = np.unwrap(eta[:, 3])
    return out


@pytest.mark.parametrize('length', [10.0, 0.5, 0.0])
def test_rest_to_rest_limits_and_end(length):
    p = RestToRest(length, 0.3, 0.1)
    ts = np.arange(0.0, p.duration + 1.0, 0.001)
    s, v, a = np.array([p.at(t) for t in ts]).T
    assert s[-1] == length and v[-1] == 0.0 and a[-1] == 0.0
    assert v.max() <= 0.3 + 1e-12 and np.abs(a).max() <= 0.1 + 1e-12
    assert np.all(np.diff(s) >= -1e-12)  # never backwards
    # speed continuous (no step beyond what the acceleration limit allows in one sample)
    assert np.abs(np.diff(v)).max() <= 0.1 * 0.001 * 1.001
    # the velocity is the derivative of the distance
    np.testing.assert_allclose(np.gradient(s, ts)[1:-1], v[1:-1], atol=2e-4)
    if length == 10.0:
        assert p.v_peak == 0.3 and p.duration == pytest.approx(
            2 * math.pi * 0.3 / 0.2 + (10.0 - 2 * math.pi * 0.09 / 0.4) / 0.3
        )
    elif length == 0.5:  # too short for 0.3 m/s: peaks below
        assert p.v_peak == pytest.approx(math.sqrt(2 * 0.1 * 0.5 / math.pi)) and p.v_peak < 0.3


def test_cosine_brake_stops_at_half_v_t():
    b = CosineBrake(-0.4, 0.2)
    assert b.duration == pytest.approx(math.pi * 0.4 / 0.4) and b.stop == pytest.approx(
        -0.2 * b.duration
    )
    ts = np.linspace(0.0, b.duration, 2001)
    s, v, a = np.array([b.at(t) for t in ts]).T
    assert v[0] == -0.4 and v[-1] == 0.0 and s[-1] == pytest.approx(b.stop)
    assert np.abs(a).max() <= 0.2 + 1e-12 and np.all(np.diff(s) <= 1e-12)


def test_goto_from_rest_limits_smooth_and_at_rest_on_the_goal():
    lim = gd.Limits(speed=0.3, accel=0.1, yaw_rate=math.radians(10), yaw_accel=math.radians(5))
    goal = [6.0, -8.0, 7.0, math.radians(120.0)]
    plan = gd.goto_plan([0.0, 0.0, 5.0, math.radians(-100.0)], [0, 0, 0, 0], goal, lim)
    ts, eta, v, a = _sample(plan)
    np.testing.assert_allclose(eta[-1], goal, atol=1e-12)
    assert not np.any(v[-1]) and not np.any(a[-1]) and plan.done(ts[-1])
    speed = np.linalg.norm(v[:, :3], axis=1)
    assert speed.max() <= 0.3 + 1e-9 and np.linalg.norm(a[:, :3], axis=1).max() <= 0.1 + 1e-9
    assert np.abs(v[:, 2]).max() <= lim.vertical_speed + 1e-9
    assert np.abs(v[:, 3]).max() <= math.radians(10) + 1e-9
    # straight line, never past the goal, yaw along the shortest turn (-100 -> 120 via 180)
    d = np.array(goal[:3]) - eta[0, :3]
    along = (eta[:, :3] - eta[0, :3]) @ d / np.linalg.norm(d)
    assert np.all(np.diff(along) >= -1e-12) and along.max() <= np.linalg.norm(d) + 1e-9
    off = eta[:, :3] - eta[0, :3] - np.outer(along, d / np.linalg.norm(d))
    assert np.abs(off).max() < 1e-9
    yaw = _unwrap(eta)[:, 3]
    assert yaw[-1] - yaw[0] == pytest.approx(math.radians(-140.0))
    # consistent derivatives, no velocity step
    ue = _unwrap(eta)
    np.testing.assert_allclose(np.gradient(ue, DT, axis=0)[1:-1], v[1:-1], atol=2e-3)
    assert np.abs(np.diff(v, axis=0)).max() <= 0.1 * DT * 1.01


def test_goto_from_a_moving_reference_starts_at_its_velocity_and_brakes_first():
    v0 = np.array([0.3, 0.1, 0.0, 0.05])
    plan = gd.goto_plan([1.0, 2.0, 5.0, 0.0], v0, [1.0, 2.0, 5.0, 0.0])
    eta, v, _a = plan.at(0.0)
    np.testing.assert_allclose(v, v0)  # bumpless: the reference's velocity carries on
    ts, eta, v, a = _sample(plan)
    np.testing.assert_allclose(eta[-1], [1.0, 2.0, 5.0, 0.0], atol=1e-12)
    assert np.abs(np.diff(v, axis=0)).max() <= 0.1 * DT * 1.01
    assert eta[:, 0].max() > 1.1  # it stops ahead first, then comes back along the line


def test_limits_are_checked():
    with pytest.raises(ValueError, match='speed'):
        gd.goto_plan([0, 0, 5, 0], None, [1, 0, 5, 0], gd.Limits(speed=0.0))
    with pytest.raises(ValueError, match='waypoints'):
        gd.path_plan([0, 0, 5, 0], None, [[1, 0]], 0.3)
    with pytest.raises(ValueError, match='heading'):
        gd.path_plan([0, 0, 5, 0], None, [[1, 0, 5]], 0.3, heading='sideways')
    with pytest.raises(ValueError, match='fixed heading'):
        gd.path_plan([0, 0, 5, 0], None, [[1, 0, 5]], 0.3, heading='fixed')


def _on_polyline(p, pts):
    best = np.inf
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        L2 = d @ d
        s = 0.0 if L2 == 0 else min(max((p - a) @ d / L2, 0.0), 1.0)
        best = min(best, np.linalg.norm(p - (a + s * d)))
    return best


def test_path_along_heading_stays_on_the_path_and_turns_at_the_waypoints():
    wp = np.array([[5.0, 0.0, 5.0], [5.0, 5.0, 6.0], [0.0, 5.0, 6.0]])
    start = [0.0, 0.0, 5.0, math.radians(30.0)]
    plan = gd.path_plan(start, None, wp, 0.25)
    ts, eta, v, a = _sample(plan, extra=0.5)
    pts = np.vstack([[start[:3]], wp])
    assert max(_on_polyline(p, pts) for p in eta[::10, :3]) < 1e-9  # the reference never cuts
    assert np.linalg.norm(v[:, :3], axis=1).max() <= 0.25 + 1e-9
    assert np.abs(np.diff(v, axis=0)).max() <= 0.1 * DT * 1.01
    np.testing.assert_allclose(eta[-1, :3], wp[-1], atol=1e-12)
    moving = np.linalg.norm(v[:, :3], axis=1) > 1e-6
    # while moving, the heading is the leg's bearing (a horizontal move's direction)
    horiz = moving & (np.hypot(v[:, 0], v[:, 1]) > 1e-6)
    bearing = np.arctan2(v[horiz, 1], v[horiz, 0])
    assert np.abs([wrap_angle(x) for x in eta[horiz, 3] - bearing]).max() < 1e-9
    # turns only at rest (in place)
    turning = np.abs(v[:, 3]) > 1e-9
    assert not np.any(turning & moving)
    assert eta[-1, 3] == pytest.approx(math.pi)


def test_path_fixed_heading_and_facing_a_point():
    wp = np.array([[4.0, 0.0, 5.0], [4.0, 4.0, 5.0]])
    plan = gd.path_plan([0, 0, 5, 0.0], None, wp, 0.3, heading='fixed', heading_value=1.0)
    ts, eta, v, a = _sample(plan)
    moving = np.linalg.norm(v[:, :3], axis=1) > 1e-6
    np.testing.assert_allclose(eta[moving, 3], 1.0)
    point = (10.0, 10.0)
    plan = gd.path_plan([0, 0, 5, 0.0], None, wp, 0.3, heading='point', heading_value=point)
    ts, eta, v, a = _sample(plan)
    moving = np.linalg.norm(v[:, :3], axis=1) > 1e-6
    face = np.arctan2(point[1] - eta[:, 1], point[0] - eta[:, 0])
    assert np.abs([wrap_angle(x) for x in (eta[moving, 3] - face[moving])]).max() < 1e-9
    ue = _unwrap(eta)
    np.testing.assert_allclose(np.gradient(ue[:, 3], DT)[1:-1], v[1:-1, 3], atol=1e-3)
    np.testing.assert_allclose(np.gradient(v[:, 3], DT)[1:-1], a[1:-1, 3], atol=2e-3)


def test_path_progress():
    wp = np.array([[10.0, 0.0, 5.0], [10.0, 10.0, 5.0]])
    plan = gd.path_plan([0, 0, 5, 0.0], None, wp, 0.3, heading='fixed', heading_value=0.0)
    pr = plan.progress(1.0, [3.0, 0.2, 5.0, 0.0])
    assert pr['leg'] == 0 and pr['legs'] == 2 and pr['leg_length_m'] == 10.0
    assert pr['along_track_m'] == pytest.approx(3.0) and pr['cross_track_m'] == pytest.approx(0.2)
    assert pr['time_to_go_s'] == pytest.approx(plan.duration - 1.0)
    # second leg goes East: a point north of it is to port (negative cross-track)
    pr = plan.progress(plan.duration - 1.0, [10.3, 6.0, 5.0, 0.0])
    assert pr['leg'] == 1 and pr['along_track_m'] == pytest.approx(6.0)
    assert pr['cross_track_m'] == pytest.approx(-0.3)
    assert plan.progress(plan.duration + 5.0, [10, 10, 5, 0])['time_to_go_s'] == 0.0


def test_lawnmower_and_transects():
    s = gd.lawnmower((2.0, 3.0), 10.0, 3.0, 90.0, 1.0, 6.0, 0.25)
    assert s.pattern == 'lawnmower' and s.speed == 0.25 and s.heading == 'fixed'
    assert s.heading_value == pytest.approx(math.pi / 2)
    # 4 lines heading East, stepping South (starboard of East), alternating
    expect = [[2, 3], [2, 13], [1, 13], [1, 3], [0, 3], [0, 13], [-1, 13], [-1, 3]]
    np.testing.assert_allclose(s.waypoints[:, :2], expect, atol=1e-12)
    assert np.all(s.waypoints[:, 2] == 6.0)
    assert len(gd.lawnmower((0, 0), 5.0, 2.5, 0.0, 1.0, 5.0, 0.2).waypoints) == 6  # 3 lines
    with pytest.raises(ValueError, match='spacing'):
        gd.lawnmower((0, 0), 5.0, 2.0, 0.0, 0.0, 5.0, 0.2)
    t = gd.transects([((0, 0), (5, 0)), ((5, 2), (0, 2))], 4.0, 0.2)
    np.testing.assert_allclose(t.waypoints, [[0, 0, 4], [5, 0, 4], [5, 2, 4], [0, 2, 4]])
    assert set(gd.PATTERNS) >= {'lawnmower', 'transects'}


def _fly(ref, stick_fn, T, eta0=(0, 0, 5, 0), **kw):
    """The assisted reference alone, the 'vehicle' following it perfectly."""
    eta, nu = np.array(eta0, float), np.zeros(4)
    ref.reset(eta, nu)
    out = []
    for k in range(int(round(T / DT))):
        r = ref.step(DT, stick_fn(k * DT), eta, nu, **kw)
        eta = r[0].copy()
        c, s = math.cos(eta[3]), math.sin(eta[3])
        nu = np.r_[c * r[1][0] + s * r[1][1], -s * r[1][0] + c * r[1][1], r[1][2], r[1][3]]
        out.append((r, list(ref.state)))
    return out


def test_assisted_ramp_release_and_stop_without_going_back():
    ref = gd.AssistedReference()
    lim = ref.limits
    out = _fly(ref, lambda t: (1.0, 0, 0, 0) if t < 10.0 else (0, 0, 0, 0), 20.0)
    n = np.array([o[0][0][0] for o in out])
    vn = np.array([o[0][1][0] for o in out])
    k = int(10.0 / DT)
    assert vn.max() == pytest.approx(lim.velocity[0], abs=1e-6)
    assert np.abs(np.diff(vn[:k])).max() <= lim.accel[0] * DT * 1.0001  # the ramp
    assert np.abs(np.diff(vn[k:])).max() <= lim.brake_accel[0] * DT * 1.0001  # the brake
    assert out[k][1][0] == 'brake' and out[-1][1][0] == 'hold'
    assert np.all(np.diff(n[k:]) >= -1e-12)  # no going back
    stop = n[-1] - n[k - 1]
    v0 = lim.velocity[0]
    assert stop == pytest.approx(math.pi * v0 * v0 / (4 * lim.brake_accel[0]), rel=0.03)
    assert not np.any(np.array([o[0][0][1:] for o in out]) - [0, 5, 0])  # other axes held


def test_assisted_release_captures_at_the_vehicle():
    ref = gd.AssistedReference()
    ref.reset([0, 0, 5, 0], np.zeros(4))
    for _ in range(100):
        ref.step(DT, (1.0, 0, 0, 0), [0, 0, 5, 0], np.zeros(4))
    assert ref.eta_d[0] > 0.2
    # released while the vehicle lags 0.3 m behind at 0.2 m/s: braking from the vehicle's state
    veh = np.array([ref.eta_d[0] - 0.3, 0.0, 5.0, 0.0])
    r = ref.step(DT, (0, 0, 0, 0), veh, np.array([0.2, 0, 0, 0]))
    assert ref.state[0] == 'brake'
    assert r[0][0] == pytest.approx(veh[0]) and r[1][0] == pytest.approx(0.2)
    # a cosine brake within 0.3 m/s^2, lasting at least MIN_BRAKE_S (no spike on a slow one)
    T = max(math.pi * 0.2 / (2 * 0.3), MIN_BRAKE_S)
    assert ref.stop_point(0) == pytest.approx(0.5 * 0.2 * T)


def test_assisted_holds_free_axes_and_yaw_turns_the_body_velocity():
    ref = gd.AssistedReference()
    out = _fly(ref, lambda t: (0, 0, 1.0, 1.0), 5.0, held=(False, False, True, False))
    assert all(o[0][0][2] == 5.0 for o in out)  # heave held: stick ignored
    assert out[-1][0][1][3] == pytest.approx(ref.limits.velocity[3], rel=1e-3)
    # surge at heading 90 deg moves East
    ref = gd.AssistedReference()
    out = _fly(ref, lambda t: (1.0, 0, 0, 0), 5.0, eta0=(0, 0, 5, math.pi / 2))
    assert out[-1][0][1][1] > 0.3 and abs(out[-1][0][1][0]) < 1e-9
    # a free axis is the vehicle's
    ref.reset([0, 0, 5, 0], np.zeros(4))
    r = ref.step(DT, (0, 0, 0, 0), [1.0, 2.0, 7.0, 0.5], [0.1, 0.2, 0.3, 0.4], free=(True,) * 4)
    np.testing.assert_allclose(r[0], [1.0, 2.0, 7.0, 0.5])
    np.testing.assert_allclose(ref.nu_d, [0.1, 0.2, 0.3, 0.4])


def test_assisted_fence_stops_the_reference_at_the_boundary():
    from rov_msgs_py.site import Cage

    cage = Cage(radius_m=5.0, depth_m=20.0, margin_m=1.0, fade_m=1.0)
    ref = gd.AssistedReference()
    out = _fly(ref, lambda t: (1.0, 0, 0, 0), 60.0, fence=cage.fade)
    n = np.array([o[0][0][0] for o in out])
    assert n.max() <= 4.0 + 1e-9 and n[-1] > 3.8
