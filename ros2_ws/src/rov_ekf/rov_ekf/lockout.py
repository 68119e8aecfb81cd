"""Gate lock-out (pure): when a gated sensor is fused anyway, and the USBL's spoof-resistant
lock-out state machine with its position alarm.

DVL, depth and compass: after :data:`GATE_LOCKOUT_COUNT` consecutive gated measurements of one
sensor the filter, not the sensor, is taken to be wrong (e.g. a sudden velocity change): the
next one is fused with the measured states' covariance widened by the innovation
(:func:`widening`), so the estimate cannot stay locked out while the sensor disagrees with it.
The DVL pair rule (:data:`DVL_PAIR_ACCEL_MPS2`) fuses such a DVL sample earlier.

USBL lock-out. A USBL fix k whose NIS fails the gate is not fused; with y_k = z_k - H x_k^-
its innovation against the dead-reckoned prior (DVL + compass + depth since the last fused
fix), the gated fixes since the last fused one form the lock-out. The filter never follows
them unless they are a persistent, consistent jump: fix k is fused by the recovery (the
measured states' covariance widened by y_k y_k, as for the other sensors) only when

* the lock-out has lasted ``window_s`` (t_k - t_lock >= W; default 20 s, longer than a
  multipath burst) and the gated fixes of the last W seconds, at least ``min_fixes``, span
  at least W (1 - 1 / min_fixes), and
* every one of them, i, agrees with fix k: d2_ik = r^T C^-1 r <= ``gate`` with
  r = y_k - y_i = (z_k - z_i) - (H x_k^- - H x_i^-) (the fix-to-fix displacement minus the
  dead-reckoned displacement: a stable offset) and C = R_k + R_i + [H P_k^- H^T -
  H P_i^- H^T]+ (the dead reckoning's covariance growth between them).

A fused fix (inside the gate) ends the lock-out, so a spoofer interleaved with the genuine
fixes never gets a window, and a ghost that stops before W never gets fused; a USBL outage
needs no recovery, because the Mahalanobis gate widens with the dead-reckoned covariance.
The alarm (:func:`position_alarm`) is raised at ``alarm_count`` consecutive gated fixes and
held ``alarm_hold_s`` after the last of them. The state (:class:`UsblLock`) is kept per
buffered entry, so a late fix re-decides the recovery exactly.
"""

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np

from rov_ekf.layout import (
    COMPASS,
    DEPTH,
    DVL,
    IX_D,
    IX_N,
    N_STATES,
    SENSORS,
    STAMP_TOL,
    USBL,
)

#: gate lock-out recovery of the DVL, depth and compass: after this many consecutive gated
#: measurements of one sensor the next one is fused by the recovery (a DVL recovery widens the
#: position too: it integrated the wrong velocity while the DVL was out). The USBL (the only
#: absolute position fix) has its own rule instead (module docstring).
GATE_LOCKOUT_COUNT = {DEPTH: 10, COMPASS: 10, DVL: 10}
#: DVL pair rule, before the count rule: a gated DVL sample whose predecessor was gated too and
#: agrees with it (d2 of their difference <= the DVL gate, with both R and a velocity change of
#: DVL_PAIR_ACCEL_MPS2 x the time between them allowed) is fused by the recovery at once: two
#: mutually consistent velocity measurements that both disagree with the prediction say that the
#: filter, not the DVL, is wrong (DP off, a current change: the kinematic model's white
#: acceleration cannot follow a thrust or current step). An outlier does not agree with the next
#: sample, so it stays gated. Measured (scripts/dvl_gate.py): DP off and a 0.2 m/s current step
#: locked the DVL out for 2 s (10 samples) each before; docs/results/dvl_gate.md.
DVL_PAIR_ACCEL_MPS2 = 0.25
#: USBL lock-out recovery and alarm defaults (the node's usbl.recovery_* and usbl.alarm_*
#: parameters): the lock-out must have lasted window_s and the last window_s of gated fixes (at
#: least min_fixes) must all be consistent with the newest one and with the dead-reckoned motion
#: (pairwise d2 <= gate, chi-square 99.9 % of 3 dof); the alarm is raised at alarm_count
#: consecutive gated fixes and held alarm_hold_s after the last of them
DEFAULT_USBL_RECOVERY = dict(
    window_s=20.0, min_fixes=5, gate=16.266, alarm_count=3, alarm_hold_s=10.0
)


@dataclass(frozen=True)
class UsblLock:
    """USBL lock-out state (immutable: every buffered entry keeps the one after it, so a replay
    restores it exactly). ``cands``: the gated fixes of the current lock-out within the recovery
    window, each (t, innovation y, R, H P H^T of the prior)."""

    run: int = 0  # consecutive gated fixes
    t_lock: Optional[float] = None  # stamp of the first of them
    cands: tuple = ()
    t_alarm: Optional[float] = None  # stamp of the newest gated fix with run >= alarm_count
    alarm_text: str = ''  # what the alarm says (set with t_alarm)
    offset_m: float = 0.0  # |innovation| of the newest gated fix (horizontal when fused)
    why: str = ''  # the recovery's last verdict


