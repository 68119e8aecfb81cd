"""Input decoders (pure): one raw line -> one measurement in the contract's frames and units.

Each decoder ``claims`` the lines meant for it (by sentence address / report prefix, so several
inputs can share one link) and ``decode`` returns a :class:`Measurement`, ``None`` for a valid
line that carries nothing to publish (a DVL dead-reckoning report, a water temperature), or
raises :class:`~rov_bridge.ParseError` (malformed: checksum, truncation, field count, NaN) or
:class:`Rejected` (well-formed but unusable: invalid velocity, USBL status V, another
transponder, a predicted fix).

===========  ===========================================  ==========================================
input        lines                                        measurement ``value``
===========  ===========================================  ==========================================
dvl          Water Linked JSON ``velocity`` (TCP) or      body velocity [u, v, w] (m/s), ``cov`` 3x3
             serial ``wrz`` (``position_local`` / wrp:    in the body frame
             None)
usbl         ``$PSIMSSB`` (Cartesian)                     CO position [N, E, D] in map_ned,
                                                          ``sigma`` (horizontal, vertical)
compass      ``$--HDT`` true / ``$--HDG`` magnetic        heading [psi] (rad, NED), ``sigma``
                                                          (rad)
depth        ``$--DPT`` / ``$--XDR`` (P) / ``$PBAR30``    [absolute pressure to publish (Pa)],
                                                          ``sigma`` (m of depth)
===========  ===========================================  ==========================================
"""

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from rov_bridge import ParseError, bar30, nmea, waterlinked
from rov_bridge.frames import DepthCorrection, DvlMounting, HeadingCorrection, UsblFrame

__all__ = [
    'Rejected',
    'Measurement',
    'DvlDecoder',
    'UsblDecoder',
    'CompassDecoder',
    'DepthDecoder',
    'check_surface_band',
    'SURFACE_BAND_M',
    'address_of',
    'resolve_time_of_day',
    'DVL_FORMATS',
    'DEPTH_FORMATS',
    'INPUTS',
    'OPTIONAL_INPUTS',
    'ALL_INPUTS',
]

INPUTS = ('dvl', 'usbl', 'compass', 'depth')
#: inputs shown in the diagnostics only when configured (issue 28: a forward-mounted A50,
#: rov_bridge.forward_dvl)
OPTIONAL_INPUTS = ('dvl_forward',)
ALL_INPUTS = INPUTS + OPTIONAL_INPUTS
DVL_FORMATS = ('json', 'serial')
DEPTH_FORMATS = ('dpt', 'xdr', 'bar30')


class Rejected(ValueError):
    """A well-formed message whose content must not be used; the text says why."""


@dataclass
class Measurement:
    input: str
    value: np.ndarray
    cov: Optional[np.ndarray] = None  # dvl: 3x3 (m/s)^2
    sigma: Tuple[float, ...] = ()
    device_time: Optional[float] = None  # Unix s (dvl), or seconds of the UTC day (usbl)


def address_of(line) -> str:
    """'HDT', 'PSIMSSB', ... of an NMEA-looking line, the report prefix of a Water Linked serial
    line ('wrz'), '{' for JSON; '' when nothing recognisable (no parsing, no validation)."""
    if isinstance(line, (bytes, bytearray)):
        line = bytes(line[:32]).decode('ascii', errors='replace')
    if not isinstance(line, str):
        return ''
    s = line.lstrip()
    if s.startswith('{'):
        return '{'
    if s[:1] in ('$', '!'):
        addr = s[1:].split(',', 1)[0].split('*', 1)[0]
        return addr if addr.startswith('P') else addr[2:]
    if s.startswith('wr'):
        return s[:3]
    return ''


def resolve_time_of_day(tod_s: float, now_unix: float) -> float:
    """Seconds of the UTC day (hhmmss.ss of a sentence) -> Unix time nearest to ``now_unix``."""
    day0 = math.floor(now_unix / 86400.0) * 86400.0
    t = day0 + float(tod_s)
    if t - now_unix > 43200.0:
        t -= 86400.0
    elif now_unix - t > 43200.0:
        t += 86400.0
    return t


