"""The live coverage map (rov_bringup.coverage_live): the grid's geometry and its OccupancyGrid
encoding by hand, the camera placed by the net-relative estimate, the camera rate on the
stamps, no coverage without a lock, the launcher's forward-DVL switch."""

import math

import numpy as np
import pytest

from rov_bringup import coverage_live as cl
from rov_msgs_py.params import check_values
from rov_msgs_py.site import Cage

CAGE = Cage()  # centre (0, 0), R 25 m, depth 20 m


def _p(**kw):
    p = {s.name: (list(s.default) if isinstance(s.default, list) else s.default) for s in cl.SPECS}
    p.update(kw)
    return p


def test_whole_cage_grid_geometry():
    g = cl.LiveCoverage(CAGE, _p())
    # 0.25 m cells: 2 pi 25 / 0.25 = 628.3 -> 629 azimuth cells, 20 / 0.25 = 80 depth cells
    assert (g.width, g.height) == (629, 80)
    step = np.diff(g.grid.az_edges)
    assert np.allclose(step * 25.0, 0.25) and np.allclose(np.diff(g.grid.depth_edges), 0.25)
    f = g.grid_fields()
    assert f['resolution'] == 0.25 and f['origin_y'] == 0.0
    assert f['origin_x'] == pytest.approx(-25.0 * math.pi)  # azimuth -180 deg
    assert len(f['data']) == 629 * 80 and set(f['data']) == {cl.FREE}


def test_encoding_by_hand_and_decode():
    g = cl.LiveCoverage(CAGE, _p(azimuth_deg=[-10.0, 20.0], depth_m=[3.0, 8.0]))
    R = 25.0
    assert g.width == math.ceil(30.0 / math.degrees(0.25 / R) - 1e-9) and g.height == 20
    g.grid.covered[3, 1] = True  # azimuth cell 3, depth cell 1
    g.grid.covered[0, 19] = True
    f = g.grid_fields()
    data = np.frombuffer(f['data'], dtype=np.int8)
    assert data[1 * g.width + 3] == 100 and data[19 * g.width + 0] == 100
    assert np.count_nonzero(data) == 2
    assert f['origin_x'] == pytest.approx(R * math.radians(-10.0)) and f['origin_y'] == 3.0
    d = cl.decode_grid(
        f['width'], f['height'], f['resolution'], f['origin_x'], f['origin_y'], data, R
    )
    assert np.array_equal(d['covered'], g.grid.covered)
    assert np.allclose(d['az_edges_deg'], np.degrees(g.grid.az_edges))
    assert np.allclose(d['depth_edges_m'], g.grid.depth_edges)
    with pytest.raises(ValueError):
        cl.decode_grid(f['width'], f['height'] + 1, 0.25, 0.0, 0.0, data, R)
    bad = data.copy()
    bad[5] = -1
    with pytest.raises(ValueError):
        cl.decode_grid(f['width'], f['height'], 0.25, 0.0, 0.0, bad, R)
    # the page's bits: the same cells
    m = cl.page_map(f, R, g.fraction, 7)
    import base64

    bits = np.unpackbits(np.frombuffer(base64.b64decode(m['bits']), dtype=np.uint8))
    bits = bits[: g.width * g.height].reshape(g.height, g.width).T.astype(bool)
    assert np.array_equal(bits, g.grid.covered) and m['seq'] == 7
    assert m['az0_deg'] == pytest.approx(-10.0) and m['depth_step_m'] == 0.25


def test_camera_placed_by_the_net_estimate():
    g = cl.LiveCoverage(CAGE, _p())
    # the estimate 3 m inside at azimuth 30 deg, but the net measured 1.5 m away, 10 deg right
    phi = math.radians(30.0)
    g.on_estimate(0.0, [22.0 * math.cos(phi), 22.0 * math.sin(phi), 5.0, 0.3])
    assert g.camera_pose(0.0) is None  # no lock: no camera
    g.on_locked(True)
    g.on_relative(0.0, 1.5, math.radians(10.0))
    n, e, d, psi = g.camera_pose(0.0)
    assert math.hypot(n, e) == pytest.approx(23.5) and math.atan2(e, n) == pytest.approx(phi)
    assert d == 5.0 and psi == pytest.approx(phi - math.radians(10.0))
    assert g.camera_pose(1.0 + 1e-6) is None  # the net estimate too old (max_net_age_s 1)
    g.on_locked(False)
    assert g.camera_pose(0.0) is None
    g2 = cl.LiveCoverage(CAGE, _p(use_net_estimate=False))
    g2.on_estimate(0.0, [1.0, 2.0, 3.0, 0.4])
    assert g2.camera_pose(0.0) == [1.0, 2.0, 3.0, 0.4]


