"""Live camera coverage of the net (pure: numpy; no rclpy): the coverage node's logic
(``coverage_node.py``), over the coverage core ``rov_bringup.net.coverage`` (camera footprint,
azimuth x depth grid).

The map: the site's cage net unrolled, frame ``net_cylinder`` (contract.NET_COVERAGE_FRAME):

* x = R * azimuth (m): the arc length along the nominal net circle of radius R (the site file's
  ``cage.radius_m``), azimuth from the cage centre, from North, clockwise (NED), in rad;
* y = depth (m, down); z = 0.

As a nav_msgs/OccupancyGrid (``net/coverage``): ``info.resolution`` = the cell's side s (m),
the same along the arc and in depth (an azimuth step of s / R rad); ``info.width`` = the
azimuth cells, ``info.height`` = the depth cells; ``info.origin.position`` = (R * az0, d0, 0)
with az0 (rad) and d0 (m) the sector's first azimuth and shallowest depth, identity
orientation; cell (i, j) (``data[j * width + i]``) is azimuth az0 + (i + 1/2) s / R and depth
d0 + (j + 1/2) s; ``data`` = 100 where the camera has seen the cell, 0 where not yet (no -1:
every cell of the sector is known to be net). The sector's far edges are rounded up to whole
cells. ``net/coverage_fraction`` (std_msgs/Float64) = the seen share of the map's cells.

Where the camera looks (a camera frame every 1 / ``camera_rate_hz`` sim s, on the estimate's
stamps): the vehicle's azimuth and depth from the estimate (odometry/filtered); with
``use_net_estimate`` (default) its distance d and relative heading r to the net from the
net-relative estimate (net/relative, while net/locked and no older than ``max_net_age_s``),
placed on the nominal cylinder: the camera pose is R - d from the centre on the vehicle's
azimuth phi, heading phi - r, so the footprint sees the net at the measured distance and
incidence whatever the net's real shape (the controller never knows it); no lock, no coverage.
Without ``use_net_estimate`` the estimate's pose is used against the nominal cylinder.
"""

import base64
import math
from typing import Optional

import numpy as np

from rov_bringup.net.coverage import CameraModel, CoverageGrid
from rov_msgs_py.params import CrossCheck, Param

OCCUPIED = 100
FREE = 0

SPECS = [
    Param('site_file', '', "the site's net cage ('' = config/site.yaml)", read_only=True),
    Param(
        'azimuth_deg',
        [-180.0, 180.0],
        'the mapped sector: azimuth from the cage centre (deg from North, clockwise), '
        'first < last, at most 360 deg wide',
        length=2,
        lo=-360.0,
        hi=720.0,
        read_only=True,
    ),
    Param(
        'depth_m',
        [0.0, 0.0],
        "the mapped sector's depths (m), shallow < deep; [0, 0] = the cage's whole depth",
        length=2,
        lo=0.0,
        hi=1000.0,
        read_only=True,
    ),
    Param(
        'resolution_m',
        0.25,
        'cell side along the net and in depth (m)',
        lo=0.02,
        hi=5.0,
        read_only=True,
    ),
    Param('camera_rate_hz', 5.0, 'camera frames per sim second', lo=0.1, hi=50.0),
    Param('publish_rate_hz', 1.0, 'net/coverage and its fraction per sim second', lo=0.05, hi=10.0),
    Param('hfov_deg', 70.0, "the camera's horizontal field of view (deg)", lo=1.0, hi=170.0),
    Param('vfov_deg', 50.0, "the camera's vertical field of view (deg)", lo=1.0, hi=170.0),
    Param('max_range_m', 3.0, 'the farthest net point the camera resolves (m)', lo=0.1, hi=50.0),
    Param('max_incidence_deg', 60.0, 'the steepest view on the net (deg)', lo=1.0, hi=89.0),
    Param(
        'camera_mount_m',
        [0.0, 0.0, 0.0],
        'the camera in base_link_frd (m)',
        length=3,
        lo=-5.0,
        hi=5.0,
    ),
    Param(
        'use_net_estimate',
        True,
        'place the camera by the net-relative estimate (only while '
        'locked); false: the estimate against the nominal cylinder',
    ),
    Param(
        'max_net_age_s', 1.0, 'a net estimate older than this places no camera (s)', lo=0.0, hi=10.0
    ),
]


