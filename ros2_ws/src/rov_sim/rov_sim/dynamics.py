"""Plant models of the simulator (pure: numpy only, no ROS).

The paper's 4-DOF control plant model (Ohrem et al. 2022, eqs. 1-2)::

    eta_dot = J(psi) nu,                  J = blockdiag(R_z(psi), 1) on [N, E], D and psi pass
    M nu_dot + D_l nu + D_n(nu) nu + g = tau + J(psi)^T tau_c

with eta = [N, E, D, psi] (NED, m, rad), nu = [u, v, w, r] (body FRD), M, D_l, D_n diagonal,
D_n(nu) = diag(D_n * |nu|), g constant (positive = net buoyancy, pushes the vehicle up), tau = B f
the thruster wrench and tau_c a constant current force in NED ([X_N, X_E, Z, N]).

All plants implement :class:`Plant` so that a 6-DOF plant (issue 4) can be swapped in behind the
same API: ``step(dt, u6)`` with normalized thruster commands, and the properties ``eta``, ``nu``,
``nu_dot``, ``thrust``, ``tau`` in the 4-DOF conventions of the contract.
"""

import abc
import math

import numpy as np

from rov_msgs_py.kinematics import J4, wrap_angle
from rov_sim._jit import njit


def steady_state_speed(D_l, D_n, tau):
    """Analytic solution v of D_l v + D_n |v| v = tau (elementwise, diagonal damping).

    For D_n > 0: v = sign(tau) (-D_l + sqrt(D_l^2 + 4 D_n |tau|)) / (2 D_n); for D_n = 0:
    v = tau / D_l.
    """
    D_l = np.asarray(D_l, dtype=float)
    D_n = np.asarray(D_n, dtype=float)
    tau = np.asarray(tau, dtype=float)
    a = np.abs(tau)
    with np.errstate(divide='ignore', invalid='ignore'):
        quad = (-D_l + np.sqrt(D_l * D_l + 4.0 * D_n * a)) / (2.0 * D_n)
        # numerically stable form of the same root (avoids cancellation for small D_n |tau|)
        quad = np.where(D_n > 0.0, 2.0 * a / (D_l + np.sqrt(D_l * D_l + 4.0 * D_n * a)), quad)
        lin = a / D_l
    v = np.where(D_n > 0.0, quad, lin)
    return np.sign(tau) * v


@njit
def _d4(x, tau, tc, M, Dl, Dn, g, out):
    c, s = math.cos(x[3]), math.sin(x[3])  # J4 and J4^T (rov_msgs_py.kinematics), inlined
    u, v = x[4], x[5]
    out[0] = c * u - s * v
    out[1] = s * u + c * v
    out[2] = x[6]
    out[3] = x[7]
    tcb0 = c * tc[0] + s * tc[1]
    tcb1 = -s * tc[0] + c * tc[1]
    tcb = (tcb0, tcb1, tc[2], tc[3])
    for i in range(4):
        n = x[4 + i]
        out[4 + i] = (tau[i] + tcb[i] - Dl[i] * n - Dn[i] * abs(n) * n - g[i]) / M[i]


@njit
def _step4(x, dt, tau, tc, M, Dl, Dn, g, work):
    """One RK4 step of the paper model in place (x = [eta, nu]), then the heading wrap and the
    free surface."""
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    _d4(x, tau, tc, M, Dl, Dn, g, k1)
    for i in range(8):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    _d4(xt, tau, tc, M, Dl, Dn, g, k2)
    for i in range(8):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    _d4(xt, tau, tc, M, Dl, Dn, g, k3)
    for i in range(8):
        xt[i] = x[i] + dt * k3[i]
    _d4(xt, tau, tc, M, Dl, Dn, g, k4)
    for i in range(8):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    a = x[3]
    if a > math.pi or a <= -math.pi:
        a = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
        if a <= -math.pi:
            a = math.pi
        x[3] = a
    if x[2] < 0.0:  # free surface: a buoyant vehicle stops at D = 0
        x[2] = 0.0
        if x[6] < 0.0:
            x[6] = 0.0


