"""Optional JIT for the pure cores: numba's ``njit`` when numba is installed, otherwise plain
Python (same results, slower). The kernels are written in scalar style so that both paths run
the same code. ``ROV_NO_JIT=1`` (or the older ``ROV_SIM_NO_JIT``) turns it off."""

import os

import numpy as np

try:  # pragma: no cover - depends on the environment
    if os.environ.get('ROV_NO_JIT') or os.environ.get('ROV_SIM_NO_JIT'):
        raise ImportError('disabled by ROV_NO_JIT')
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _njit = None
    HAVE_NUMBA = False


def njit(fn):
    """Compile fn with numba (cached on disk) when available."""
    if _njit is None:
        return fn
    return _njit(cache=True, fastmath=False, nogil=True)(fn)


@njit
def wrap_angle(a):
    """rov_msgs_py.kinematics.wrap_angle for the kernels: (-pi, pi], in-range values exactly
    (np.fmod is C's fmod, as math.fmod, which numba lacks)."""
    if -3.141592653589793 < a <= 3.141592653589793:
        return a
    w = np.fmod(a + 3.141592653589793, 2.0 * 3.141592653589793)
    if w <= 0.0:
        w += 2.0 * 3.141592653589793
    return w - 3.141592653589793