class DvlDecoder:
    def __init__(
        self,
        fmt: str = 'json',
        mounting: Optional[DvlMounting] = None,
        min_sigma: float = 0.005,
        max_sigma: float = 1.0,
    ):
        if fmt not in DVL_FORMATS:
            raise ValueError('dvl format must be one of %s, got %r' % (list(DVL_FORMATS), fmt))
        self.fmt = fmt
        self.mounting = mounting or DvlMounting()
        self.min_sigma = float(min_sigma)
        self.max_sigma = float(max_sigma)
        self.dead_reckoning = None  # last position_local / wrp report

    def claims(self, line) -> bool:
        a = address_of(line)
        return a == '{' if self.fmt == 'json' else a in ('wrz', 'wrp')

    def decode(self, line, yaw_rate: float = 0.0) -> Optional[Measurement]:
        rep = waterlinked.parse_json(line) if self.fmt == 'json' else waterlinked.parse_serial(line)
        if isinstance(rep, waterlinked.PositionReport):
            self.dead_reckoning = rep
            return None
        if isinstance(rep, waterlinked.WaterVelocityReport):
            raise Rejected('DVL water-tracking velocity (relative to the water, not the bottom)')
        if not rep.valid:
            raise Rejected('DVL velocity not valid (no bottom lock)')
        if rep.status != 0:
            raise Rejected('DVL status %d (not ok)' % rep.status)
        v = self.mounting.to_body(rep.velocity, yaw_rate)
        C = self.mounting.cov_to_body(rep.covariance)
        C = 0.5 * (C + C.T)
        var = np.clip(np.diag(C), self.min_sigma**2, None)
        if np.max(var) > self.max_sigma**2:
            raise Rejected(
                'DVL covariance too large (sigma %.3f m/s > %.3f)'
                % (math.sqrt(float(np.max(var))), self.max_sigma)
            )
        C[np.diag_indices(3)] = var
        tov = rep.time_of_validity
        return Measurement(
            'dvl', v, cov=C, device_time=None if tov is None or tov <= 0 else tov * 1e-6
        )


class UsblDecoder:
    def __init__(
        self,
        frame: Optional[UsblFrame] = None,
        transponder: str = '',
        accept_filters: str = 'MF',
        sigma_h: float = 0.15,
        min_sigma_h: float = 0.05,
        sigma_v: float = 0.3,
        require_checksum: bool = True,
    ):
        self.frame = frame or UsblFrame()
        self.transponder = transponder.strip()
        self.accept_filters = accept_filters
        self.sigma_h = float(sigma_h)
        self.min_sigma_h = float(min_sigma_h)
        self.sigma_v = float(sigma_v)
        self.require_checksum = bool(require_checksum)

    def claims(self, line) -> bool:
        return address_of(line) == 'PSIMSSB'

    def decode(self, line, psi: Optional[float] = None) -> Measurement:
        f = nmea.parse_psimssb(line, self.require_checksum)
        if not f.valid:
            raise Rejected(
                'USBL fix status V (invalid)%s'
                % (' error %s' % f.error_code if f.error_code else '')
            )
        if f.error_code:
            raise Rejected('USBL error code %s' % f.error_code)
        if self.transponder and f.transponder != self.transponder:
            raise Rejected(
                'USBL fix of transponder %s (configured %s)' % (f.transponder, self.transponder)
            )
        if f.coord_system != 'C':
            raise Rejected(
                'USBL coordinate system %s (only C, Cartesian, is supported)' % f.coord_system
            )
        if f.orientation not in ('N', 'H'):
            raise Rejected(
                'USBL orientation %s (N north-up, or H with the transceiver yaw)' % f.orientation
            )
        if f.filter not in self.accept_filters:
            raise Rejected(
                'USBL %s fix (accepted: %s)'
                % (
                    {'M': 'measured', 'F': 'filtered', 'P': 'predicted'}[f.filter],
                    self.accept_filters,
                )
            )
        p = self.frame.to_ned(f.x, f.y, f.depth, psi)
        sh = f.accuracy if (f.accuracy is not None and f.accuracy > 0) else self.sigma_h
        return Measurement(
            'usbl', p, sigma=(max(sh, self.min_sigma_h), self.sigma_v), device_time=f.time_s
        )


class CompassDecoder:
    def __init__(
        self,
        correction: Optional[HeadingCorrection] = None,
        sigma_deg: float = 0.5,
        accept: Sequence[str] = ('HDT', 'HDG'),
        require_checksum: bool = True,
    ):
        self.correction = correction or HeadingCorrection()
        self.sigma = math.radians(float(sigma_deg))
        self.accept = tuple(accept)
        self.require_checksum = bool(require_checksum)
        self.water_temperature_c = None

    def claims(self, line) -> bool:
        return address_of(line) in self.accept + ('MTW',)

    def decode(self, line) -> Optional[Measurement]:
        a = address_of(line)
        if a == 'HDT':
            psi = self.correction.from_true(nmea.parse_hdt(line, self.require_checksum).heading_deg)
        elif a == 'HDG':
            h = nmea.parse_hdg(line, self.require_checksum)
            psi = self.correction.from_magnetic(h.magnetic_deg, h.deviation_deg, h.variation_deg)
        elif a == 'MTW':
            self.water_temperature_c = nmea.parse_mtw(line, self.require_checksum).celsius
            return None
        else:
            raise ParseError('not a heading sentence: %r' % a)
        return Measurement('compass', np.array([psi]), sigma=(self.sigma,))


