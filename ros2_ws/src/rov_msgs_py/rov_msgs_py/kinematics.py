"""Kinematics of the suite in one place (pure: ``math`` and numpy only), in the spirit of
Fossen's compact ``gnc`` library (Fossen 2021, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, 2nd ed., Ch. 2; the Python ``gnc`` module / MATLAB MSS toolbox).

Conventions, everywhere in this module:

* World frame ``map_ned``: North-East-Down; body frame ``base_link_frd``: x forward, y right
  (starboard), z down, origin at the vehicle's CO (the contract's frames).
* Angles in radians. Euler angles ``phi, theta, psi`` (roll, pitch, yaw) in the ZYX convention
  (yaw first, then pitch, then roll), so ``R = Rz(psi) Ry(theta) Rx(phi)`` maps a body vector to
  NED: ``v_ned = R v_body``.
* The 4-DOF model of Ohrem et al. (2022): ``eta = [N, E, D, psi]``, ``nu = [u, v, w, r]``,
  ``eta_dot = J(psi) nu``. The 6-DOF model: ``eta = [N, E, D, phi, theta, psi]``,
  ``nu = [u, v, w, p, q, r]``, ``eta_dot = J_Theta(eta) nu``.

Angle wrapping comes in three documented flavours (they differ in rounding and in the end point,
and each caller keeps the one whose exact floating-point results it depends on):

========================  =========  =========================================================
function                  range      use
========================  =========  =========================================================
:func:`wrap_angle`        (-pi, pi]  scalars; in-range values come back exactly (EKF, laws)
:func:`wrap_angle_array`  (-pi, pi]  scalars or arrays, one ``np.mod`` (nodes, bridge)
:func:`ssa`               [-pi, pi)  Fossen's smallest signed angle, scalars or arrays
========================  =========  =========================================================

The numba kernels of ``rov_sim`` inline the same rotation algebra in scalar form for speed (see
``rov_sim.dynamics._d4`` and ``rov_sim.plant6dof._deriv``); this module is the reference for
everything that is not jitted.
"""

import math

import numpy as np

__all__ = [
    'wrap_angle',
    'wrap_angle_array',
    'ssa',
    'rot_x',
    'rot_y',
    'rot_z',
    'rotate_ne',
    'Rzyx',
    'Tzyx',
    'J6',
    'J4',
    'J',
    'Smtrx',
    'skew',
]