def usbl_recovery_config(current: Dict[str, float], **changes) -> Dict[str, float]:
    """``current`` with the non-None ``changes`` (window_s >= 0, min_fixes >= 2, gate > 0,
    alarm_count >= 1, alarm_hold_s >= 0, all finite): a new dict, or ValueError."""
    new = dict(current)
    for k in ('window_s', 'min_fixes', 'gate', 'alarm_count', 'alarm_hold_s'):
        v = changes.get(k)
        if v is not None:
            new[k] = float(v)
    ok = (
        all(math.isfinite(v) for v in new.values())
        and new['window_s'] >= 0.0
        and new['min_fixes'] >= 2
        and new['gate'] > 0.0
        and new['alarm_count'] >= 1
        and new['alarm_hold_s'] >= 0.0
    )
    if not ok:
        raise ValueError(
            f'usbl recovery: window_s >= 0, min_fixes >= 2, gate > 0, alarm_count >= 1, '
            f'alarm_hold_s >= 0, all finite; got {new}'
        )
    new['min_fixes'] = int(new['min_fixes'])
    new['alarm_count'] = int(new['alarm_count'])
    return new


class Lockout:
    """The lock-out state at the filter time: consecutive gated measurements per sensor
    (``runs``) and the USBL lock-out (``usbl``); the rules' settings (``recovery``,
    ``dvl_pair``)."""

    def __init__(self):
        self.recovery = dict(DEFAULT_USBL_RECOVERY)
        self.dvl_pair = True  # the DVL pair rule (DVL_PAIR_ACCEL_MPS2)
        self.runs: Dict[str, int] = {s: 0 for s in SENSORS}
        self.usbl = UsblLock()

    def decide(self, e, y, hph, gated: bool, entries, dvl_gate: float) -> Tuple[bool, bool]:
        """Entry e (innovation y, prior H P H^T) gated or not: -> (fuse it by the recovery,
        by the DVL pair rule). Advances the USBL lock-out state."""
        if e.sensor == USBL:
            self.usbl, recover = usbl_step(self.usbl, self.recovery, e, y, hph, gated)
            return recover, False
        counted = self.runs[e.sensor] >= GATE_LOCKOUT_COUNT.get(e.sensor, 10**9)
        pair = (
            gated
            and not counted
            and e.sensor == DVL
            and self.dvl_pair
            and self.runs[DVL] >= 1
            and dvl_pair_agrees(entries, e, dvl_gate)
        )
        return gated and (counted or pair), pair

    def gated(self, sensor: str):
        self.runs[sensor] += 1

    def fused(self, sensor: str):
        self.runs[sensor] = 0

    def alarm(self, t: Optional[float], initialized: bool) -> Dict[str, object]:
        return position_alarm(self.usbl, self.recovery, t, initialized)


def widening(H, y, e, last_dvl_t: Optional[float], psi: float) -> np.ndarray:
    """The diagonal added to P before a recovery fuses entry e: the measured vehicle states by
    the squared innovation (not the extra states: a DVL locked out by a sudden velocity change
    must not make its slow bias states absorb that change, their random walk would then take
    minutes to unlearn it); after a DVL lock-out also the position, which integrated the wrong
    velocity for the T s since the last fused DVL sample (else the USBL, rightly disagreeing,
    would be locked out in turn)."""
    Hy = H.T @ (y * y)
    Hy[N_STATES:] = 0.0
    if e.sensor == DVL and last_dvl_t is not None:
        T = max(0.0, e.t - last_dvl_t)
        yv = np.zeros(3)
        yv[list(e.rows)] = y
        c, s_ = math.cos(psi), math.sin(psi)
        dp = T * np.array([c * yv[0] - s_ * yv[1], s_ * yv[0] + c * yv[1], yv[2]])
        Hy[IX_N : IX_D + 1] += dp * dp
    return Hy


def dvl_pair_agrees(entries, e, gate: float) -> bool:
    """The DVL pair rule (DVL_PAIR_ACCEL_MPS2): e and the DVL sample before it in ``entries``
    (gated) agree with each other."""
    ents = entries  # e is in them when replayed, not yet when fused in order
    end = next((i for i in range(len(ents) - 1, -1, -1) if ents[i] is e), len(ents))
    prev = next((b for b in reversed(ents[:end]) if b.sensor == DVL), None)
    if prev is None or prev.status != 'gated' or prev.rows != e.rows:
        return False
    dt = max(0.0, e.t - prev.t)
    C = e.R + prev.R + np.eye(len(e.rows)) * (DVL_PAIR_ACCEL_MPS2 * dt) ** 2
    r = e.z - prev.z
    try:
        d2 = float(r @ np.linalg.solve(C, r))
    except np.linalg.LinAlgError:
        return False
    return d2 <= gate


