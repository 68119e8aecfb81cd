"""Third-order reference model of Ohrem et al. (2022), eq. 43 (corrected: paper-notes erratum 1).

Per DOF::

    eta_d(s) / eta_r(s) = w^3 / ((s + w)(s^2 + 2 zeta w s + w^2))
                        = w^3 / (s^3 + (2 zeta + 1) w s^2 + (2 zeta + 1) w^2 s + w^3)     (eq. 43)

State x = [eta_d, eta_d_dot, eta_d_ddot], A the companion matrix of the denominator, discretized
exactly with a zero-order hold on the setpoint (cached per dt) so that the samples do not depend
on the step size. The commanded yaw is unwrapped to within pi of the reference yaw (the shortest
turn); the reference yaw stays in (-pi, pi].

Braking engage (``start_braking``, beyond the paper): on a vehicle still moving at engage the
reference starts at the measured position and velocity and decays the velocity with a time
constant T towards the stop point the controller latches, then eq. 43 continues from that
continuous state. Derivations: docs/theory.md, section 8.

Pure module: numpy / scipy only.
"""

import numpy as np
from scipy.linalg import expm

from rov_msgs_py.kinematics import wrap_angle as _wrap

N_DOF = 4
YAW = 3


def continuous_matrices(omega: float, zeta: float):
    """(A 3x3, b 3) of eq. 43 in companion form for one DOF."""
    w, z = float(omega), float(zeta)
    A = np.array(
        [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(w**3), -(2.0 * z + 1.0) * w**2, -(2.0 * z + 1.0) * w]]
    )  # eq. 43
    b = np.array([0.0, 0.0, w**3])
    return A, b


def discretize_zoh(A: np.ndarray, b: np.ndarray, dt: float):
    """Exact ZOH discretization: expm([[A, b], [0, 0]] dt) = [[Ad, bd], [0, 1]]."""
    n = A.shape[0]
    Maug = np.zeros((n + 1, n + 1))
    Maug[:n, :n] = A
    Maug[:n, n] = b
    E = expm(Maug * dt)
    return E[:n, :n], E[:n, n]


