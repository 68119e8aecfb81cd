"""What the EKF accepts as input (pure): per-sensor settings, measurement and wrench validation,
stuck-sensor detection.

Measurements that are non-finite, have a bad covariance or are physically absurd
(:data:`LIMITS`) are rejected with a reason before they touch the filter.
"""

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np
from scipy.stats import chi2

from rov_ekf.layout import COMPASS, DEPTH, DIM, DVL, USBL
from rov_msgs_py.kinematics import wrap_angle as wrap

#: plausibility limits: |value| above these is "absurd" (rejected with a reason)
LIMITS = {USBL: 1.0e4, DVL: 10.0, DEPTH: 1.2e4, COMPASS: 1.0e3}
#: a variance above this is absurd too (a sensor that says "I know nothing")
MAX_VARIANCE = 1.0e6
#: |wrench component| above this is absurd (N, N m)
MAX_WRENCH = 1.0e5

#: a noisy sensor that repeats its reading exactly this many times in a row is stuck (a frozen
#: pressure sensor, a driver that re-sends its last value): its readings are rejected until the
#: value changes, and ``stuck()`` names it (the node's diagnostics WARN). Only the sensors listed
#: (a DVL or compass at rest may legitimately repeat a quantised value less often than a
#: pressure sensor with 0.2 mm resolution and 2 cm noise would; 50 = 5 s of the 10 Hz depth).
STUCK_SAMPLES = {DEPTH: 50}


@dataclass
class SensorConfig:
    """Per-sensor fusion settings (robot_localization style)."""

    enabled: bool = True
    fuse: Tuple[bool, ...] = ()  # per component; () = all
    sigma: Optional[Tuple[float, ...]] = None  # override per component; None = message cov

    def mask(self, sensor) -> np.ndarray:
        m = DIM[sensor]
        f = tuple(self.fuse) if self.fuse else (True,) * m
        return np.array([bool(v) for v in f], dtype=bool)


def default_gate(dim: int, prob: float = 0.999) -> float:
    """Chi-square gate threshold on the NIS for a measurement of dimension `dim`."""
    return float(chi2.ppf(prob, dim))


_isfinite = math.isfinite
_F64 = np.dtype(float)
_FLOATS = (float, np.float64)


def validate_scalar(sensor: str, t, z, var, cfg: SensorConfig):
    """:func:`validate` of a one-component sensor (depth, compass) given as floats: the same
    (t, z, R) for a measurement it accepts, without the array round trip; None for anything
    else (then :func:`validate` gives the reason)."""
    if cfg.sigma is not None or type(z) not in _FLOATS or type(var) not in _FLOATS:
        return None
    t, z, var = float(t), float(z), float(var)
    if not (_isfinite(t) and _isfinite(z) and _isfinite(var)):
        return None
    r = 0.5 * (var + var)  # the symmetrization of a 1 x 1
    if r <= 0.0 or r > MAX_VARIANCE or abs(z) > LIMITS[sensor]:
        return None
    if sensor == COMPASS:
        z = wrap(z)
    return t, np.array((z,)), np.array(((r,),))


def validate_vector(sensor: str, t, z, R, cfg: SensorConfig):
    """:func:`validate` of a three-component sensor (USBL, DVL) given as a float (3,) array and
    a float (3, 3) array: the same (t, z, R) for a measurement it accepts, in scalar
    arithmetic (the same operations element by element); None for anything else (then
    :func:`validate` gives the reason)."""
    if (
        cfg.sigma is not None
        or type(z) is not np.ndarray
        or type(R) is not np.ndarray
        or z.shape != (3,)
        or R.shape != (3, 3)
        or z.dtype != _F64
        or R.dtype != _F64
    ):
        return None
    t = float(t)
    z0, z1, z2 = zl = z.tolist()
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = R.tolist()
    isf = _isfinite
    if not (isf(t) and isf(z0) and isf(z1) and isf(z2)):
        return None
    if not all(isf(v) for v in (a00, a01, a02, a10, a11, a12, a20, a21, a22)):
        return None
    r01, r02, r12 = 0.5 * (a01 + a10), 0.5 * (a02 + a20), 0.5 * (a12 + a21)
    r10, r20, r21 = 0.5 * (a10 + a01), 0.5 * (a20 + a02), 0.5 * (a21 + a12)
    d0, d1, d2 = 0.5 * (a00 + a00), 0.5 * (a11 + a11), 0.5 * (a22 + a22)
    if r01 != 0.0 or r02 != 0.0 or r12 != 0.0:
        return None  # not diagonal: the eigenvalue test of validate
    if min(d0, d1, d2) <= 0.0 or max(d0, d1, d2) > MAX_VARIANCE:
        return None
    lim = LIMITS[sensor]
    if max(abs(z0), abs(z1), abs(z2)) > lim:
        return None
    return t, np.array(zl), np.array(((d0, r01, r02), (r10, d1, r12), (r20, r21, d2)))