def _sector_check(v) -> Optional[str]:
    a0, a1 = v['azimuth_deg']
    if not a0 < a1 <= a0 + 360.0:
        return f'azimuth_deg {list(v["azimuth_deg"])}: first < last <= first + 360'
    d0, d1 = v['depth_m']
    if not (d0 < d1 or d0 == d1 == 0.0):
        return f'depth_m {list(v["depth_m"])}: shallow < deep (or [0, 0])'
    return None


CHECKS = [CrossCheck(('azimuth_deg', 'depth_m'), _sector_check)]


def param_schema():
    """(specs, cross checks) of the coverage node, for the launcher's check."""
    return SPECS, CHECKS


def camera_of(p: dict) -> CameraModel:
    return CameraModel(
        hfov_deg=float(p['hfov_deg']),
        vfov_deg=float(p['vfov_deg']),
        max_range_m=float(p['max_range_m']),
        max_incidence_deg=float(p['max_incidence_deg']),
        mount_m=tuple(float(x) for x in p['camera_mount_m']),
    )


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class LiveCoverage:
    """The coverage map of one run, fed message by message; ``cage``: rov_msgs_py.site.Cage;
    ``p``: the SPECS values."""

    def __init__(self, cage, p: dict):
        self.cage = cage
        self.p = dict(p)
        R = float(cage.radius_m)
        s = float(p['resolution_m'])
        a0, a1 = (float(x) for x in p['azimuth_deg'])
        d0, d1 = (float(x) for x in p['depth_m'])
        if d0 == d1 == 0.0:
            d1 = float(cage.depth_m)
        if not (a0 < a1 <= a0 + 360.0 and d0 < d1):
            raise ValueError(f'coverage sector azimuth {a0}..{a1} deg, depth {d0}..{d1} m')
        self.radius_m, self.resolution_m = R, s
        step_deg = math.degrees(s / R)
        na = max(math.ceil((a1 - a0) / step_deg - 1e-9), 1)
        nz = max(math.ceil((d1 - d0) / s - 1e-9), 1)
        self.grid = CoverageGrid(
            (cage.centre_n, cage.centre_e),
            (a0, a0 + na * step_deg),
            (d0, d0 + nz * s),
            R,
            az_step_deg=step_deg,
            depth_step_m=s,
            camera=camera_of(p),
        )
        self.az0_rad, self.depth0_m = math.radians(a0), d0
        self.pose = None  # (t, [N, E, D, psi]) of the newest estimate
        self.locked = False
        self.net = None  # (t, d, r) of the newest net/relative
        self._next_frame = -math.inf
        self._next_publish = -math.inf
        self.frames = 0  # camera frames that looked at the net
        self.skipped = 0  # camera frames without a usable net estimate

    @property
    def width(self) -> int:
        return int(self.grid.covered.shape[0])

    @property
    def height(self) -> int:
        return int(self.grid.covered.shape[1])

    @property
    def fraction(self) -> float:
        return self.grid.fraction

    # ------------------------------------------------------------------ inputs
    def on_locked(self, flag: bool):
        self.locked = bool(flag)

    def on_relative(self, t: float, d: float, r: float):
        if math.isfinite(d) and math.isfinite(r):
            self.net = (float(t), float(d), float(r))

    def on_estimate(self, t: float, eta) -> bool:
        """The newest estimate [N, E, D, psi] at t: takes a camera frame when one is due ->
        True when the map changed."""
        self.pose = (float(t), [float(x) for x in eta[:4]])
        if t < self._next_frame:
            return False
        period = 1.0 / float(self.p['camera_rate_hz'])
        self._next_frame = t + period - 1e-9 if math.isfinite(self._next_frame) else t + period
        pose = self.camera_pose(t)
        if pose is None:
            self.skipped += 1
            return False
        self.frames += 1
        return self.grid.observe(pose, near=True) > 0  # only the cells in reach

    def publish_due(self, t: float) -> bool:
        """True once per 1 / publish_rate_hz of sim time (the first estimate included)."""
        if t < self._next_publish:
            return False
        self._next_publish = t + 1.0 / float(self.p['publish_rate_hz']) - 1e-9
        return True

    def camera_pose(self, t: float):
        """[N, E, D, psi] for the coverage core at t, None when the camera cannot be placed."""
        if self.pose is None:
            return None
        n, e, dpt, psi = self.pose[1]
        if not self.p['use_net_estimate']:
            return [n, e, dpt, psi]
        if not self.locked or self.net is None or t - self.net[0] > self.p['max_net_age_s']:
            return None
        _tn, d, r = self.net
        cn, ce = self.cage.centre_n, self.cage.centre_e
        phi = math.atan2(e - ce, n - cn)
        rho = self.radius_m - d
        return [cn + rho * math.cos(phi), ce + rho * math.sin(phi), dpt, wrap(phi - r)]

    # ------------------------------------------------------------------ output
    def grid_fields(self) -> dict:
        """The OccupancyGrid's values (see the module docstring): width, height, resolution,
        origin (x, y), data (bytes of int8, row j = depth cell, x fastest)."""
        data = np.where(self.grid.covered.T, OCCUPIED, FREE).astype(np.int8)
        return dict(
            width=self.width,
            height=self.height,
            resolution=self.resolution_m,
            origin_x=self.radius_m * self.az0_rad,
            origin_y=self.depth0_m,
            data=data.tobytes(),
        )


