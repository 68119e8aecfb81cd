"""The net in the console and the Foxglove scene (rov_bringup.console_net, foxglove_scene's
net_entities / coverage_entity) on hand-made messages: the map decoded from an OccupancyGrid,
the page's message, the state's net block (None without a net topic), the net plane at the foot
of the perpendicular, the coverage band's quads on the cage cylinder over the seen cells."""

import math

import numpy as np
import pytest
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import Bool, Float64

from rov_bringup import coverage_live as cl
from rov_bringup import foxglove_scene as fs
from rov_bringup.console_net import NetView
from rov_bringup.console_state import ConsoleState
from rov_msgs_py import convert as cv
from rov_msgs_py import net_convert as nc
from rov_msgs_py.site import Cage

CAGE = Cage()


def _decoded(entities):
    """The entities as a Foxglove client reads them: the SceneUpdate's protobuf, decoded with
    the schema the SDK gives."""
    from foxglove.messages import SceneUpdate
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    schema = SceneUpdate.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(bytes(schema.data)).file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName('foxglove.SceneUpdate'))
    return list(cls.FromString(SceneUpdate(entities=list(entities)).encode()).entities)


def _grid_msg(live):
    f = live.grid_fields()
    m = OccupancyGrid()
    m.header.stamp.sec = 12
    m.info.width, m.info.height, m.info.resolution = f['width'], f['height'], f['resolution']
    m.info.origin.position.x, m.info.origin.position.y = f['origin_x'], f['origin_y']
    m.data = np.frombuffer(f['data'], dtype=np.int8).tolist()
    return m


def _live():
    p = {s.name: (list(s.default) if isinstance(s.default, list) else s.default) for s in cl.SPECS}
    p.update(azimuth_deg=[-10.0, 10.0], depth_m=[4.0, 6.0])
    g = cl.LiveCoverage(CAGE, p)
    g.grid.covered[2:13, 3] = True  # 11 cells of row 3: quads of 8 and 3 cells
    g.grid.covered[5, 7] = True
    return g


def test_net_view_snapshot_and_map():
    v = NetView(25.0)
    assert v.snapshot() is None  # no net topic: the state has no net block
    v.on_locked(Bool(data=True))
    v.on_relative(nc.net_relative_to_msg(3_000_000_000, 1.5, 0.1, np.diag([1e-4, 1e-4])))
    v.on_fraction(Float64(data=0.25))
    s = v.snapshot()
    assert s['locked'] is True and s['distance_m'] == pytest.approx(1.5, abs=1e-6)
    assert s['rel_heading_deg'] == pytest.approx(math.degrees(0.1), abs=1e-4)
    assert s['fraction'] == 0.25 and s['map_seq'] is None and s['t'] == pytest.approx(3.0)
    g = _live()
    assert v.on_coverage(_grid_msg(g))
    assert np.array_equal(v.covered, g.grid.covered) and v.snapshot()['map_seq'] == 1
    m = v.map_message()
    assert m['type'] == 'coverage' and m['t'] == 12.0 and m['fraction'] == g.fraction
    bad = _grid_msg(g)
    bad.info.height += 1  # wrong size: refused, the last map stays
    assert not v.on_coverage(bad) and v.bad_messages == 1 and v.seq == 1


def test_coverage_band_on_the_cylinder():
    v = NetView(25.0)
    g = _live()
    v.on_coverage(_grid_msg(g))
    (ent,) = _decoded([fs.coverage_entity(v, CAGE, 12.0)])
    pts = ent.triangles[0].points
    assert len(pts) == 6 * 3  # row 3: 8 + 3 cells -> 2 quads; row 7: 1 quad
    r = [math.hypot(p.x, p.y) for p in pts]
    assert np.allclose(r, 25.0 - fs.COVERAGE_INSET_M)
    az = np.degrees([math.atan2(p.y, p.x) for p in pts])
    edges = np.degrees(g.grid.az_edges)
    assert az.min() == pytest.approx(edges[2]) and az.max() == pytest.approx(edges[13])
    z = sorted({round(p.z, 9) for p in pts})
    assert z == [4.75, 5.0, 5.75, 6.0]  # rows 3 (4.75..5.0) and 7 (5.75..6.0)
    (empty,) = _decoded([fs.coverage_entity(NetView(25.0), CAGE, 0.0)])
    assert len(empty.triangles) == 0  # nothing seen yet


def test_net_plane_at_the_foot_of_the_perpendicular():
    st = ConsoleState(CAGE)
    st.on_odometry(cv.odometry_to_msg(5.0, [20.0, 3.0, 6.0, 0.5], np.zeros(4)))
    v = NetView(25.0)
    assert fs.net_entities(v, st, 5.0) == []
    v.on_locked(Bool(data=True))
    v.on_relative(nc.net_relative_to_msg(5_000_000_000, 2.0, -0.2, np.diag([1e-4, 1e-4])))
    (ent,) = _decoded(fs.net_entities(v, st, 5.0))
    c = ent.cubes[0]
    chi = 0.5 - 0.2
    assert c.pose.position.x == pytest.approx(20.0 + 2.0 * math.cos(chi), abs=1e-5)
    assert c.pose.position.y == pytest.approx(3.0 + 2.0 * math.sin(chi), abs=1e-5)
    assert c.pose.position.z == pytest.approx(6.0)
    assert 2.0 * math.atan2(c.pose.orientation.z, c.pose.orientation.w) == pytest.approx(
        chi, abs=1e-5
    )
    assert (c.color.r, c.color.g) == pytest.approx((0.25, 0.9))  # NET_LOCKED_COLOR
    v.on_locked(Bool(data=False))
    (ent,) = _decoded(fs.net_entities(v, st, 5.0))
    assert ent.cubes[0].color.g == pytest.approx(0.6)  # NET_LOST_COLOR
