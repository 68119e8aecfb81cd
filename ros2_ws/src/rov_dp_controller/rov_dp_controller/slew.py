"""Rate slew limiter of Ohrem et al. (2022), Appendix A (erratum 2: second case is <= -1.5).

    y_k = y_{k-1} + clip(u_k - y_{k-1}, -rate (t_k - t_{k-1}), +rate (t_k - t_{k-1}))

The step is computed from the time stamps of the commands, so the limit does not depend on the
loop rate (docs/theory.md, section 9). A sample with t_k <= t_{k-1} (duplicate or out of order)
holds the previous output. The first sample after construction / reset() only records its time
and outputs the held value (zero).

Pure module: numpy (and numba, rov_msgs_py.jit, when installed).
"""

from typing import Optional

import numpy as np

from rov_msgs_py.jit import njit


@njit
def _slew(y, u, step):
    """y + np.clip(u - y, -step, step), element by element (NaN included)."""
    out = np.empty(y.shape[0])
    lo = -step
    for i in range(y.shape[0]):
        d = u[i] - y[i]
        if d < lo:
            d = lo
        elif d > step:
            d = step
        out[i] = y[i] + d
    return out


class RateLimiter:
    def __init__(self, rate: float = 1.5, n: int = 6):
        if not rate > 0.0:
            raise ValueError('slew rate must be positive')
        self.rate = float(rate)
        self.n = int(n)
        self.y = np.zeros(self.n)
        self.t_prev: Optional[float] = None

    def reset(self, t: Optional[float] = None):
        """Output to zero; t (optional) is taken as the time of the zero output."""
        self.y = np.zeros(self.n)
        self.t_prev = t

    def update(self, t: float, u) -> np.ndarray:
        u = np.asarray(u, dtype=float).reshape(self.n)
        if self.t_prev is None:
            self.t_prev = float(t)
            return self.y.copy()
        dt = float(t) - self.t_prev
        if dt <= 0.0:
            return self.y.copy()  # duplicate / out-of-order: hold
        step = self.rate * dt
        self.y = _slew(self.y, u, step)  # Appendix A slew limiter
        self.t_prev = float(t)
        return self.y.copy()