class ReferenceModel:
    """Four decoupled 3rd-order reference models (N, E, D, psi), eq. 43."""

    def __init__(self, omega=(0.2, 0.2, 0.2, 0.5), zeta=(1.0, 1.0, 1.0, 1.0)):
        self.set_params(omega, zeta)
        self.x = np.zeros((N_DOF, 3))  # rows: DOF; cols: eta_d, eta_d_dot, eta_d_ddot
        self._brake = None  # [time constant, elapsed] while braking (start_braking)

    def set_params(self, omega, zeta):
        omega = np.asarray(omega, dtype=float).reshape(N_DOF)
        zeta = np.asarray(zeta, dtype=float).reshape(N_DOF)
        if np.any(omega <= 0) or np.any(zeta <= 0) or not np.all(np.isfinite(omega + zeta)):
            raise ValueError('reference model omega and zeta must be positive and finite')
        self.omega, self.zeta = omega, zeta
        self._cont = [continuous_matrices(w, z) for w, z in zip(omega, zeta)]
        self._cache = {}
        self._last_dt, self._last_d = None, None
        self._stacks = {}  # dt -> (Ad stack, bd stack) (_discrete_stacked)
        self._bd_r = None  # (bd stack, setpoint as a list, bd * setpoint) (step)

    def _discrete(self, dt: float):
        if dt == self._last_dt:  # the step of the last call (the loop's frame period)
            return self._last_d
        key = int(round(dt * 1e9))  # cache per dt (integer nanoseconds)
        d = self._cache.get(key)
        if d is None:
            if len(self._cache) > 64:
                self._cache.clear()
            d = [discretize_zoh(A, b, key * 1e-9) for A, b in self._cont]
            self._cache[key] = d
        self._last_dt, self._last_d = dt, d
        return d

    def _discrete_stacked(self, dt: float):
        """:meth:`_discrete` as (Ad (4, 3, 3), bd (4, 3)) stacks, cached per dt as it is (the
        odometry's steps take a few neighbouring float values)."""
        st = self._stacks.get(dt)
        if st is None:
            d = self._discrete(dt)
            if len(self._stacks) > 64:
                self._stacks.clear()
            st = self._stacks[dt] = (np.array([a for a, _ in d]), np.array([b for _, b in d]))
        return st

    def reset(self, eta, eta_dot=None, eta_ddot=None):
        """Bumpless engage: the reference starts at eta with zero velocity / acceleration
        (unless given)."""
        eta = np.asarray(eta, dtype=float).reshape(N_DOF).copy()
        eta[YAW] = _wrap(eta[YAW])
        self._brake = None
        self.x[:, 0] = eta
        self.x[:, 1] = 0.0 if eta_dot is None else np.asarray(eta_dot, dtype=float)
        self.x[:, 2] = 0.0 if eta_ddot is None else np.asarray(eta_ddot, dtype=float)

    #: braking lasts this many time constants, then eq. 43 takes over
    BRAKE_SPAN = 5.0

    def start_braking(self, eta, eta_dot, time_constant_s: float) -> np.ndarray:
        """Start at eta with velocity eta_dot (NED) and brake with the time constant T (module
        docstring). -> the stop point eta + eta_dot T (yaw wrapped), the setpoint to latch."""
        T = float(time_constant_s)
        if not (T > 0.0 and np.isfinite(T)):
            raise ValueError('braking time constant must be positive and finite')
        v0 = np.asarray(eta_dot, dtype=float).reshape(N_DOF)
        self.reset(eta, v0, -v0 / T)
        self._brake = [T, 0.0]
        stop = self.x[:, 0] + v0 * T
        stop[YAW] = _wrap(stop[YAW])
        return stop

    @property
    def braking(self) -> bool:
        return self._brake is not None

    def end_braking(self):
        """Hand over to eq. 43 now (from the current, continuous state)."""
        self._brake = None

    def unwrap_setpoint(self, eta_r) -> np.ndarray:
        """The setpoint with its yaw moved by whole turns to within pi of the reference yaw."""
        if type(eta_r) is np.ndarray and eta_r.dtype == np.float64 and eta_r.shape == (N_DOF,):
            r = eta_r.copy()
        else:
            r = np.asarray(eta_r, dtype=float).reshape(N_DOF).copy()
        y0 = self.x[YAW, 0]
        r[YAW] = y0 + _wrap(r[YAW] - y0)
        return r

    def step(self, eta_r, dt: float):
        """Advance by dt (s) with eta_r held constant over the step (ZOH); dt <= 0 only returns
        the current output. -> (eta_d, eta_d_dot, eta_d_ddot), each (4,) in NED."""
        if dt > 0.0 and self._brake is not None:
            T = self._brake[0]
            a = np.exp(-dt / T)
            v = self.x[:, 1].copy()
            self.x[:, 0] += v * T * (1.0 - a)
            self.x[:, 1] = v * a
            self.x[:, 2] = -self.x[:, 1] / T
            self.x[YAW, 0] = _wrap(self.x[YAW, 0])
            self._brake[1] += dt
            if self._brake[1] >= self.BRAKE_SPAN * T - 1e-9:
                self._brake = None
        elif dt > 0.0:
            r = self.unwrap_setpoint(eta_r)
            Ad, bd = self._discrete_stacked(dt)
            # per DOF i: x_i <- Ad_i x_i + bd_i r_i, the four as one stacked matmul (numpy runs
            # the same matrix-vector product for each item of a stack); bd_i r_i kept while the
            # setpoint and the step are the same
            rl = r.tolist()
            c = self._bd_r
            if c is None or c[0] is not bd or c[1] != rl:
                c = self._bd_r = (bd, rl, bd * r[:, None])
            x = np.matmul(Ad, self.x[:, :, None])[:, :, 0] + c[2]
            x[YAW, 0] = _wrap(x[YAW, 0])
            self.x = x
        return self.output()

    def output(self):
        x = self.x.T.copy()  # one copy: its rows are the three outputs
        return x[0], x[1], x[2]

    @property
    def eta_d(self) -> np.ndarray:
        return self.x[:, 0].copy()
