"""The EKF's statistics (pure): the outcome of one measurement, the per-sensor counters, and
the health of a covariance."""

import math
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from rov_ekf.layout import IX_D, IX_E, IX_N, IX_PSI, IX_U, IX_W, SENSORS


@dataclass
class UpdateResult:
    """Outcome of one measurement: truthy when fused. ``reason`` is human-readable."""

    ok: bool
    reason: str
    sensor: str = ''
    t: float = float('nan')
    nis: Optional[float] = None

    def __bool__(self):
        return self.ok

    def __iter__(self):  # allows `ok, reason = ekf.update_x(...)`
        return iter((self.ok, self.reason))


@dataclass
class SensorStats:
    accepted: int = 0  # fused (including the measurements used for initialization)
    rejected: int = 0  # every rejection: gate + invalid + too old
    gated: int = 0  # rejected by the chi-square gate
    invalid: int = 0  # NaN / inf / bad covariance
    too_old: int = 0  # older than the buffer / before initialization
    duplicate: int = 0  # same sensor, same stamp: ignored (not counted as rejected)
    lockout_recoveries: int = 0  # fused by the lock-out recovery (rov_ekf.lockout)
    pair_recoveries: int = 0  # ... of them by the DVL pair rule (DVL_PAIR_ACCEL_MPS2)
    conflicting: int = 0  # same stamp as a buffered one but a different value (both kept)
    stuck: int = 0  # rejected as a stuck sensor (STUCK_SAMPLES identical readings in a row)
    waiting: int = 0  # arrived before initialization
    last_t: Optional[float] = None  # stamp of the newest measurement seen
    last_reason: str = ''


#: the counters :func:`counters` reports
COUNTERS = (
    'accepted',
    'rejected',
    'gated',
    'invalid',
    'too_old',
    'duplicate',
    'waiting',
    'lockout_recoveries',
    'pair_recoveries',
)


def new_stats() -> Dict[str, SensorStats]:
    return {s: SensorStats() for s in SENSORS}


def reject(st: SensorStats, sensor, t, reason, kind) -> UpdateResult:
    """Count a measurement not fused (kind: a counter; duplicate and waiting are no rejection)."""
    if kind == 'duplicate':
        st.duplicate += 1
    elif kind == 'waiting':
        st.waiting += 1
    else:
        st.rejected += 1
        setattr(st, kind, getattr(st, kind) + 1)
    st.last_reason = reason
    return UpdateResult(False, reason, sensor, t)


def count(st: SensorStats, status: str, sign: int):
    """Count (sign +1) or uncount (-1, a replay re-decides it) a gate decision."""
    if status == 'accepted':
        st.accepted += sign
    elif status == 'gated':
        st.gated += sign
        st.rejected += sign


def counters(stats: Dict[str, SensorStats]) -> Dict[str, Dict[str, int]]:
    return {s: {k: getattr(v, k) for k in COUNTERS} for s, v in stats.items()}


def covariance_health(P) -> Dict[str, float]:
    """trace, max sigma (position / heading / velocity), min eigenvalue, asymmetry and
    a verdict ``ok`` (finite, symmetric, positive definite)."""
    finite = bool(np.all(np.isfinite(P)))
    out = {
        'finite': finite,
        'trace': float('nan'),
        'min_eig': float('nan'),
        'asym': float('nan'),
        'sigma_h_m': float('nan'),
        'sigma_d_m': float('nan'),
        'sigma_psi_deg': float('nan'),
        'sigma_vel_mps': float('nan'),
        'cond': float('nan'),
        'ok': False,
    }
    if not finite:
        return out
    d = np.diag(P)
    ev = np.linalg.eigvalsh(0.5 * (P + P.T))
    out.update(
        trace=float(np.trace(P)),
        min_eig=float(ev[0]),
        asym=float(np.max(np.abs(P - P.T))),
        sigma_h_m=float(math.sqrt(max(d[IX_N], 0.0) + max(d[IX_E], 0.0))),
        sigma_d_m=float(math.sqrt(max(d[IX_D], 0.0))),
        sigma_psi_deg=float(math.degrees(math.sqrt(max(d[IX_PSI], 0.0)))),
        sigma_vel_mps=float(math.sqrt(max(np.max(d[IX_U : IX_W + 1]), 0.0))),
        cond=float(ev[-1] / ev[0]) if ev[0] > 0 else float('inf'),
    )
    out['ok'] = bool(
        ev[0] > 0.0 and out['asym'] <= 1e-9 * max(1.0, out['trace']) and np.all(d > 0.0)
    )
    return out
