"""Sensor mounting and frames (pure: numpy, rotations and angle wrap from rov_msgs_py.kinematics).
Applied once, in the bridge, so that every message leaves the bridge in the contract's frames
(``base_link_frd`` body, ``map_ned`` world).

Conventions (docs/bridge.md has the drawings):

* Body frame FRD, origin at the vehicle's CO (the control origin of the vehicle file).
* A sensor's mounting is the rotation from the sensor frame to the body frame given as
  roll, pitch, yaw in degrees (ZYX: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, so ``v_body = R v_s``)
  and its position ``r`` in the body frame (m).
* DVL: ``v_body = R_mount v_dvl - omega x r_dvl`` (the DVL measures the velocity of the point
  where it sits); ``C_body = R C_dvl R^T``. The bridge knows only the yaw rate (from the
  heading), so ``omega = [0, 0, r]`` (the 4-DOF model: roll and pitch rates are taken as 0).
* USBL: the transceiver frame has its origin at ``transceiver_ned`` (m, in ``map_ned``) and its
  x axis at ``transceiver_yaw_deg`` from north (0 for a north-up fix); the fix ``(x, y)`` is
  read as (north, east) or (east, north) of that frame (``xy_axes``). The depth field is the
  transponder depth below the surface (``map_ned`` has D = 0 at the surface) unless
  ``depth_relative``, then it is added to the transceiver's D. The transponder sits at
  ``r_t`` on the vehicle: ``p_CO = p_transponder - Rz(psi) r_t``.
* Heading: HDT is true heading; HDG is magnetic: true = magnetic + deviation + variation, where
  the variation is the sentence's (if present and ``use_sentence_variation``) or the
  configured magnetic declination (east positive). A compass whose forward axis is turned by
  ``mount_yaw_deg`` about z from the body x axis reads psi + mount_yaw: the bridge subtracts it.
* Depth: the pressure the bridge publishes is the one the EKF turns back into the CO depth with
  the contract's atmospheric pressure and the configured water density: a pressure sensor's
  reading is shifted by (contract p_atm - surface pressure measured on the bench) and by
  ``- rho g z_s`` for a sensor ``z_s`` metres below the CO (roll = pitch = 0).
"""

import math
from typing import Optional, Sequence

import numpy as np

from rov_msgs_py.kinematics import rot_x, rot_y, rot_z, wrap_angle_array

__all__ = [
    'rot_rpy',
    'DvlMounting',
    'UsblFrame',
    'HeadingCorrection',
    'DepthCorrection',
    'YawRateEstimator',
    'XY_AXES',
]

XY_AXES = ('north_east', 'east_north')


