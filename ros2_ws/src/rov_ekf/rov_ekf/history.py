"""The measurement history (pure): every measurement and the filter state after it, in stamp
order over ``buffer_s``, and the state at the buffer's base.

A measurement newer than the filter time is fused after a prediction to its stamp; an older one
(late / out of order) is inserted here, the filter goes back to the state before its stamp
(:meth:`History.restore`) and re-filters every buffered measurement after it in stamp order, so
the result is the same as if all had arrived in order. Ties in the stamp are ordered by a fixed
sensor rank, so the result does not depend on the arrival order.
"""

import bisect
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from rov_ekf.layout import DVL, RANK, SENSORS, STAMP_TOL
from rov_ekf.lockout import UsblLock


@dataclass
class Entry:
    sensor: str
    t: float
    z: np.ndarray
    R: np.ndarray
    status: str = ''  # 'accepted' | 'gated'
    nis: Optional[float] = None
    x: Optional[np.ndarray] = None  # posterior after this measurement
    P: Optional[np.ndarray] = None
    rows: Tuple[int, ...] = ()  # fused components (indices into the sensor's fields)
    recovered: bool = False  # fused by the gate lock-out recovery
    pair: bool = False  # ... by the DVL pair rule
    lock: Optional[UsblLock] = None  # the USBL lock-out state after this entry

    @property
    def key(self):
        return (self.t, RANK[self.sensor])


@dataclass
class Restore:
    """The filter state just before buffered entry i (:meth:`History.restore`)."""

    t: float
    x: np.ndarray
    P: np.ndarray
    lock: UsblLock
    runs: Dict[str, int]  # consecutive gated measurements per sensor
    last_dvl_t: Optional[float]  # stamp of the last fused DVL sample


class History:
    """``entries`` in key order; ``base``: (key, x, P) before the oldest of them, with the
    USBL lock-out, the gated runs and the last fused DVL stamp there; ``init_keys``: the keys
    of the measurements the filter was initialized from (duplicates of them are ignored)."""

    def __init__(self):
        self.entries: List[Entry] = []
        self.base = None
        self.base_last_dvl_t: Optional[float] = None
        self.base_lock = UsblLock()
        self.base_runs: Dict[str, int] = {s: 0 for s in SENSORS}
        self.init_keys = set()

    def start(self, t0: float, x, P, init_keys):
        """Empty, based at the initial state (t0, x, P)."""
        self.base = ((t0, -1), x.copy(), P.copy())
        self.entries = []
        self.base_runs = {s: 0 for s in SENSORS}
        self.base_lock = UsblLock()
        self.init_keys = set(init_keys)

    @property
    def base_t(self) -> float:
        return self.base[0][0]

    def is_late(self, e: Entry) -> bool:
        """Older than the newest entry (re-filtered from its stamp)."""
        return bool(self.entries) and e.key < self.entries[-1].key

    def repeat(self, e: Entry) -> str:
        """'duplicate': same sensor, same stamp and same value already buffered (scans back only
        as far as needed); 'conflicting': the same stamp with a different value, no repeat but a
        second source (a spoofer stamping on the sensor's clock), kept and gated on its own so
        that a fix cannot be suppressed by sending another first; '' otherwise."""
        same_stamp = False
        for b in reversed(self.entries):
            if b.t < e.t - STAMP_TOL:  # stamp order: nothing older can match
                break
            if b.sensor == e.sensor and abs(b.t - e.t) <= STAMP_TOL:
                if b.z.shape == e.z.shape and np.array_equal(b.z, e.z):
                    return 'duplicate'
                same_stamp = True
        return 'conflicting' if same_stamp else ''

    def insert(self, e: Entry) -> int:
        """Insert a late entry in key order: -> its index."""
        i = bisect.bisect_right([b.key for b in self.entries], e.key)
        self.entries.insert(i, e)
        return i

    def first_after(self, t: float) -> int:
        """Index of the first entry stamped after t."""
        return bisect.bisect_right([b.t for b in self.entries], t)

    def restore(self, i: int) -> Restore:
        """The filter state before entry i: the posterior of entry i - 1 (or the base), its USBL
        lock-out, the gated runs up to it and the last fused DVL stamp."""
        if i == 0:
            key, x, P = self.base
            t0, lock = key[0], self.base_lock
        else:
            prev = self.entries[i - 1]
            t0, x, P, lock = prev.t, prev.x, prev.P, prev.lock
        before = self.entries[:i]
        runs = {}
        for s_ in SENSORS:
            run = 0
            for b in reversed(before):
                if b.sensor != s_:
                    continue
                if b.status != 'gated':
                    break
                run += 1
            else:  # gated back to the buffer base: go on there
                run += self.base_runs[s_]
            runs[s_] = run
        last_dvl_t = self.base_last_dvl_t
        for b in reversed(before):
            if b.sensor == DVL and b.status == 'accepted':
                last_dvl_t = b.t
                break
        return Restore(t0, x, P, lock, runs, last_dvl_t)

    def prune(self, horizon: float):
        """Move the base up to the newest entry older than horizon (keeping one entry)."""
        while len(self.entries) > 1 and self.entries[0].t < horizon:
            e = self.entries.pop(0)
            self.base = (e.key, e.x, e.P)
            self.base_lock = e.lock
            if e.sensor == DVL and e.status == 'accepted':
                self.base_last_dvl_t = e.t
            if e.status == 'gated':
                self.base_runs[e.sensor] += 1
            elif e.status == 'accepted':
                self.base_runs[e.sensor] = 0
        keys = self.init_keys
        if keys and any(k[0] < horizon for k in keys):
            self.init_keys = {k for k in keys if k[0] >= horizon}