def decode_grid(width, height, resolution, origin_x, origin_y, data, radius_m) -> dict:
    """An OccupancyGrid of net/coverage back to the map: azimuth and depth cell edges (deg, m)
    and covered (bool, width x height: [azimuth, depth]). ValueError when it is not one."""
    w, h = int(width), int(height)
    a = np.frombuffer(bytes(np.asarray(data, dtype=np.int8).tobytes()), dtype=np.int8)
    if w <= 0 or h <= 0 or a.size != w * h or not resolution > 0.0 or not radius_m > 0.0:
        raise ValueError(f'not a coverage grid: {w} x {h}, {a.size} cells, s = {resolution}')
    if not np.all((a == OCCUPIED) | (a == FREE)):
        raise ValueError('coverage grid cells must be 0 or 100')
    s = float(resolution)
    az0 = math.degrees(float(origin_x) / float(radius_m))
    step = math.degrees(s / float(radius_m))
    return dict(
        az_edges_deg=az0 + step * np.arange(w + 1),
        depth_edges_m=float(origin_y) + s * np.arange(h + 1),
        covered=(a.reshape(h, w) == OCCUPIED).T.copy(),
    )


def page_map(fields: dict, radius_m: float, fraction: float, seq: int) -> dict:
    """The console's ``coverage`` message: the grid's geometry and its cells as bits (base64
    of numpy.packbits over data > 0, row j = depth cell, x fastest, most significant bit
    first)."""
    a = np.frombuffer(fields['data'], dtype=np.int8) > 0
    s = float(fields['resolution'])
    return {
        'type': 'coverage',
        'seq': int(seq),
        'width': int(fields['width']),
        'height': int(fields['height']),
        'az0_deg': math.degrees(fields['origin_x'] / radius_m),
        'az_step_deg': math.degrees(s / radius_m),
        'depth0_m': float(fields['origin_y']),
        'depth_step_m': s,
        'fraction': float(fraction),
        'bits': base64.b64encode(np.packbits(a).tobytes()).decode('ascii'),
    }


def forward_dvl_on(files, namespace: str) -> bool:
    """Would the run's sim (parameter files ``files`` in load order) have the forward DVL on:
    its ``dvl_forward`` or its vehicle file's ``dvl_forward.enabled`` (rov_sim.net_sensing). A
    file that does not parse is skipped (the launcher's parameter check refuses it)."""
    from rov_msgs_py import params as pm
    from rov_msgs_py.dvl_forward import load_geometry
    from rov_sim.sim_params import vehicle_path

    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    fqn = f'{ns}/sim'
    vals = {'dvl_forward': False, 'vehicle_file': ''}
    for path in files:
        try:
            entries = pm.read_params_file(path)
        except pm.ParamsFileError:  # the launcher's check says why, and stops
            continue
        for pattern, params in entries:
            if pm.matches(pattern, fqn):
                vals.update({k: v for k, v in params.items() if k in vals})
    if bool(vals['dvl_forward']):
        return True
    try:
        return bool(load_geometry(vehicle_path(vals['vehicle_file']))[0])
    except (OSError, ValueError):  # a vehicle file the sim will refuse with the reason
        return False