def rot_rpy(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Sensor -> body rotation from roll, pitch, yaw (degrees, ZYX): the product of the
    elementary rotations of rov_msgs_py.kinematics (kept as a product, not the closed-form
    ``kinematics.Rzyx``, so the mounting matrices stay bit-identical)."""
    return (
        rot_z(math.radians(yaw_deg))
        @ rot_y(math.radians(pitch_deg))
        @ rot_x(math.radians(roll_deg))
    )


def _vec3(v, name) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError('%s must be 3 finite numbers, got %r' % (name, v))
    return a


class DvlMounting:
    """DVL frame -> body frame, with the lever-arm correction."""

    def __init__(
        self,
        rpy_deg: Sequence[float] = (0.0, 0.0, 0.0),
        xyz_m: Sequence[float] = (0.0, 0.0, 0.0),
        lever_arm: bool = True,
    ):
        self.R = rot_rpy(*_vec3(rpy_deg, 'DVL mounting rpy'))
        self.r = _vec3(xyz_m, 'DVL position')
        self.lever_arm = bool(lever_arm)

    def to_body(self, v_dvl, yaw_rate: float = 0.0) -> np.ndarray:
        v = self.R @ _vec3(v_dvl, 'DVL velocity')
        if self.lever_arm:
            v = v - np.cross([0.0, 0.0, float(yaw_rate)], self.r)
        return v

    def cov_to_body(self, cov) -> np.ndarray:
        C = np.asarray(cov, dtype=float).reshape(3, 3)
        return self.R @ C @ self.R.T

    def from_body(self, v_body, yaw_rate: float = 0.0) -> np.ndarray:
        """Inverse of :meth:`to_body` (fake devices, tests)."""
        v = _vec3(v_body, 'body velocity')
        if self.lever_arm:
            v = v + np.cross([0.0, 0.0, float(yaw_rate)], self.r)
        return self.R.T @ v


class UsblFrame:
    """USBL transceiver frame -> ``map_ned`` position of the vehicle's CO."""

    def __init__(
        self,
        transceiver_ned: Sequence[float] = (0.0, 0.0, 0.0),
        transceiver_yaw_deg: float = 0.0,
        xy_axes: str = 'north_east',
        depth_relative: bool = False,
        transponder_xyz_m: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        if xy_axes not in XY_AXES:
            raise ValueError('xy_axes must be one of %s, got %r' % (list(XY_AXES), xy_axes))
        self.origin = _vec3(transceiver_ned, 'USBL transceiver position')
        self.yaw = math.radians(float(transceiver_yaw_deg))
        self.R = rot_z(self.yaw)[:2, :2]
        self.xy_axes = xy_axes
        self.depth_relative = bool(depth_relative)
        self.r_t = _vec3(transponder_xyz_m, 'USBL transponder position')

    def to_ned(self, x: float, y: float, depth: float, psi: Optional[float]) -> np.ndarray:
        """Fix (transceiver frame) -> CO position [N, E, D]. ``psi`` (rad) is needed only
        when the transponder is off the CO; None = unknown (then the offset is ignored)."""
        ne = np.array([x, y] if self.xy_axes == 'north_east' else [y, x], dtype=float)
        ne = self.origin[:2] + self.R @ ne
        d = float(depth) + (self.origin[2] if self.depth_relative else 0.0)
        p = np.array([ne[0], ne[1], d])
        if psi is not None and np.any(self.r_t):
            p = p - rot_z(psi) @ self.r_t
        return p

    def from_ned(self, p_co, psi: float = 0.0):
        """Inverse of :meth:`to_ned`: CO position -> (x, y, depth) in the transceiver frame."""
        p = _vec3(p_co, 'CO position')
        if np.any(self.r_t):
            p = p + rot_z(psi) @ self.r_t
        ne = self.R.T @ (p[:2] - self.origin[:2])
        x, y = (ne[0], ne[1]) if self.xy_axes == 'north_east' else (ne[1], ne[0])
        d = p[2] - (self.origin[2] if self.depth_relative else 0.0)
        return float(x), float(y), float(d)


class HeadingCorrection:
    """Compass reading (deg) -> body heading psi (rad, NED, wrapped to (-pi, pi])."""

    def __init__(
        self,
        declination_deg: float = 0.0,
        use_sentence_variation: bool = True,
        mount_yaw_deg: float = 0.0,
    ):
        for v, n in ((declination_deg, 'declination'), (mount_yaw_deg, 'mount yaw')):
            if not math.isfinite(float(v)):
                raise ValueError('%s must be finite' % n)
        self.declination_deg = float(declination_deg)
        self.use_sentence_variation = bool(use_sentence_variation)
        self.mount_yaw_deg = float(mount_yaw_deg)

    def from_true(self, heading_deg: float) -> float:
        return wrap_angle_array(math.radians(float(heading_deg) - self.mount_yaw_deg))

    def from_magnetic(
        self,
        magnetic_deg: float,
        deviation_deg: Optional[float] = None,
        variation_deg: Optional[float] = None,
    ) -> float:
        var = (
            variation_deg
            if (variation_deg is not None and self.use_sentence_variation)
            else self.declination_deg
        )
        return self.from_true(float(magnetic_deg) + (deviation_deg or 0.0) + var)

    def to_magnetic_deg(self, psi: float) -> float:
        """Inverse for fake devices: the magnetic reading (no deviation) for a body heading."""
        return (math.degrees(psi) + self.mount_yaw_deg - self.declination_deg) % 360.0


class DepthCorrection:
    """Depth or pressure readings -> the absolute pressure (Pa) to publish on sensors/pressure."""

    def __init__(
        self,
        water_density: float = 1025.0,
        atmospheric_pressure_pa: float = 101325.0,
        surface_pressure_pa: float = 101325.0,
        sensor_z_m: float = 0.0,
        gravity: float = 9.80665,
    ):
        vals = (water_density, atmospheric_pressure_pa, surface_pressure_pa, sensor_z_m)
        if not all(math.isfinite(float(v)) for v in vals) or water_density <= 0:
            raise ValueError('depth correction: finite values, water density > 0')
        self.rho = float(water_density)
        self.p_atm = float(atmospheric_pressure_pa)
        self.p_surface = float(surface_pressure_pa)
        self.z_s = float(sensor_z_m)
        self.g = float(gravity)

    def co_depth_from_depth(self, sensor_depth_m: float) -> float:
        return float(sensor_depth_m) - self.z_s

    def from_depth(self, sensor_depth_m: float) -> float:
        """A depth reading of the sensor (m below the surface) -> pressure to publish."""
        return self.p_atm + self.rho * self.g * self.co_depth_from_depth(sensor_depth_m)

    def from_pressure(self, pressure_pa: float) -> float:
        """An absolute pressure reading of the sensor (Pa) -> pressure to publish."""
        return float(pressure_pa) - self.p_surface + self.p_atm - self.rho * self.g * self.z_s

    def sensor_pressure_for_co_depth(self, co_depth_m: float) -> float:
        """Inverse for fake devices: what a pressure sensor reads at this CO depth."""
        return self.p_surface + self.rho * self.g * (float(co_depth_m) + self.z_s)

    def depth_variance_to_pressure(self, sigma_m: float) -> float:
        return float((sigma_m * self.rho * self.g) ** 2)


class YawRateEstimator:
    """Yaw rate from successive headings (finite difference, first-order low-pass ``tau_s``)
    for the DVL lever-arm correction; 0 until two headings have arrived, and again after a gap
    longer than ``max_gap_s``."""

    def __init__(self, tau_s: float = 0.3, max_gap_s: float = 1.0):
        self.tau = max(float(tau_s), 1e-6)
        self.max_gap = float(max_gap_s)
        self._t = None
        self._psi = None
        self.rate = 0.0

    def update(self, t: float, psi: float) -> float:
        if self._t is not None:
            dt = t - self._t
            if dt > self.max_gap or dt <= 0.0:
                self.rate = 0.0 if dt > self.max_gap else self.rate
            else:
                raw = wrap_angle_array(psi - self._psi) / dt
                a = dt / (self.tau + dt)
                self.rate += a * (raw - self.rate)
        if self._t is None or t > self._t:
            self._t, self._psi = t, psi
        return self.rate

    def value(self, t: float) -> float:
        if self._t is None or t - self._t > self.max_gap:
            return 0.0
        return self.rate
