"""The forward DVL in the Foxglove scene (issue 28; foxglove-sdk schemas, no rclpy): each beam
as a line from the sensor's mount along its direction, drawn from the vehicle's estimate
(what the vehicle sees): a return to its range (green), no return within range (+inf) as a
short grey stub, an invalid beam (nan) not at all; while the estimator is locked, the fitted
net plane as a square patch at its foot of the perpendicular, facing along its normal, and a
line from the vehicle to it. Fed message by message (``on_range`` / ``on_relative`` /
``on_locked``); :meth:`entities` gives the SceneEntities in map_ned."""

import math
from typing import List, Optional

import numpy as np
from foxglove.messages import Color, CubePrimitive, Point3, Pose, Quaternion, Vector3

from rov_bringup.foxglove_scene import _entity, _line
from rov_msgs_py import net_convert as nc
from rov_msgs_py.dvl_forward import N_BEAMS, load_geometry
from rov_msgs_py.kinematics import Rzyx
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

BEAM_COLOR = Color(r=0.4, g=1.0, b=0.4, a=0.95)
NO_RETURN_COLOR = Color(r=0.6, g=0.6, b=0.6, a=0.6)
PLANE_COLOR = Color(r=0.95, g=0.45, b=0.95, a=0.45)
NO_RETURN_STUB_M = 1.0
PLANE_SIZE_M = 1.5
#: a beam older than this (s) is not drawn (the sensor stopped)
MAX_AGE_S = 2.0


class BeamView:
    def __init__(self, vehicle_file: str = ''):
        self.geom = load_geometry(vehicle_file or DEFAULT_VEHICLE_FILE)[1]
        self.ranges = [math.nan] * N_BEAMS
        self.t = [-math.inf] * N_BEAMS
        self.relative = None  # (t, d, r)
        self.locked = False
        self.bad_messages = 0

    def on_range(self, m):
        try:
            beam, stamp_ns, r = nc.range_from_msg(m)
        except nc.MessageError:
            self.bad_messages += 1
            return
        self.ranges[beam], self.t[beam] = r, stamp_ns * 1e-9

    def on_relative(self, m):
        try:
            t, d, r, _ = nc.net_relative_from_msg(m)
        except nc.MessageError:
            self.bad_messages += 1
            return
        self.relative = (t, d, r)

    def on_locked(self, m):
        self.locked = bool(m.data)

    def entities(self, eta, t: float) -> List:
        """The beams and the fitted plane from the pose eta [N, E, D, psi] at sim time t."""
        if eta is None:
            return []
        g = self.geom
        R = Rzyx(0.0, 0.0, float(eta[3]))
        p = np.asarray(eta[:3], dtype=float)
        o = p + R @ g.origin_body
        lines = []
        for i in range(N_BEAMS):
            r = self.ranges[i]
            if t - self.t[i] > MAX_AGE_S or math.isnan(r):
                continue
            b = R @ g.beams_body[i]
            end = o + (NO_RETURN_STUB_M if math.isinf(r) else r) * b
            color = NO_RETURN_COLOR if math.isinf(r) else BEAM_COLOR
            lines.append(_line([_pt(o), _pt(end)], color, 2.0))
        out = [_entity('dvl_forward_beams', t, lines=lines)] if lines else []
        plane = self._plane(p, float(eta[3]), t)
        if plane is not None:
            out.append(plane)
        return out

    def _plane(self, p, psi, t) -> Optional[object]:
        if not self.locked or self.relative is None:
            return None
        _, d, r = self.relative
        a = psi + r  # the normal's heading
        foot = p + d * np.array([math.cos(a), math.sin(a), 0.0])
        q = Quaternion(x=0.0, y=0.0, z=math.sin(a / 2.0), w=math.cos(a / 2.0))
        pose = Pose(position=Vector3(x=foot[0], y=foot[1], z=foot[2]), orientation=q)
        size = Vector3(x=0.02, y=PLANE_SIZE_M, z=PLANE_SIZE_M)
        return _entity(
            'net_plane',
            t,
            cubes=[CubePrimitive(pose=pose, size=size, color=PLANE_COLOR)],
            lines=[_line([_pt(p), _pt(foot)], PLANE_COLOR, 1.5)],
        )


def _pt(v) -> Point3:
    return Point3(x=float(v[0]), y=float(v[1]), z=float(v[2]))