@njit
def _thruster_forces(u, f_min, f_max):
    """Paper4DofPlant.thruster_forces of a float (n,) array, element by element: non-finite
    -> 0, np.clip to [-1, 1], then vehicle.normalized_to_thrust."""
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        x = u[i]
        if not math.isfinite(x):
            x = 0.0
        if x < -1.0:
            x = -1.0
        elif x > 1.0:
            x = 1.0
        out[i] = x * f_max[i] if x >= 0.0 else -x * f_min[i]
    return out


class Plant(abc.ABC):
    """Common API of the simulator plants (4-DOF paper model now, 6-DOF later)."""

    @abc.abstractmethod
    def step(self, dt: float, u6) -> None:
        """Advance by dt seconds with the normalized thruster commands u6 held constant."""

    @property
    @abc.abstractmethod
    def eta(self) -> np.ndarray:
        """[N, E, D, psi] (m, rad; psi wrapped to (-pi, pi])."""

    @property
    @abc.abstractmethod
    def nu(self) -> np.ndarray:
        """[u, v, w, r] body velocities."""

    @property
    @abc.abstractmethod
    def nu_dot(self) -> np.ndarray:
        """Body acceleration at the end of the last step."""

    @property
    @abc.abstractmethod
    def thrust(self) -> np.ndarray:
        """The 6 thruster forces (N) applied over the last step."""

    @property
    @abc.abstractmethod
    def tau(self) -> np.ndarray:
        """4-DOF thruster wrench [X, Y, Z, N] applied over the last step."""

    @abc.abstractmethod
    def set_current(self, tau_c_ned) -> None:
        """Change the constant NED current force [X_N, X_E, Z, N]."""

    @abc.abstractmethod
    def set_thrust_gain(self, gain) -> None:
        """Per-thruster factor on the delivered thrust (fault injection, rov_sim.faults: 0 dead,
        E efficiency); None = healthy (no factor at all: the unfaulted arithmetic)."""