def test_frames_on_the_stamps_and_lock():
    g = cl.LiveCoverage(CAGE, _p(azimuth_deg=[-20.0, 20.0], depth_m=[2.0, 8.0]))
    ref = cl.LiveCoverage(CAGE, _p(azimuth_deg=[-20.0, 20.0], depth_m=[2.0, 8.0]))
    for k in range(50):  # 1 s of 50 Hz estimates, unlocked: nothing
        g.on_estimate(k * 0.02, [23.5, 0.0, 5.0, 0.0])
    assert g.fraction == 0.0 and g.frames == 0 and g.skipped == 5
    g.on_locked(True)
    t = 1.0
    for k in range(250):  # 5 s facing the net squarely at 1.5 m, moving east 0.2 m/s
        t = 1.0 + k * 0.02
        e = 0.2 * (t - 1.0)
        phi = math.atan2(e, 23.5)
        g.on_relative(t, 25.0 - math.hypot(23.5, e), 0.0)
        g.on_estimate(t, [23.5, e, 5.0, phi])
        if k % 10 == 0:  # 5 Hz: the reference observes the same poses itself
            ref.grid.observe([23.5, e, 5.0, phi])
    assert g.frames == 25
    assert np.array_equal(g.grid.covered, ref.grid.covered) and g.fraction > 0.0
    # the covered cells lie around azimuth 0 and the camera's depth
    az, dep = g.grid.az[g.grid.covered], g.grid.depth[g.grid.covered]
    assert abs(np.degrees(az).mean() - math.degrees(0.5 / 23.5)) < 1.5 and abs(dep.mean() - 5) < 0.1


def test_publish_rate_on_the_stamps():
    g = cl.LiveCoverage(CAGE, _p(publish_rate_hz=2.0))
    due = [t for t in np.arange(0.0, 3.0, 0.02) if g.publish_due(float(t))]
    assert len(due) == 6 and due[0] == 0.0 and due[1] == pytest.approx(0.5)


def test_parameters_refused_with_a_reason():
    specs, checks = cl.param_schema()
    assert check_values(specs, checks, {'azimuth_deg': [10.0, 5.0]})
    assert check_values(specs, checks, {'azimuth_deg': [0.0, 400.0]})
    assert check_values(specs, checks, {'depth_m': [5.0, 5.0]})
    assert check_values(specs, checks, {'resolution_m': 0.0})
    assert not check_values(specs, checks, {'azimuth_deg': [-45.0, 45.0], 'depth_m': [3.0, 8.0]})


def test_forward_dvl_switch(tmp_path):
    off = tmp_path / 'a.yaml'
    off.write_text('/**/sim:\n  ros__parameters:\n    seed: 3\n')
    on = tmp_path / 'b.yaml'
    on.write_text('/**/sim:\n  ros__parameters:\n    dvl_forward: true\n')
    other = tmp_path / 'c.yaml'
    other.write_text('/**/ekf:\n  ros__parameters:\n    dvl_forward: true\n')
    assert not cl.forward_dvl_on([str(off)], '/rov')
    assert cl.forward_dvl_on([str(off), str(on)], '/rov')
    assert not cl.forward_dvl_on([str(other)], '/rov')
    broken = tmp_path / 'd.yaml'
    broken.write_text('/**/sim:\n  ros__parameters:\n    K1: [0.5, 0.5\n')
    assert cl.forward_dvl_on([str(on), str(broken)], '/rov')  # left to the launcher's check


def test_near_cells_give_the_same_coverage():
    """CoverageGrid.observe(near=True) (only the cells in the camera's reach) covers exactly
    what the whole grid's observe does, from poses all round the cage, near and far."""
    from rov_bringup.net.coverage import CameraModel, CoverageGrid

    rng = np.random.default_rng(5)
    cam = CameraModel(mount_m=(0.3, 0.1, 0.2))
    a = CoverageGrid((1.0, -2.0), (-180.0, 180.0), (0.0, 20.0), 25.0, 1.0, 0.25, cam)
    b = CoverageGrid((1.0, -2.0), (-180.0, 180.0), (0.0, 20.0), 25.0, 1.0, 0.25, cam)
    for _ in range(300):
        phi = rng.uniform(-math.pi, math.pi)
        rho = rng.uniform(20.0, 24.7)
        pose = [
            1.0 + rho * math.cos(phi),
            -2.0 + rho * math.sin(phi),
            rng.uniform(0, 20),
            phi + rng.normal(0.0, 0.5),
        ]
        assert a.observe(pose) == b.observe(pose, near=True)
    assert np.array_equal(a.covered, b.covered) and a.fraction > 0.05
    assert a.near([0.0, 0.0, 5.0, 0.0]) is not None
    far = CoverageGrid((0, 0), (0.0, 90.0), (0.0, 5.0), 2.0, camera=cam)  # range >= radius
    assert far.near([0.5, 0.5, 1.0, 0.0]) is None
