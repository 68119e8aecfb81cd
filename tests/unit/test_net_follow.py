"""Net following (guidance.net_follow) and the net-sector survey on synthetic NetEstimates of a
cylindrical net: hand geometry, the vehicle at its reference (perfect tracking)."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from rov_dp_controller.guidance import net_follow as nf
from rov_dp_controller.guidance.survey import net_sector

R = 25.0  # the net's radius (m), centred on the origin


@dataclass
class Est:
    """The fields of rov_ekf.net_relative.NetEstimate that net following reads."""

    t: float
    locked: bool
    distance_m: float
    rel_heading_rad: float
    cov: np.ndarray
    n_beams: int = 4
    event: str = ''


def cyl_estimate(eta, t=0.0, locked=True, radius=R):
    """The exact local plane of a cylinder seen from inside at eta: distance R - r, normal along
    the position's azimuth."""
    r = math.hypot(eta[0], eta[1])
    az = math.atan2(eta[1], eta[0])
    rel = (az - eta[3] + math.pi) % (2 * math.pi) - math.pi
    return Est(t, locked, radius - r, rel, np.diag([0.01**2, math.radians(1.0) ** 2]))


def fly(f, eta0, seconds, dt=0.02, lock=lambda t: True, est_every=5):
    """The vehicle at the reference; an estimate every est_every steps -> arrays."""
    f.reset(np.asarray(eta0, dtype=float))
    eta = np.asarray(eta0, dtype=float)
    out = []
    for k in range(int(seconds / dt)):
        t = k * dt
        if k % est_every == 0:
            f.on_estimate(cyl_estimate(eta, t, lock(t)), eta)
        ref = f.step(dt)
        eta = ref[0].copy()
        out.append((t, *eta, *ref[1], f.state))
    return out


def test_plane_from_estimate_hand_geometry():
    # facing north-east at [1, 2], the net 2 m away 30 deg to starboard of the heading
    eta = [1.0, 2.0, 5.0, math.radians(45.0)]
    e = Est(0.0, True, 2.0, math.radians(30.0), np.eye(2) * 1e-4)
    pl = nf.NetPlane.from_estimate(e, eta)
    chi = math.radians(75.0)
    assert pl.chi == pytest.approx(chi)
    assert pl.foot == pytest.approx((1.0 + 2.0 * math.cos(chi), 2.0 + 2.0 * math.sin(chi)))
    assert pl.distance(eta) == pytest.approx(2.0)
    # starboard of a vehicle facing the net (normal chi): heading chi + 90 deg
    assert pl.tangent('right') == pytest.approx(
        [math.cos(chi + math.pi / 2), math.sin(chi + math.pi / 2)]
    )
    assert pl.tangent('left') == pytest.approx(-pl.tangent('right'))


def test_follow_holds_distance_heading_and_speed():
    f = nf.NetFollower(nf.NetFollowConfig(distance_m=1.5, speed=0.2, direction='right'))
    # start 4 m off the net on the north side, heading 20 deg off the normal
    rows = fly(f, [21.0, 0.0, 5.0, math.radians(-20.0)], 200.0)
    a = np.array([r[:9] for r in rows], dtype=float)
    late = a[a[:, 0] > 80.0]
    r = np.hypot(late[:, 1], late[:, 2])
    assert np.max(np.abs((R - r) - 1.5)) < 0.02
    az = np.arctan2(late[:, 2], late[:, 1])
    rel = np.degrees((az - late[:, 4] + math.pi) % (2 * math.pi) - math.pi)
    assert np.max(np.abs(rel)) < 1.0
    speed = np.hypot(late[:, 5], late[:, 6])
    assert np.max(np.abs(speed - 0.2)) < 0.01
    # right: the azimuth grows (clockwise from above, NED)
    assert az[-1] > az[0] + 0.2
    assert late[-1, 3] == pytest.approx(5.0)
    assert rows[-1][-1] == nf.FOLLOW


def test_left_goes_the_other_way():
    f = nf.NetFollower(nf.NetFollowConfig(direction='left'))
    rows = fly(f, [23.5, 0.0, 5.0, 0.0], 100.0)
    assert math.atan2(rows[-1][2], rows[-1][1]) < -0.2


def test_lost_lock_stops_backs_off_and_resumes():
    cfg = nf.NetFollowConfig(backoff_m=1.0)
    f = nf.NetFollower(cfg)
    lost = (60.0, 70.0)
    rows = fly(f, [23.5, 0.0, 5.0, 0.0], 120.0, lock=lambda t: not (lost[0] <= t < lost[1]))
    a = np.array([r[:9] for r in rows], dtype=float)
    states = [r[-1] for r in rows]
    d = R - np.hypot(a[:, 1], a[:, 2])
    i_lost = int(np.searchsorted(a[:, 0], lost[0] + 0.1))
    i_back = int(np.searchsorted(a[:, 0], lost[1] - 0.1))
    assert states[i_lost] == nf.LOST and states[i_back] == nf.LOST
    # backing off: farther than the distance by most of the backoff at the end of the loss,
    # never closer than the distance while lost, the traverse stopped
    assert d[i_back] > 1.5 + 0.5 * cfg.backoff_m
    assert np.min(d[i_lost:i_back]) > 1.5 - 0.02
    assert np.hypot(a[i_back, 5], a[i_back, 6]) < 0.1
    assert f.lost_count == 1
    assert states[-1] == nf.FOLLOW
    assert abs(d[-1] - 1.5) < 0.05
    assert any('lost' in text for _lvl, text in f.events)
    assert any('back' in text for _lvl, text in f.events)


