"""rov_ekf.net_relative without ROS: the plane fit on known geometry (the exact plane recovered
with no noise from 4 beams and from every 3 of them, levelled by roll and pitch), the
covariance against the Monte Carlo spread, the lock / loss hysteresis and its events, and the
fit on the simulated cage through the forward DVL model."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rov_ekf.net_relative import NetEstimate, NetRelativeEstimator, NetRelativeParams, fit_plane
from rov_msgs_py.dvl_forward import geometry
from rov_msgs_py.kinematics import Rzyx
from rov_sim.net import NetCage
from rov_sim.sensors.sensor_dvl_forward import ForwardDvlModel

G = geometry()


def plane_ranges(d, rel, tilt=0.0, roll=0.0, pitch=0.0):
    """Beam ranges to a plane at distance d from the body origin whose normal (towards the net)
    has heading rel relative to the vehicle's and elevation tilt (positive = down), in the
    levelled frame; the body rolled and pitched. By hand: r_i = (d - n.o) / (n.b_i)."""
    n_level = np.array(
        [math.cos(tilt) * math.cos(rel), math.cos(tilt) * math.sin(rel), math.sin(tilt)]
    )
    L = Rzyx(roll, pitch, 0.0)  # body -> level
    n = L.T @ n_level  # the normal in the body frame
    return (d - n @ G.origin_body) / (G.beams_body @ n)


def test_exact_plane_facing_squarely():
    # facing the net 1.5 m off: every beam (1.5 - 0.35) / cos 22.5 deg
    r = plane_ranges(1.5, 0.0)
    assert r == pytest.approx([1.15 / math.cos(math.radians(22.5))] * 4)
    est = NetRelativeEstimator()
    (d, rel, cov, rms, n), nb = est.fit(r)
    assert (d, rel, n, nb) == (pytest.approx(1.5, abs=1e-12), pytest.approx(0.0, abs=1e-12), 4, 4)
    assert rms < 1e-12 and cov.shape == (2, 2)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(0.8, 10.0),
    st.floats(-0.5, 0.5),
    st.floats(-0.3, 0.3),
    st.floats(-0.15, 0.15),
    st.floats(-0.15, 0.15),
)
def test_exact_plane_recovered(d, rel, tilt, roll, pitch):
    r = plane_ranges(d, rel, tilt, roll, pitch)
    est = NetRelativeEstimator()
    res, n = est.fit(r, roll, pitch)
    assert n == 4 and res is not None
    # the distance is frame-independent; the heading of the normal's horizontal part is rel
    assert res[0] == pytest.approx(d, abs=1e-9)
    assert res[1] == pytest.approx(rel, abs=1e-9)
    # any 3 of the 4 beams give the same plane exactly
    for drop in range(4):
        r3 = r.copy()
        r3[drop] = math.nan
        res3, n3 = est.fit(r3, roll, pitch)
        assert n3 == 3
        assert res3[0] == pytest.approx(d, abs=1e-9) and res3[1] == pytest.approx(rel, abs=1e-9)


def test_fit_plane_rejects_degenerate_and_behind():
    pts = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 2.0, 2.0]])  # collinear
    assert fit_plane(pts) is None
    assert fit_plane(-np.array([[1.0, 0, 0], [1, 1, 0], [1, 0, 1]])) is None  # behind


def test_too_few_beams_and_outliers():
    est = NetRelativeEstimator()
    r = plane_ranges(2.0, 0.1)
    r2 = r.copy()
    r2[[0, 1]] = [math.nan, math.inf]
    assert est.fit(r2) == (None, 2)
    r4 = r.copy()
    r4[2] += 1.0  # one beam on a fish: the 4-beam residual fails the gate
    assert est.fit(r4)[0] is None
    assert est.fit(r4)[1] == 4


@pytest.mark.parametrize('d, rel_deg', [(1.5, 0.0), (1.5, 15.0), (4.0, -10.0)])
def test_covariance_matches_monte_carlo(d, rel_deg):
    rel = math.radians(rel_deg)
    est = NetRelativeEstimator()
    r0 = plane_ranges(d, rel)
    (_, _, cov, _, _), _ = est.fit(r0)
    rng = np.random.default_rng(5)
    sig = np.array([est.sigma(x) for x in r0])
    out = []
    for _ in range(4000):
        res, _ = est.fit(r0 + sig * rng.standard_normal(4))
        out.append(res[:2])
    out = np.array(out)
    mc = np.cov(out.T)
    # standard deviations within 6 % (4000 samples: about 1.1 % standard error), correlation
    # within 0.05
    assert math.sqrt(mc[0, 0]) == pytest.approx(math.sqrt(cov[0, 0]), rel=0.06)
    assert math.sqrt(mc[1, 1]) == pytest.approx(math.sqrt(cov[1, 1]), rel=0.06)
    rho_mc = mc[0, 1] / math.sqrt(mc[0, 0] * mc[1, 1])
    rho = cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
    assert rho_mc == pytest.approx(rho, abs=0.05)
    assert out.mean(axis=0) == pytest.approx([d, rel], abs=4 * math.sqrt(max(np.diag(cov))))


def test_three_beam_covariance_is_larger():
    est = NetRelativeEstimator()
    r = plane_ranges(1.5, 0.0)
    c4 = est.fit(r)[0][2]
    r3 = r.copy()
    r3[0] = math.nan
    c3 = est.fit(r3)[0][2]
    assert c3[0, 0] > c4[0, 0] and c3[1, 1] > c4[1, 1]


def test_lock_and_loss_hysteresis():
    p = NetRelativeParams(lock_samples=3, loss_timeout_s=1.0)
    est = NetRelativeEstimator(p)
    good = plane_ranges(1.5, 0.05)
    bad = np.full(4, math.nan)
    e = est.update(0.0, good)
    assert isinstance(e, NetEstimate) and not e.locked and e.event == ''
    assert math.isnan(e.distance_m)  # no value before the first lock
    assert not est.update(0.2, good).locked
    e = est.update(0.4, good)
    assert e.locked and e.event == 'locked' and e.distance_m == pytest.approx(1.5)
    assert e.rel_heading_rad == pytest.approx(0.05) and e.n_beams == 4 and e.fresh
    # a bad sample breaks no lock: the last values, locked, no event
    e = est.update(0.6, bad)
    assert e.locked and e.event == '' and not e.fresh and e.n_beams == 0
    assert e.distance_m == pytest.approx(1.5)
    # good again, then bad until the timeout: lost exactly 1.0 s after the last good sample
    est.update(0.8, plane_ranges(1.6, 0.0))
    events = [(t, est.update(t, bad)) for t in (1.0, 1.2, 1.4, 1.6, 1.8, 2.0)]
    lost = [(t, x) for t, x in events if x.event == 'lost']
    assert len(lost) == 1 and lost[0][0] == pytest.approx(1.8)
    assert all(x.locked for t, x in events if t < 1.8) and not events[-1][1].locked
    e = events[-1][1]
    assert e.distance_m == pytest.approx(1.6)  # unlocked: the last values
    # re-lock takes lock_samples good samples in a row again; a bad one resets the count
    assert not est.update(2.2, good).locked
    assert not est.update(2.4, good).locked
    est.update(2.6, bad)
    assert not est.update(2.8, good).locked
    assert not est.update(3.0, good).locked
    e = est.update(3.2, good)
    assert e.locked and e.event == 'locked'
    assert (est.locks, est.losses) == (2, 1)


def test_bad_params():
    with pytest.raises(ValueError, match='min_beams'):
        NetRelativeParams(min_beams=2)
    with pytest.raises(ValueError, match='lock_samples'):
        NetRelativeParams(lock_samples=0)
    with pytest.raises(ValueError, match='loss_timeout_s'):
        NetRelativeParams(loss_timeout_s=-1.0)


@pytest.mark.parametrize('heading_deg', [0.0, 10.0, -20.0])
def test_on_the_simulated_cage(heading_deg):
    # facing the 25 m cage's wall from 1.5 m (N = 23.5) turned by the heading: the local plane
    # is the wall's tangent near the beams' footprint; the curvature biases the distance by the
    # sagitta of the footprint (a few mm) and the heading by the footprint's azimuth
    net = NetCage(0.0, 0.0, 25.0, 20.0)
    m = ForwardDvlModel(G, net, np.random.default_rng(1), False)
    psi = math.radians(heading_deg)
    s = m.measure(0, [23.5, 0.0, 5.0], Rzyx(0, 0, psi), [0, 0, 0], [0, 0, 0])
    (d, rel, _, _, n), _ = NetRelativeEstimator().fit(s.ranges)
    assert n == 4
    assert d == pytest.approx(1.5, abs=0.01)
    # the true normal at the footprint's centre points along its azimuth from the cage centre
    foot = np.nanmean(G.hit_points_body(s.ranges), axis=0)
    pf = np.array([23.5, 0.0, 5.0]) + Rzyx(0, 0, psi) @ foot
    true_rel = math.remainder(math.atan2(pf[1], pf[0]) - psi, 2 * math.pi)
    assert rel == pytest.approx(true_rel, abs=math.radians(0.3))


def test_subsets_agree_on_a_plane():
    r = plane_ranges(3.0, -0.2, 0.1)
    est = NetRelativeEstimator()
    vals = []
    for keep in itertools.combinations(range(4), 3):
        rr = np.full(4, math.nan)
        rr[list(keep)] = r[list(keep)]
        vals.append(est.fit(rr)[0][:2])
    assert np.allclose(vals, [(3.0, -0.2)] * 4, atol=1e-9)