# ------------------------------------------------------------------------------------------
# angles
# ------------------------------------------------------------------------------------------
def wrap_angle(a: float) -> float:
    """Wrap a scalar angle (rad) to (-pi, pi]; values already in range come back exactly.

    ``-pi`` maps to ``+pi``. Returns a Python float (``math.fmod`` based, no numpy)."""
    a = float(a)
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def wrap_angle_array(a):
    """Vectorised wrap (rad) to (-pi, pi]: ``mod(a + pi, 2 pi) - pi`` with ``-pi`` mapped to
    ``+pi``. Works on scalars (returns a float) and arrays (returns an array).

    Unlike :func:`wrap_angle`, an in-range value is not returned exactly: ``(a + pi) - pi`` is
    rounded (differences of one ulp). On finite scalars it is bit-identical to the ``math.fmod``
    form ``w = fmod(a + pi, 2 pi); w += 2 pi if w <= 0; w - pi``."""
    if type(a) in _SCALARS:  # a finite scalar: that fmod form, without the array round trip
        x = float(a) + math.pi
        if math.isfinite(x):
            w = math.fmod(x, _TWO_PI)  # np.mod: C fmod, moved to the sign of 2 pi, +0 for 0
            if w < 0.0:
                w += _TWO_PI
            elif w == 0.0:
                w = 0.0
            w -= math.pi
            return math.pi if w == -math.pi else w
    w = np.mod(np.asarray(a, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    w = np.where(w == -math.pi, math.pi, w)
    return float(w) if np.ndim(w) == 0 else w


_SCALARS = (float, int, np.float64)
_TWO_PI = 2.0 * math.pi


def ssa(a):
    """Smallest signed angle (Fossen's ``ssa``), rad, in [-pi, pi): ``(a + pi) % 2 pi - pi``.

    Vectorised: scalars give a float, arrays an array. Note the end point: ``+pi`` maps to
    ``-pi`` here, whereas :func:`wrap_angle` and :func:`wrap_angle_array` return ``+pi``."""
    w = (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi
    return float(w) if np.ndim(w) == 0 else w


# ------------------------------------------------------------------------------------------
# rotations (3x3)
# ------------------------------------------------------------------------------------------
def rot_x(a: float) -> np.ndarray:
    """Elementary rotation about x by ``a`` (rad), Fossen's ``R_{x,phi}``: maps a vector of the
    rotated frame into the frame it was rotated from (right-handed, positive = roll to starboard
    for the FRD body frame)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Elementary rotation about y by ``a`` (rad), Fossen's ``R_{y,theta}`` (positive = bow up
    for the FRD body frame)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Elementary rotation about z by ``a`` (rad), Fossen's ``R_{z,psi}``, 3x3.

    With ``a = psi`` (heading, clockwise from north seen from above in NED) it maps a body FRD
    vector to NED for roll = pitch = 0. The horizontal 2x2 block is ``rot_z(a)[:2, :2]``."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_ne(v, a: float) -> list:
    """``v`` with its first two (North, East) components turned by ``a`` (rad) about the down
    axis, ``rot_z(a)[:2, :2] @ v[:2]`` written out; the other components are unchanged (a 3-vector
    velocity or a 4-DOF [N, E, D, N_moment] force both work)."""
    c, s = math.cos(a), math.sin(a)
    return [c * v[0] - s * v[1], s * v[0] + c * v[1], *v[2:]]


def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Fossen's ``Rzyx``: the ZYX Euler-angle rotation body -> NED,
    ``R = Rz(psi) Ry(theta) Rx(phi)`` in closed form (Fossen 2021, eq. 2.18); ``v_ned = R v_b``.

    The same expression the 6-DOF plant kernel (``rov_sim.plant6dof._deriv``) inlines."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def Tzyx(phi: float, theta: float) -> np.ndarray:
    """Fossen's ``Tzyx``: body angular velocity [p, q, r] -> ZYX Euler-angle rates
    [phi_dot, theta_dot, psi_dot] (Fossen 2021, eq. 2.29). Singular at theta = +-pi/2."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def J6(phi: float, theta: float, psi: float) -> np.ndarray:
    """6-DOF kinematic transform ``J_Theta(eta) = blockdiag(Rzyx, Tzyx)`` (Fossen's
    ``eulerang``, eq. 2.40): ``[N, E, D, phi, theta, psi]_dot = J6 [u, v, w, p, q, r]``."""
    J = np.zeros((6, 6))
    J[:3, :3] = Rzyx(phi, theta, psi)
    J[3:, 3:] = Tzyx(phi, theta)
    return J


def J4(psi: float) -> np.ndarray:
    """4-DOF kinematic transform of the paper (Ohrem et al. 2022, eq. 1),
    ``J(psi) = blockdiag(R_z(psi)[:2, :2], 1, 1)``: ``[N, E, D, psi]_dot = J4 [u, v, w, r]``
    (body FRD -> NED; D and psi pass through). Orthogonal: the inverse is ``J4(psi).T``."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array(
        [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


#: the paper's name for :func:`J4`
J = J4


# ------------------------------------------------------------------------------------------
# cross product
# ------------------------------------------------------------------------------------------
def Smtrx(a) -> np.ndarray:
    """Fossen's ``Smtrx``: the skew-symmetric matrix ``S(a)`` of a 3-vector with
    ``S(a) b = a x b`` and ``S(a)^T = -S(a)``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


#: the usual name for :func:`Smtrx`
skew = Smtrx