def validate(sensor: str, t, z, R, cfg: SensorConfig):
    """-> (t, z, R) as floats / arrays (R the override of ``cfg`` if it has one, symmetrized;
    a heading wrapped), or a reason string."""
    try:
        t = float(t)
        z = np.array(z, dtype=float).reshape(-1)
        R = np.array(R, dtype=float)
    except (TypeError, ValueError) as e:
        return f'malformed input: {e}'
    m = DIM[sensor]
    if not math.isfinite(t):
        return f'non-finite time stamp {t}'
    if z.size != m:
        return f'measurement has {z.size} values, expected {m}'
    if R.size != m * m:
        return f'covariance has {R.size} values, expected {m * m}'
    R = R.reshape(m, m)
    if not np.all(np.isfinite(z)):
        return f'non-finite measurement {np.array2string(z, precision=3)}'
    if not np.all(np.isfinite(R)):
        return 'non-finite covariance'
    if cfg.sigma is not None:  # noise override instead of the message's
        R = np.diag(np.asarray(cfg.sigma, dtype=float) ** 2)
    R = 0.5 * (R + R.T)
    if m == 1:
        not_pd = R[0, 0] <= 0.0
    else:
        not_pd = np.min(np.linalg.eigvalsh(R)) <= 0.0
    if not_pd:
        return 'covariance is not positive definite'
    if np.max(np.diag(R)) > MAX_VARIANCE:
        return f'absurd covariance (variance {np.max(np.diag(R)):.3g} > {MAX_VARIANCE:g})'
    lim = LIMITS[sensor]
    if np.max(np.abs(z)) > lim:
        return f'absurd measurement {np.array2string(z, precision=3)} (|value| > {lim:g})'
    if sensor == COMPASS:
        z[0] = wrap(z[0])
    return t, z, R


def validate_input(t, tau4):
    """An achieved wrench -> (t, u, None), or (t, None, reason) (t NaN if malformed)."""
    try:
        t = float(t)
        u = np.array(tau4, dtype=float).reshape(-1)
    except (TypeError, ValueError) as e:
        return float('nan'), None, f'malformed input: {e}'
    if u.size != 4 or not math.isfinite(t) or not np.all(np.isfinite(u)):
        return t, None, 'non-finite or malformed wrench'
    if np.any(np.abs(u) > MAX_WRENCH):
        return t, None, 'absurd wrench (> 1e5 N)'
    return t, u, None


class StuckDetector:
    """Counts identical readings in a row per sensor (:data:`STUCK_SAMPLES`); kept across a
    filter reset (a stuck sensor stays stuck)."""

    def __init__(self, samples: Optional[Dict[str, int]] = None):
        self.samples = dict(STUCK_SAMPLES if samples is None else samples)
        self._last_z: Dict[str, np.ndarray] = {}
        self._repeats: Dict[str, int] = {}

    def check(self, sensor: str, z: np.ndarray) -> Optional[str]:
        """Record reading z; the rejection reason when the sensor is stuck, else None."""
        n_stuck = self.samples.get(sensor, 0)
        if not n_stuck:
            return None
        last = self._last_z.get(sensor)
        same = last is not None and np.array_equal(last, z)
        self._repeats[sensor] = self._repeats.get(sensor, 0) + 1 if same else 0
        self._last_z[sensor] = z.copy()
        if self._repeats[sensor] + 1 >= n_stuck:
            return (
                f'{sensor} stuck: {self._repeats[sensor] + 1} identical readings in a row '
                f'({np.array2string(z, precision=4)}); rejected until it changes'
            )
        return None

    def stuck(self) -> List[str]:
        """The sensors whose last readings were rejected as stuck."""
        return [s for s, n in self.samples.items() if n and self._repeats.get(s, 0) + 1 >= n]