class Paper4DofPlant(Plant):
    """The paper's 4-DOF control plant model, integrated with one RK4 step per call.

    One addition to eqs. 1-2: the free surface. The vehicle is positively buoyant and the model
    has no surface, so without thrust it would rise through D = 0 and keep flying; the plant
    holds it at D = 0 (heave velocity clipped to >= 0) instead, as a floating ROV would stop.
    """

    def __init__(
        self,
        vehicle,
        tau_c_ned=(50.0, 50.0, 0.0, 0.0),
        eta0=(0.0, 0.0, 5.0, 0.0),
        nu0=(0.0, 0.0, 0.0, 0.0),
    ):
        self.vehicle = vehicle
        self._M = np.asarray(vehicle.M, dtype=float)
        self._Dl = np.asarray(vehicle.D_l, dtype=float)
        self._Dn = np.asarray(vehicle.D_n, dtype=float)
        self._g = np.asarray(vehicle.g, dtype=float)
        self._B = np.asarray(vehicle.B, dtype=float)
        self.set_current(tau_c_ned)
        eta0 = np.asarray(eta0, dtype=float).copy()
        nu0 = np.asarray(nu0, dtype=float).copy()
        if eta0.shape != (4,) or nu0.shape != (4,):
            raise ValueError('eta0 and nu0 need 4 values each')
        if not (np.all(np.isfinite(eta0)) and np.all(np.isfinite(nu0))):
            raise ValueError('eta0 and nu0 must be finite')
        eta0[3] = wrap_angle(eta0[3])
        self._x = np.concatenate([eta0, nu0])
        self._work = np.zeros((5, 8))
        self._u_key = None
        self._gain = None  # per-thruster thrust factor (faults); None = healthy
        self._thrust = np.zeros(self._B.shape[1])
        self._tau = np.zeros(4)
        self._nu_dot_valid = False

    # -- model ------------------------------------------------------------------------------
    def set_current(self, tau_c_ned) -> None:
        tc = np.asarray(tau_c_ned, dtype=float)
        if tc.shape == (2,):
            tc = np.array([tc[0], tc[1], 0.0, 0.0])
        if tc.shape != (4,) or not np.all(np.isfinite(tc)):
            raise ValueError('current force needs 4 finite values [X_N, X_E, Z, N]')
        self._tau_c = tc.copy()

    @property
    def tau_c_ned(self) -> np.ndarray:
        return self._tau_c.copy()

    def set_thrust_gain(self, gain) -> None:
        if gain is None:
            self._gain = None
        else:
            g = np.asarray(gain, dtype=float).reshape(-1)
            if g.shape != (self._B.shape[1],) or not np.all((g >= 0.0) & (g <= 1.0)):
                raise ValueError(f'thrust gain needs {self._B.shape[1]} values in [0, 1]')
            self._gain = g.copy()
        self._u_key = None  # the cached thrust is stale

    def thruster_forces(self, u6) -> np.ndarray:
        """Normalized commands (clipped to [-1, 1]; non-finite -> 0) -> forces (N)."""
        n = self._B.shape[1]
        v = self.vehicle
        if (
            type(u6) is np.ndarray
            and u6.dtype == np.float64
            and u6.shape == (n,)
            and type(v.f_min) is np.ndarray
            and type(v.f_max) is np.ndarray
            and v.f_min.dtype == np.float64
            and v.f_max.dtype == np.float64
        ):
            return _thruster_forces(u6, v.f_min, v.f_max)
        u = np.asarray(u6, dtype=float).reshape(-1)
        if u.shape != (n,):
            raise ValueError(f'need {n} thruster commands, got {u.shape[0]}')
        u = np.where(np.isfinite(u), u, 0.0)
        u = np.clip(u, -1.0, 1.0)
        return self.vehicle.normalized_to_thrust(u)

    def _accel(self, eta, nu, tau) -> np.ndarray:
        tau_c_body = J4(eta[3]).T @ self._tau_c
        rhs = tau + tau_c_body - self._Dl * nu - self._Dn * np.abs(nu) * nu - self._g
        return rhs / self._M

    def derivative(self, x, tau) -> np.ndarray:
        """State derivative of x = [eta, nu] (8) under the body wrench tau."""
        eta, nu = x[:4], x[4:]
        return np.concatenate([J4(eta[3]) @ nu, self._accel(eta, nu, tau)])

    def step(self, dt: float, u6) -> None:
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f'dt must be positive and finite, got {dt}')
        key = u6.tobytes() if type(u6) is np.ndarray and u6.dtype == np.float64 else None
        if key is None or key != self._u_key:  # same command as the last step: reuse
            f = self.thruster_forces(u6)
            if self._gain is not None:
                f = f * self._gain
            tau = self._B @ f
            self._u_key = key
        else:
            f, tau = self._thrust, self._tau
        x = self._x
        _step4(x, dt, tau, self._tau_c, self._M, self._Dl, self._Dn, self._g, self._work)
        self._thrust, self._tau = f, tau
        self._nu_dot_valid = False

    # -- state ------------------------------------------------------------------------------
    @property
    def _eta(self) -> np.ndarray:
        return self._x[:4]

    @property
    def _nu(self) -> np.ndarray:
        return self._x[4:]

    @property
    def eta(self) -> np.ndarray:
        return self._x[:4].copy()

    @property
    def nu(self) -> np.ndarray:
        return self._x[4:].copy()

    @property
    def nu_dot(self) -> np.ndarray:
        """Body acceleration at the end of the last step (computed on demand)."""
        return self._accel(self._x[:4], self._x[4:], self._tau)

    @property
    def thrust(self) -> np.ndarray:
        return self._thrust.copy()

    @property
    def tau(self) -> np.ndarray:
        return self._tau.copy()

    def kinetic_energy(self) -> float:
        return float(0.5 * np.sum(self._M * self._nu * self._nu))