#: default of ``depth.surface_band_m``: how far above the surface (m) a depth reading may be and
#: still be a sensor at the surface (zero offset, waves, atmospheric pressure of the day)
SURFACE_BAND_M = 0.2


def check_surface_band(sensor_depth_m: float, band_m: float = SURFACE_BAND_M) -> float:
    """A sensor's depth reading (m below the surface, after the surface calibration) -> the same
    value if it is not more than ``band_m`` above the surface; else :class:`Rejected`.

    A reading in [-band, 0) is kept as it is, not clamped to 0: the EKF's depth model is the
    reading = depth + zero-mean noise, and clamping would cut the noise at the surface (a mean
    bias of +sigma/sqrt(2 pi) = +8 mm for the default 0.02 m sigma at depth 0, and a variance
    of a third of sigma^2) and hide a constant sensor offset at the surface only (the estimate
    would jump by the offset on the first dive metres). The published FluidPressure is absolute
    (Pa): a pressure a little below the contract atmosphere is a valid message."""
    d = float(sensor_depth_m)
    if not math.isfinite(d):
        raise ParseError('depth %r is not finite' % d)
    if d < -float(band_m):
        raise Rejected(
            'depth %.3f m is more than depth.surface_band_m = %g m above the surface (a sensor '
            'at the surface reads a few cm either side of 0; check surface_pressure_pa)'
            % (d, band_m)
        )
    return d


class DepthDecoder:
    """``$--DPT`` / ``$--XDR`` / ``$PBAR30`` -> the absolute pressure to publish. Every format
    goes through :func:`check_surface_band` on the sensor's depth reading (DPT: depth plus a
    positive offset; XDR, Bar30: (reading - surface pressure) / (rho g)), before the sensor's
    lever arm to the CO; the CO depth must then be in [-5, ``max_depth_m``] m."""

    def __init__(
        self,
        fmt: str = 'dpt',
        correction: Optional[DepthCorrection] = None,
        sigma_m: float = 0.02,
        xdr_name: str = '',
        bar30_prom: Sequence[int] = (),
        require_checksum: bool = True,
        max_depth_m: float = 1000.0,
        surface_band_m: float = SURFACE_BAND_M,
    ):
        if not (math.isfinite(float(surface_band_m)) and surface_band_m >= 0.0):
            raise ValueError('surface band must be finite and >= 0, got %r' % (surface_band_m,))
        self.surface_band_m = float(surface_band_m)
        if fmt not in DEPTH_FORMATS:
            raise ValueError('depth format must be one of %s, got %r' % (list(DEPTH_FORMATS), fmt))
        self.fmt = fmt
        self.correction = correction or DepthCorrection()
        self.sigma_m = float(sigma_m)
        self.xdr_name = xdr_name or None
        self.prom = list(bar30_prom)
        self.require_checksum = bool(require_checksum)
        self.max_depth_m = float(max_depth_m)
        self.temperature_c = None
        if fmt == 'bar30':  # check the PROM once (length, range, CRC-4)
            bar30.compensate(4958179, 6815414, self.prom)

    def claims(self, line) -> bool:
        return address_of(line) == {'dpt': 'DPT', 'xdr': 'XDR', 'bar30': 'PBAR30'}[self.fmt]

    def decode(self, line) -> Measurement:
        c = self.correction
        if self.fmt == 'dpt':
            d = nmea.parse_dpt(line, self.require_checksum)
            sensor_depth = d.depth_m + (d.offset_m if (d.offset_m or 0.0) > 0.0 else 0.0)
            check_surface_band(sensor_depth, self.surface_band_m)
            p = c.from_depth(sensor_depth)
        else:
            if self.fmt == 'xdr':
                p_sensor = nmea.xdr_pressure_pa(line, self.xdr_name, self.require_checksum)
            else:
                d1, d2 = bar30.parse_sentence(line, self.require_checksum)
                r = bar30.compensate(d1, d2, self.prom)
                self.temperature_c = r.temperature_c
                p_sensor = r.pressure_pa
            check_surface_band((p_sensor - c.p_surface) / (c.rho * c.g), self.surface_band_m)
            p = c.from_pressure(p_sensor)
        depth = (p - c.p_atm) / (c.rho * c.g)
        if not -5.0 <= depth <= self.max_depth_m:
            raise Rejected('depth %.2f m outside [-5, %.0f] m' % (depth, self.max_depth_m))
        return Measurement('depth', np.array([p]), sigma=(self.sigma_m,))