def usbl_step(L: UsblLock, cfg, e, y, hph, gated: bool) -> Tuple[UsblLock, bool]:
    """The USBL lock-out state after fix e (innovation y, prior H P H^T) -> (state, True when
    this gated fix ends the lock-out: the recovery fuses it). See the module docstring."""
    if not gated:
        if L.run or L.cands:
            L = UsblLock(t_alarm=L.t_alarm, alarm_text=L.alarm_text, why='fused')
        return L, False
    ne = [i for i, r in enumerate(e.rows) if r < 2]
    off = float(np.linalg.norm(y[ne] if len(ne) == 2 else y))
    run = L.run + 1
    t_lock = e.t if L.run == 0 else L.t_lock
    W = cfg['window_s']
    t0 = e.t - W - STAMP_TOL
    cands = tuple(c for c in L.cands if c[0] >= t0 and c[1].shape == y.shape) + (
        (e.t, y.copy(), e.R.copy(), np.array(hph, dtype=float)),
    )
    dur = e.t - t_lock
    n_min = cfg['min_fixes']
    span = e.t - cands[0][0]  # the window must be covered, not 5 fixes after a silence
    recover = False
    if dur < W - STAMP_TOL or len(cands) < n_min or span < W * (1.0 - 1.0 / n_min) - STAMP_TOL:
        why = (
            f'waiting: locked out {dur:.1f} of {W:.0f} s, {len(cands)} of {n_min} fixes '
            f'in the window'
        )
    else:
        d2 = pairwise_d2(cands)
        d2max = float(np.max(d2))
        recover = d2max <= cfg['gate']
        why = (
            f'recovered: {len(cands)} fixes over {W:.0f} s consistent with the dead-reckoned '
            f'motion (d2 <= {d2max:.1f})'
            if recover
            else f'inconsistent: fix-to-fix motion contradicts the dead reckoning '
            f'(d2 {d2max:.1f} > {cfg["gate"]:.1f})'
        )
    t_alarm, text = L.t_alarm, L.alarm_text
    if run >= cfg['alarm_count']:
        t_alarm = e.t
        text = (
            f'USBL rejected: {run} fixes in a row over {dur:.1f} s, {off:.1f} m from the '
            f'dead-reckoned estimate ({why})'
        )
    if recover:
        return UsblLock(t_alarm=t_alarm, alarm_text=text, why=why), True
    return UsblLock(run, t_lock, cands, t_alarm, text, off, why), False


def pairwise_d2(cands) -> np.ndarray:
    """d2 of every candidate fix i against the newest k: r = y_k - y_i, the fix-to-fix
    displacement minus the dead-reckoned one, with covariance R_k + R_i + [H P_k H^T - H P_i H^T]+
    (the dead reckoning's growth between them, negative eigenvalues clipped)."""
    Y = np.array([c[1] for c in cands])
    Rs = np.array([c[2] for c in cands])
    Hs = np.array([c[3] for c in cands])
    r = Y[-1] - Y[:-1]
    w, V = np.linalg.eigh(0.5 * (Hs[-1] - Hs[:-1] + np.swapaxes(Hs[-1] - Hs[:-1], 1, 2)))
    grow = np.einsum('nij,nj,nkj->nik', V, np.maximum(w, 0.0), V)
    C = Rs[-1] + Rs[:-1] + grow
    return np.einsum('ni,ni->n', r, np.linalg.solve(C, r[..., None])[..., 0])


def position_alarm(L: UsblLock, cfg, t: Optional[float], initialized: bool) -> Dict[str, object]:
    """The USBL alarm at filter time t: ``active`` while alarm_count or more fixes in a row are
    rejected and for alarm_hold_s after the last of them (so a spoofer interleaved with the
    genuine fixes keeps it raised); ``locked_out`` / ``fixes`` / ``duration_s`` / ``offset_m``
    / ``verdict``: the current lock-out; ``reason``: the alarm's text."""
    t = t if t is not None else 0.0
    held = L.t_alarm is not None and t - L.t_alarm <= cfg['alarm_hold_s'] + STAMP_TOL
    active = bool(initialized and (L.run >= cfg['alarm_count'] or held))
    return dict(
        active=active,
        reason=L.alarm_text if active else '',
        locked_out=L.run > 0,
        fixes=L.run,
        duration_s=(t - L.t_lock) if L.t_lock is not None else 0.0,
        offset_m=L.offset_m if L.run else 0.0,
        verdict=L.why,
    )