def test_unusable_estimate_counts_as_lost():
    f = nf.NetFollower(nf.NetFollowConfig())
    eta = np.array([23.5, 0.0, 5.0, 0.0])
    f.reset(eta)
    f.on_estimate(cyl_estimate(eta), eta)
    assert f.locked
    bad = cyl_estimate(eta)
    bad.distance_m = float('nan')
    f.on_estimate(bad, eta)
    assert not f.locked and f.state == nf.LOST
    assert nf.usable(None) == 'no estimate'
    noisy = cyl_estimate(eta)
    noisy.cov = np.diag([4.0, 0.1])
    assert 'sigma' in nf.usable(noisy)


def test_keep_out_distance_reference_limited_with_reason():
    f = nf.NetFollower(nf.NetFollowConfig(keep_out_m=1.0))
    assert f.set_distance(0.5) == pytest.approx(1.0 + nf.KEEP_OUT_BUFFER_M)
    assert f.limited_count == 1
    assert 'limited' in f.events[-1][1]
    # the reference never gets closer than the keep-out, even started inside it
    rows = fly(f, [24.5, 0.0, 5.0, 0.0], 60.0)
    a = np.array([r[:9] for r in rows], dtype=float)
    d = R - np.hypot(a[:, 1], a[:, 2])
    assert np.min(d[5:]) >= 1.0 + nf.KEEP_OUT_BUFFER_M - 0.02


def test_keep_out_refuses_setpoints_and_fades_sticks():
    ko = nf.KeepOut(keep_out_m=1.0, fade_m=0.5)
    assert ko.limit_m == pytest.approx(1.0 + nf.KEEP_OUT_BUFFER_M)
    assert ko.reason([24.5, 0.0, 5.0]) is None  # no plane seen: nothing checked
    ko.plane = nf.NetPlane((25.0, 0.0), 0.0)  # the net at N = 25, facing north
    why = ko.reason([24.5, 0.0, 5.0, 0.0])
    assert why and 'keep-out' in why and '0.50 m from the net' in why
    assert ko.reason([23.85, 0.0, 5.0]) and ko.reason([23.75, 3.0, 5.0]) is None
    assert 'waypoint 1' in ko.path_reason([[20.0, 0.0, 5.0], [24.2, 0.0, 5.0]])
    # toward the net: full at 1.7 m, half at 1.45 m, zero at 1.2 m and closer; away kept
    v = [1.0, 0.3, 0.1]
    assert ko.fade([23.3, 0.0, 5.0], v) == pytest.approx(v)
    assert ko.fade([23.55, 0.0, 5.0], v) == pytest.approx([0.5, 0.3, 0.1])
    assert ko.fade([23.9, 0.0, 5.0], v) == pytest.approx([0.0, 0.3, 0.1])
    assert ko.fade([24.2, 0.0, 5.0], [-1.0, 0.0, 0.0]) == pytest.approx([-1.0, 0.0, 0.0])


def test_config_checks():
    with pytest.raises(ValueError, match='keep-out'):
        nf.NetFollowConfig(distance_m=1.1, keep_out_m=1.0).check()
    with pytest.raises(ValueError, match='direction'):
        nf.NetFollowConfig(direction='up').check()
    with pytest.raises(ValueError, match='speed'):
        nf.NetFollowConfig(speed=-0.1).check()


def test_net_sector_rows_hand_geometry():
    s = net_sector((0.0, 0.0), 0.0, 90.0, 3.0, 8.0, 1.0)
    assert [r.depth_m for r in s.rows] == pytest.approx([3.5, 4.5, 5.5, 6.5, 7.5])
    assert [r.direction for r in s.rows] == ['right', 'left', 'right', 'left', 'right']
    assert s.rows[1].az_start_rad == pytest.approx(math.pi / 2)
    assert s.rows[1].az_end_rad == pytest.approx(0.0)
    wp = s.waypoints(25.0, step_deg=45.0)
    assert wp[0] == pytest.approx([23.5, 0.0, 3.5])
    assert wp[2] == pytest.approx([0.0, 23.5, 3.5])
    assert wp[3] == pytest.approx([0.0, 23.5, 4.5])
    assert np.hypot(wp[:, 0], wp[:, 1]) == pytest.approx(np.full(len(wp), 23.5))
    # the other way round, a single row, refusals
    s = net_sector((1.0, 2.0), 30.0, -30.0, 5.0, 5.0, 1.0)
    assert len(s.rows) == 1 and s.rows[0].direction == 'left'
    for bad in ((0.0, 0.0, 3.0, 8.0, 1.0), (0.0, 200.0, 3.0, 8.0, 1.0), (0.0, 90.0, 8.0, 3.0, 1.0)):
        with pytest.raises(ValueError):
            net_sector((0.0, 0.0), *bad)


def test_sector_rows_are_flown_in_order():
    s = net_sector((0.0, 0.0), 0.0, 20.0, 4.0, 6.0, 1.0)
    f = nf.NetFollower(nf.NetFollowConfig(speed=0.3), centre=s.centre, rows=s.rows)
    rows = fly(f, [23.5, 0.0, 4.0, 0.0], 400.0)
    a = np.array([r[:9] for r in rows], dtype=float)
    az = np.degrees(np.arctan2(a[:, 2], a[:, 1]))
    assert f.state == nf.DONE
    # row 1 at 4.5 m to 20 deg, row 2 at 5.5 m back to 0 deg
    r1 = np.abs(a[:, 3] - 4.5) < 0.01
    r2 = np.abs(a[:, 3] - 5.5) < 0.01
    assert az[r1].max() >= 20.0 and az[r1].max() < 21.0
    assert az[r2].min() <= 0.0 and az[r2].min() > -1.0
    assert np.argmax(r2) > np.argmax(r1)
