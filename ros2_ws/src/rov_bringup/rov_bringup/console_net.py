"""The net in the console and the Foxglove view (issue 28; pure: the message types in, dicts
out, no rclpy): the forward DVL's lock (net/locked), the net distance and relative heading
(net/relative), the camera coverage map (net/coverage, nav_msgs/OccupancyGrid, see
coverage_live) and its fraction (net/coverage_fraction).

:meth:`NetView.snapshot` is the ``net`` block of the console's state message (None until a net
topic arrived, so a run without the forward DVL sends exactly what it did before);
:meth:`NetView.map_message` the page's ``coverage`` message, sent when a new map arrives and
with the hello of a page that connects (docs/console.md).
"""

import math
from typing import Optional

import numpy as np

from rov_bringup import coverage_live as cl
from rov_msgs_py import net_convert as nc
from rov_msgs_py.setpoint import MessageError


class NetView:
    """What the console knows of the net; ``radius_m``: the site cage's radius (the map's x is
    R * azimuth)."""

    def __init__(self, radius_m: float):
        self.radius_m = float(radius_m)
        self.locked: Optional[bool] = None
        self.relative = None  # (t, d, r)
        self.fraction: Optional[float] = None
        self.map: Optional[dict] = None  # the page's coverage message (never mutated)
        self.covered = None  # bool [azimuth, depth] of the newest map
        self.edges = None  # (azimuth edges deg, depth edges m)
        self.seq = 0
        self.bad_messages = 0

    @property
    def seen(self) -> bool:
        return (
            self.locked is not None
            or self.relative is not None
            or self.map is not None
            or self.fraction is not None
        )

    def on_locked(self, m):
        self.locked = bool(m.data)

    def on_relative(self, m):
        try:
            t, d, r, _cov = nc.net_relative_from_msg(m)
        except (MessageError, ValueError):
            self.bad_messages += 1
            return
        self.relative = (t, d, r)

    def on_fraction(self, m):
        x = float(m.data)
        if math.isfinite(x):
            self.fraction = x

    def on_coverage(self, m) -> bool:
        """A net/coverage grid -> True when it is a coverage map (then :attr:`map` is new)."""
        i = m.info
        try:
            d = cl.decode_grid(
                i.width,
                i.height,
                i.resolution,
                i.origin.position.x,
                i.origin.position.y,
                np.asarray(m.data, dtype=np.int8),
                self.radius_m,
            )
        except ValueError:
            self.bad_messages += 1
            return False
        self.covered = d['covered']
        self.edges = (d['az_edges_deg'], d['depth_edges_m'])
        fields = dict(
            width=int(i.width),
            height=int(i.height),
            resolution=float(i.resolution),
            origin_x=float(i.origin.position.x),
            origin_y=float(i.origin.position.y),
            data=np.asarray(m.data, dtype=np.int8).tobytes(),
        )
        self.seq += 1
        frac = float(np.count_nonzero(self.covered)) / float(self.covered.size)
        msg = cl.page_map(fields, self.radius_m, frac, self.seq)
        msg['t'] = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.map = msg
        return True

    def map_message(self) -> Optional[dict]:
        return self.map

    def snapshot(self) -> Optional[dict]:
        """The state message's ``net`` block: lock, distance (m) and relative heading (deg) of
        the newest net/relative (their stamp ``t``), the covered fraction, the map's seq."""
        if not self.seen:
            return None
        t = d = r = None
        if self.relative is not None:
            t, d, r = self.relative
            r = math.degrees(r)
        frac = self.fraction
        if frac is None and self.map is not None:
            frac = self.map['fraction']
        return {
            'locked': self.locked,
            'distance_m': d,
            'rel_heading_deg': r,
            't': t,
            'fraction': frac,
            'map_seq': self.seq if self.map is not None else None,
        }
