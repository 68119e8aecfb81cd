"""The launcher starts the coverage node when the sim's forward DVL is on, and the recorder puts
net/coverage and net/coverage_fraction into the MCAP; a bad coverage parameter is refused before
any node starts; with the forward DVL off no coverage node runs."""

import numpy as np
from mcap.reader import make_reader
from nav_msgs.msg import OccupancyGrid
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from rov_bringup import coverage_live as cl
from rov_bringup import runs, suite
from rov_bringup.mission import get_scenario

NET = """/**/sim:
  ros__parameters:
    dvl_forward: true
    initial_pose: [22.5, 0.0, 5.0, 0.0]
"""
SECTOR = """/**/coverage:
  ros__parameters:
    azimuth_deg: [-30.0, 30.0]
    depth_m: [2.0, 8.0]
"""


def _read(path):
    out = {'/rov/net/coverage': [], '/rov/net/coverage_fraction': []}
    with open(path, 'rb') as f:
        for _s, ch, m in make_reader(f).iter_messages(topics=list(out)):
            cls = OccupancyGrid if ch.topic.endswith('coverage') else Float64
            out[ch.topic].append((m.log_time, deserialize_message(m.data, cls)))
    return out


def test_launcher_records_the_coverage(tmp_path):
    p = tmp_path / 'net.yaml'
    p.write_text(NET + SECTOR)
    mcap = tmp_path / 'run.mcap'
    spec = runs.RunSpec(
        args=['--speed', '0', '--quiet', '--duration', '20', '--params', str(p)]
        + ['--record', str(mcap)],
        timeout_s=600,
    )
    res = runs.run(spec, capture=True)
    assert res.status == 'ok', res.stdout[-3000:] + res.stderr[-3000:]
    rec = _read(mcap)
    grids, fracs = rec['/rov/net/coverage'], rec['/rov/net/coverage_fraction']
    assert len(grids) >= 18 and len(fracs) == len(grids)  # 1 Hz over 20 s
    g = grids[-1][1]
    assert g.header.frame_id == 'net_cylinder' and g.info.resolution == 0.25
    d = cl.decode_grid(
        g.info.width,
        g.info.height,
        g.info.resolution,
        g.info.origin.position.x,
        g.info.origin.position.y,
        np.array(g.data, dtype=np.int8),
        25.0,
    )
    f = [m.data for _t, m in fracs]
    assert f == sorted(f) and f[-1] == d['covered'].mean() > 0.01  # the net 2.5 m ahead
    assert abs(d['depth_edges_m'][0] - 2.0) < 1e-9
    # what was seen: around azimuth 0 and the vehicle's depth (5 m; shallower before DP engages
    # at 5 s), the footprint 2.5 m ahead: +-1.75 m (4 deg) wide, +-1.17 m high
    az = 0.5 * (d['az_edges_deg'][:-1] + d['az_edges_deg'][1:])
    dep = 0.5 * (d['depth_edges_m'][:-1] + d['depth_edges_m'][1:])
    A, D = np.meshgrid(az, dep, indexing='ij')
    assert np.abs(A[d['covered']]).max() < 6.0 and abs(A[d['covered']].mean()) < 2.0
    assert 2.0 <= D[d['covered']].min() and D[d['covered']].max() < 6.5


def test_bad_coverage_parameter_refused(tmp_path):
    p = tmp_path / 'bad.yaml'
    p.write_text(NET + '/**/coverage:\n  ros__parameters:\n    resolution_m: 0.0\n')
    res = runs.run(
        runs.RunSpec(args=['--speed', '0', '--quiet', '--duration', '5', '--params', str(p)]),
        capture=True,
    )
    assert res.rc == 2 and 'resolution_m' in res.stderr, res.stderr[-2000:]


def test_forward_dvl_off_no_coverage_node(tmp_path):
    sc = get_scenario('station-keeping')
    per_node = suite.run_overrides(sc, speed=0.0)
    assert not suite.forward_dvl_on(per_node)
    per_node['sim']['dvl_forward'] = True
    assert suite.forward_dvl_on(per_node)
    assert 'coverage' not in suite.run_node_names(record=True)
    assert suite.run_node_names(coverage=True)[-1] == 'coverage'
