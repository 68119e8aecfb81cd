"""Camera coverage of the net (pure: numpy): a camera footprint model (field of view and range)
projected on the net, parameterised like the net-sector survey by azimuth (from the cage
centre, from North, clockwise) and depth, and the fraction of a sector it has seen.

A cell of the grid (azimuth x depth) stands for the net point P at its centre, on the net's
surface r(azimuth, depth) around the centre (a nominal cylinder, or any callable: the
simulator's deformed net for the truth). A camera pose [N, E, D, psi] (roll and pitch level,
the camera looking along body +x from the body origin plus its mount) sees P when P lies
inside the horizontal and vertical fields of view, within the range, and the view ray meets the
net within the largest incidence angle (to the net's radial normal). A cell seen once is
covered.
"""

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np


@dataclass(frozen=True)
class CameraModel:
    """hfov_deg / vfov_deg: the full fields of view; max_range_m: the farthest net point the
    camera resolves (turbidity); max_incidence_deg: the steepest view on the net; mount_m: the
    camera's position in the body frame (FRD)."""

    hfov_deg: float = 70.0
    vfov_deg: float = 50.0
    max_range_m: float = 3.0
    max_incidence_deg: float = 60.0
    mount_m: tuple = (0.0, 0.0, 0.0)

    def footprint(self, distance_m: float):
        """(width, height) (m) of the footprint on a flat net distance_m ahead, square on."""
        return (
            2.0 * distance_m * math.tan(math.radians(self.hfov_deg) / 2.0),
            2.0 * distance_m * math.tan(math.radians(self.vfov_deg) / 2.0),
        )


class CoverageGrid:
    """The sector az_deg[0] .. az_deg[1] (increasing) x depth_m[0] .. depth_m[1] in cells of
    az_step_deg x depth_step_m; ``radius``: r(az_rad array, depth array) -> radius array, or a
    number (a cylinder)."""

    def __init__(
        self,
        centre,
        az_deg,
        depth_m,
        radius,
        az_step_deg: float = 0.25,
        depth_step_m: float = 0.1,
        camera: Optional[CameraModel] = None,
    ):
        a0, a1 = float(az_deg[0]), float(az_deg[1])
        z0, z1 = float(depth_m[0]), float(depth_m[1])
        if not (a1 > a0 and z1 > z0 and az_step_deg > 0.0 and depth_step_m > 0.0):
            raise ValueError('coverage grid needs increasing azimuth and depth, positive steps')
        self.centre = np.asarray(centre, dtype=float)[:2].copy()
        self.camera = camera or CameraModel()
        na = max(int(round((a1 - a0) / az_step_deg)), 1)
        nz = max(int(round((z1 - z0) / depth_step_m)), 1)
        self.az_edges = np.radians(np.linspace(a0, a1, na + 1))
        self.depth_edges = np.linspace(z0, z1, nz + 1)
        az = 0.5 * (self.az_edges[:-1] + self.az_edges[1:])
        z = 0.5 * (self.depth_edges[:-1] + self.depth_edges[1:])
        self.az, self.depth = np.meshgrid(az, z, indexing='ij')  # na x nz
        if callable(radius):
            r = np.asarray(radius(self.az, self.depth), dtype=float)
        else:
            r = np.full(self.az.shape, float(radius))
        self.radius = r
        self.points = np.stack(
            (
                self.centre[0] + r * np.cos(self.az),
                self.centre[1] + r * np.sin(self.az),
                self.depth,
            ),
            axis=-1,
        )
        self.covered = np.zeros(self.az.shape, dtype=bool)
        self.frames = 0

    def seen(self, pose, cells=None) -> np.ndarray:
        """The cells the camera sees from pose [N, E, D, psi] (bool, na x nz; ``cells``: only
        those of this index, e.g. :meth:`near`'s, bool of their shape)."""
        cam = self.camera
        pts = self.points if cells is None else self.points[cells]
        azc = self.az if cells is None else self.az[cells]
        n, e, d, psi = (float(x) for x in pose[:4])
        c, s = math.cos(psi), math.sin(psi)
        mx, my, mz = cam.mount_m
        o = np.array([n + c * mx - s * my, e + s * mx + c * my, d + mz])
        v = pts - o
        x = c * v[..., 0] + s * v[..., 1]
        y = -s * v[..., 0] + c * v[..., 1]
        z = v[..., 2]
        rng = np.sqrt(x * x + y * y + z * z)
        ok = (x > 1e-9) & (rng <= cam.max_range_m)
        ok &= np.abs(np.arctan2(y, np.maximum(x, 1e-12))) <= math.radians(cam.hfov_deg) / 2.0
        ok &= np.abs(np.arctan2(z, np.maximum(x, 1e-12))) <= math.radians(cam.vfov_deg) / 2.0
        # incidence: the view ray against the net's radial normal (cos >= cos max)
        nr = np.stack((np.cos(azc), np.sin(azc)), axis=-1)
        cos_inc = (v[..., 0] * nr[..., 0] + v[..., 1] * nr[..., 1]) / np.maximum(rng, 1e-12)
        ok &= cos_inc >= math.cos(math.radians(cam.max_incidence_deg))
        return ok

    def near(self, pose):
        """The index (numpy.ix_) of the cells the camera at pose could see at all: within its
        range in depth and within asin(range / r_min) of its azimuth (a net point at radius r
        and azimuth delta off the camera's is at least r |sin delta| from it); None: all."""
        cam = self.camera
        n, e, d, psi = (float(x) for x in pose[:4])
        c, s = math.cos(psi), math.sin(psi)
        mx, my, mz = cam.mount_m
        on, oe = n + c * mx - s * my - self.centre[0], e + s * mx + c * my - self.centre[1]
        r_min = float(np.min(self.radius))
        if cam.max_range_m >= r_min:
            return None
        half = math.asin(cam.max_range_m / r_min)
        daz = (self.az[:, 0] - math.atan2(oe, on) + math.pi) % (2.0 * math.pi) - math.pi
        cols = np.flatnonzero(np.abs(daz) <= half)
        rows = np.flatnonzero(np.abs(self.depth[0, :] - (d + mz)) <= cam.max_range_m)
        return np.ix_(cols, rows)

    def observe(self, pose, near: bool = False) -> int:
        """Mark what the camera sees from pose -> the number of newly covered cells; ``near``:
        look only at :meth:`near`'s cells (the same result, less work on a large grid)."""
        cells = self.near(pose) if near else None
        if cells is None:
            s = self.seen(pose) & ~self.covered
            self.covered |= s
        else:
            s = self.seen(pose, cells) & ~self.covered[cells]
            self.covered[cells] |= s
        self.frames += 1
        return int(np.count_nonzero(s))

    @property
    def fraction(self) -> float:
        """The covered share of the sector's cells."""
        return float(np.count_nonzero(self.covered)) / float(self.covered.size)

    def to_dict(self) -> dict:
        return dict(
            az_deg=[float(math.degrees(self.az_edges[0])), float(math.degrees(self.az_edges[-1]))],
            depth_m=[float(self.depth_edges[0]), float(self.depth_edges[-1])],
            cells=[int(x) for x in self.covered.shape],
            fraction=self.fraction,
        )


def cylinder(radius_m: float) -> Callable:
    """r(az, depth) of a cylinder."""
    return lambda az, z: np.full(np.shape(az), float(radius_m))
