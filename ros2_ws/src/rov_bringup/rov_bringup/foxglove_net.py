"""The forward DVL in the Foxglove scene (issue 28; foxglove-sdk schemas, no rclpy): each beam
as a line from the sensor's mount along its direction, drawn from the vehicle's estimate
(what the vehicle sees): a return to its range (green), no return within range (+inf) as a
short grey stub, an invalid beam (nan) not at all. Fed message by message (``on_range``);
:meth:`entities` gives the SceneEntities in map_ned. The fitted net plane and the coverage are
foxglove_scene.net_entities / coverage_entity (from console_net.NetView)."""

import math
from typing import List

import numpy as np
from foxglove.messages import Color, Point3

from rov_bringup.foxglove_scene import _entity, _line
from rov_msgs_py import net_convert as nc
from rov_msgs_py.dvl_forward import N_BEAMS, load_geometry
from rov_msgs_py.kinematics import Rzyx
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

BEAM_COLOR = Color(r=0.4, g=1.0, b=0.4, a=0.95)
NO_RETURN_COLOR = Color(r=0.6, g=0.6, b=0.6, a=0.6)
NO_RETURN_STUB_M = 1.0
#: a beam older than this (s) is not drawn (the sensor stopped)
MAX_AGE_S = 2.0


class BeamView:
    def __init__(self, vehicle_file: str = ''):
        self.geom = load_geometry(vehicle_file or DEFAULT_VEHICLE_FILE)[1]
        self.ranges = [math.nan] * N_BEAMS
        self.t = [-math.inf] * N_BEAMS
        self.bad_messages = 0

    def on_range(self, m):
        try:
            beam, stamp_ns, r = nc.range_from_msg(m)
        except nc.MessageError:
            self.bad_messages += 1
            return
        self.ranges[beam], self.t[beam] = r, stamp_ns * 1e-9

    def entities(self, eta, t: float) -> List:
        """The beams from the pose eta [N, E, D, psi] at sim time t."""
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
        return [_entity('dvl_forward_beams', t, lines=lines)] if lines else []


def _pt(v) -> Point3:
    return Point3(x=float(v[0]), y=float(v[1]), z=float(v[2]))
