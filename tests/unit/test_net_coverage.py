"""The camera coverage of the net (rov_bringup.net.coverage) on hand geometry: a camera 1.5 m
inside a 25 m cylinder, facing it."""

import math

import numpy as np
import pytest

from rov_bringup.net.coverage import CameraModel, CoverageGrid, cylinder

CAM = CameraModel(hfov_deg=70.0, vfov_deg=50.0, max_range_m=3.0, max_incidence_deg=60.0)


def _grid(**kw):
    args = dict(az_step_deg=0.05, depth_step_m=0.01, camera=CAM)
    args.update(kw)
    return CoverageGrid((0.0, 0.0), (-10.0, 10.0), (3.0, 7.0), 25.0, **args)


def test_footprint_flat():
    w, h = CAM.footprint(1.5)
    assert w == pytest.approx(2 * 1.5 * math.tan(math.radians(35.0)))
    assert h == pytest.approx(2 * 1.5 * math.tan(math.radians(25.0)))


def test_square_on_footprint_edges():
    g = _grid()
    seen = g.seen([23.5, 0.0, 5.0, 0.0])
    # the column at azimuth 0: the depths within 1.5 tan(25 deg) of the camera's
    col = int(np.argmin(np.abs(g.az[:, 0])))
    z = g.depth[col, seen[col]]
    half_h = 1.5 * math.tan(math.radians(25.0))
    assert z.min() == pytest.approx(5.0 - half_h, abs=0.01)
    assert z.max() == pytest.approx(5.0 + half_h, abs=0.01)
    # the azimuth edge at the camera's depth: the cylinder point 35 deg off the boresight,
    # tan 35 = 25 sin a / (25 cos a - 23.5), solved by bisection
    lo, hi = 0.0, 0.5
    for _ in range(60):
        a = 0.5 * (lo + hi)
        if math.atan2(25 * math.sin(a), 25 * math.cos(a) - 23.5) < math.radians(35.0):
            lo = a
        else:
            hi = a
    row = int(np.argmin(np.abs(g.depth[0, :] - 5.0)))
    az = g.az[seen[:, row], row]
    assert az.max() == pytest.approx(lo, abs=math.radians(0.05))
    assert az.min() == pytest.approx(-lo, abs=math.radians(0.05))


def test_range_and_incidence_limits():
    g = _grid(az_step_deg=0.25, depth_step_m=0.1)
    assert not g.seen([21.5, 0.0, 5.0, 0.0]).any()  # 3.5 m: beyond the range
    # looking along the net (heading east at 24 m): the net ahead is seen at grazing incidence
    graze = g.seen([24.0, 0.0, 5.0, math.radians(90.0)])
    square = g.seen([24.0, 0.0, 5.0, 0.0])
    wide = CoverageGrid(
        (0.0, 0.0),
        (-10.0, 10.0),
        (3.0, 7.0),
        25.0,
        0.25,
        0.1,
        CameraModel(max_incidence_deg=90.0),
    )
    assert np.count_nonzero(graze) < np.count_nonzero(
        wide.seen([24.0, 0.0, 5.0, math.radians(90.0)])
    )
    assert np.count_nonzero(square) > np.count_nonzero(graze)


def test_a_row_covers_its_band_and_the_fraction():
    g = CoverageGrid((0.0, 0.0), (0.0, 90.0), (3.0, 8.0), 25.0, 0.25, 0.1, CAM)
    for a in np.radians(np.arange(-5.0, 95.0, 0.5)):  # a row at 5.5 m, facing the net
        assert g.observe([23.5 * math.cos(a), 23.5 * math.sin(a), 5.5, a]) >= 0
    band = 2 * 1.5 * math.tan(math.radians(25.0))
    assert g.fraction == pytest.approx(band / 5.0, abs=0.02)
    z = g.depth[g.covered]
    assert z.min() == pytest.approx(5.5 - band / 2, abs=0.06)
    # a boustrophedon of 5 rows at the centres of 1 m bands covers it all
    for zr in (3.5, 4.5, 6.5, 7.5):
        for a in np.radians(np.arange(-5.0, 95.0, 0.5)):
            g.observe([23.5 * math.cos(a), 23.5 * math.sin(a), zr, a])
    assert g.fraction == 1.0
    assert g.to_dict()['cells'] == [360, 50]


def test_deformed_radius_callable():
    g = CoverageGrid(
        (0.0, 0.0), (-10.0, 10.0), (3.0, 7.0), lambda az, z: 24.0 - 0.0 * az, 0.25, 0.1, CAM
    )
    assert g.radius.shape == g.az.shape and np.all(g.radius == 24.0)
    assert g.seen([22.5, 0.0, 5.0, 0.0]).any()
    assert cylinder(3.0)(np.zeros(2), np.zeros(2)).tolist() == [3.0, 3.0]
    with pytest.raises(ValueError):
        CoverageGrid((0.0, 0.0), (10.0, 0.0), (3.0, 7.0), 25.0)
