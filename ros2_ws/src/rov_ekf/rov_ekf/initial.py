"""The EKF's initialization (pure): the newest USBL fix, compass heading and depth before the
filter starts, and the initial state from them."""

from typing import Dict, Optional, Tuple

import numpy as np

from rov_ekf.layout import (
    COMPASS,
    DEPTH,
    DVL,
    IX_D,
    IX_PSI,
    IX_R,
    IX_U,
    IX_V,
    IX_W,
    N_STATES,
    STAMP_TOL,
    USBL,
)


class Initializer:
    """The filter starts from the first USBL fix and compass heading (and a depth reading more
    precise than the USBL's D); velocities and extra states start at zero."""

    def __init__(self):
        self.meas: Dict[str, Tuple[float, np.ndarray, np.ndarray]] = {}

    def offer(self, sensor, t, z, R) -> Optional[Tuple[str, str]]:
        """A validated measurement before initialization: -> (kind, reason) while it cannot
        start (kind 'waiting' or 'duplicate'), None when it can (:meth:`initial_state`)."""
        if sensor == DVL:
            return 'waiting', 'not initialized: waiting for USBL and compass'
        old = self.meas.get(sensor)
        if old is not None and abs(old[0] - t) <= STAMP_TOL:
            return 'duplicate', f'duplicate {sensor} at {t:.3f}: ignored'
        if old is None or t >= old[0]:
            self.meas[sensor] = (t, z, R)
        if USBL not in self.meas or COMPASS not in self.meas:
            missing = [s for s in (USBL, COMPASS) if s not in self.meas]
            return 'waiting', 'not initialized: waiting for ' + ' and '.join(missing)
        return None

    def initial_state(self, n, init_vel_sigma, init_yaw_rate_sigma, init_extra_sigma):
        """-> (t0, x, P, used: [(sensor, stamp)]); the pending measurements are consumed."""
        tu, pu, Ru = self.meas[USBL]
        th, ph, Rh = self.meas[COMPASS]
        t0 = max(tu, th)
        x = np.zeros(n)
        P = np.zeros((n, n))
        x[0:3] = pu
        P[0:3, 0:3] = Ru
        used = [(USBL, tu), (COMPASS, th)]
        if DEPTH in self.meas:
            td, pd, Rd = self.meas[DEPTH]
            if Rd[0, 0] < Ru[2, 2]:
                x[IX_D] = pd[0]
                P[IX_D, :] = 0.0
                P[:, IX_D] = 0.0
                P[IX_D, IX_D] = Rd[0, 0]
                used.append((DEPTH, td))
                t0 = max(t0, td)
        x[IX_PSI] = ph[0]
        P[IX_PSI, IX_PSI] = Rh[0, 0]
        for i in (IX_U, IX_V, IX_W):
            P[i, i] = init_vel_sigma**2
        P[IX_R, IX_R] = init_yaw_rate_sigma**2
        for i in range(N_STATES, n):
            P[i, i] = init_extra_sigma**2
        self.meas = {}
        return t0, x, P, used
