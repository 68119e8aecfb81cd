"""The simulator's JIT: rov_msgs_py.jit (numba's njit when installed, else plain Python)."""

from rov_msgs_py.jit import HAVE_NUMBA, njit

__all__ = ['HAVE_NUMBA', 'njit']
