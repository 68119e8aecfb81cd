"""The forward DVL in the Foxglove scene (rov_bringup.foxglove_net) without ROS: a beam with a
return drawn from the mount to its range, no return as a short grey stub, an invalid beam and a
stale one not at all, the fitted plane only while locked, at the foot of the perpendicular."""

import math

import numpy as np
import pytest
from foxglove.messages import SceneUpdate

from rov_bringup import foxglove_scene
from rov_bringup.console_state import ConsoleState
from rov_bringup.foxglove_net import NO_RETURN_STUB_M, BeamView
from rov_msgs_py import net_convert as nc
from rov_msgs_py.dvl_forward import geometry


def _decoded(entities):
    """The entities as a Foxglove client decodes them (protobuf, the SceneUpdate schema): the
    sdk's objects are opaque."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(SceneUpdate.get_schema().data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName('foxglove.SceneUpdate'))
    return list(cls.FromString(SceneUpdate(entities=list(entities)).encode()).entities)


def _ranges(view, t_ns, rs):
    g = geometry()
    for i, r in enumerate(rs):
        view.on_range(nc.range_to_msg(t_ns, i, r, g))


def test_beams():
    v = BeamView()
    eta = [10.0, 0.0, 5.0, math.pi / 2]  # heading east
    assert v.entities(None, 0.0) == [] and v.entities(eta, 0.0) == []
    _ranges(v, 1_000_000_000, [2.0, math.inf, math.nan, 2.0])
    ents = _decoded(v.entities(eta, 1.1))
    assert [e.id for e in ents] == ['dvl_forward_beams']
    lines = ents[0].lines
    assert len(lines) == 3  # the nan beam is not drawn
    g = geometry()
    o = np.array([10.0, 0.35, 5.0])  # the mount 0.35 m ahead, heading east
    p0, p1 = lines[0].points
    assert (p0.x, p0.y, p0.z) == pytest.approx(tuple(o))
    length = math.dist((p0.x, p0.y, p0.z), (p1.x, p1.y, p1.z))
    assert length == pytest.approx(2.0)
    q0, q1 = lines[1].points
    assert math.dist((q0.x, q0.y, q0.z), (q1.x, q1.y, q1.z)) == pytest.approx(NO_RETURN_STUB_M)
    assert g.max_range_m == 50.0
    assert v.entities(eta, 3.5) == []  # stale after 2 s


def test_it_joins_the_scene_update():
    v = BeamView()
    _ranges(v, 0, [2.0] * 4)
    base = foxglove_scene.scene_entities(ConsoleState(), [], 0.0)
    ents = _decoded(base + v.entities([0.0, 0.0, 5.0, 0.0], 0.0))
    assert ents[-1].id == 'dvl_forward_beams' and len(ents) == len(base) + 1
