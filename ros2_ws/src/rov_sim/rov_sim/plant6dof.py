"""The 6-DOF plant of the simulator (pure: numpy, optional numba; no ROS).

Fossen (2011) with the ocean current acting through the relative velocity::

    eta_dot = J_Theta(eta) nu                       eta = [N, E, D, phi, theta, psi] (ZYX Euler)
    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta)
        = tau + tau_tether

nu = [u, v, w, p, q, r] (body FRD, about the CO), nu_r = nu - nu_c, nu_c = [R^T v_c, 0] with v_c
an irrotational NED current (constant mean plus a seeded first-order Gauss-Markov variation), so
nu_c_dot = [v_cb x omega, 0] (constant v_c) and ``M nu_dot = tau + M_A nu_c_dot - ...``.
C(nu) nu uses the skew-symmetric parametrisation of Sagatun & Fossen for any symmetric M:
``C(nu) = [[0, -S(M11 v + M12 w)], [-S(M11 v + M12 w), -S(M21 v + M22 w)]]`` (so nu^T C nu = 0).
D(nu_r) = diag(D_l) + diag(D_n |nu_r|). g(eta) is eq. 4.6 with W, B, r_g, r_b.

Thrusters: normalized command u (clipped, non-finite -> 0) -> deadband -> curve
``a u' + (1 - a) u'|u'|`` of the forward / reverse limit -> first-order lag (time constant T, exact
discretization per step) -> tau = B6 f. A slowly varying tether force (NED, mean plus Gauss-Markov)
pulls at the vehicle's tether point. RK4 at dt; the free surface stops a buoyant vehicle at D = 0.
"""

import math

import numpy as np

from rov_msgs_py.kinematics import Smtrx, wrap_angle
from rov_sim._jit import njit
from rov_sim.dynamics import Plant, steady_state_speed

NOISE_BLOCK = 4096


@njit
def _deriv(x, tau, vc, fext, Minv, MRB, MA, Dl, Dn, W, Bf, rg, rb, rt, out):
    phi, th, psi = x[3], x[4], x[5]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    # rotation body -> NED (ZYX): rov_msgs_py.kinematics.Rzyx / Tzyx, inlined for numba
    R00 = cp * ct
    R01 = -sp * cf + cp * st * sf
    R02 = sp * sf + cp * cf * st
    R10 = sp * ct
    R11 = cp * cf + sf * st * sp
    R12 = -cp * sf + st * sp * cf
    R20 = -st
    R21 = ct * sf
    R22 = ct * cf
    out[0] = R00 * u + R01 * v + R02 * w
    out[1] = R10 * u + R11 * v + R12 * w
    out[2] = R20 * u + R21 * v + R22 * w
    tt = st / ct
    out[3] = p + sf * tt * q + cf * tt * r
    out[4] = cf * q - sf * r
    out[5] = (sf * q + cf * r) / ct
    # current in body, relative velocity
    cu = R00 * vc[0] + R10 * vc[1] + R20 * vc[2]
    cv = R01 * vc[0] + R11 * vc[1] + R21 * vc[2]
    cw = R02 * vc[0] + R12 * vc[1] + R22 * vc[2]
    ur, vr, wr = u - cu, v - cv, w - cw
    nu = (u, v, w, p, q, r)
    nur = (ur, vr, wr, p, q, r)
    # momenta p_RB = M_RB nu (a, b) and p_A = M_A nu_r (c, d), scalars (no allocation)
    a0 = a1 = a2 = b0 = b1 = b2 = 0.0
    c0 = c1 = c2 = d0 = d1 = d2 = 0.0
    for j in range(6):
        nj = nu[j]
        rj = nur[j]
        a0 += MRB[0, j] * nj
        a1 += MRB[1, j] * nj
        a2 += MRB[2, j] * nj
        b0 += MRB[3, j] * nj
        b1 += MRB[4, j] * nj
        b2 += MRB[5, j] * nj
        c0 += MA[0, j] * rj
        c1 += MA[1, j] * rj
        c2 += MA[2, j] * rj
        d0 += MA[3, j] * rj
        d1 += MA[4, j] * rj
        d2 += MA[5, j] * rj
    # C_RB(nu) nu = [w x p1 ; v x p1 + w x p2], C_A(nu_r) nu_r likewise with nu_r
    cx = (q * a2 - r * a1) + (q * c2 - r * c1)
    cy = (r * a0 - p * a2) + (r * c0 - p * c2)
    cz = (p * a1 - q * a0) + (p * c1 - q * c0)
    ck = (v * a2 - w * a1 + q * b2 - r * b1) + (vr * c2 - wr * c1 + q * d2 - r * d1)
    cm = (w * a0 - u * a2 + r * b0 - p * b2) + (wr * c0 - ur * c2 + r * d0 - p * d2)
    cn = (u * a1 - v * a0 + p * b1 - q * b0) + (ur * c1 - vr * c0 + p * d1 - q * d0)
    # M_A nu_c_dot, nu_c_dot = [v_cb x omega, 0]
    ncx = cv * r - cw * q
    ncy = cw * p - cu * r
    ncz = cu * q - cv * p
    # restoring g(eta) (Fossen 2011 eq. 4.6)
    WB = W - Bf
    xw = rg[0] * W - rb[0] * Bf
    yw = rg[1] * W - rb[1] * Bf
    zw = rg[2] * W - rb[2] * Bf
    g0 = WB * st
    g1 = -WB * ct * sf
    g2 = -WB * ct * cf
    g3 = -yw * ct * cf + zw * ct * sf
    g4 = zw * st + xw * ct * cf
    g5 = -xw * ct * sf - yw * st
    # tether: NED force at the tether point
    fx = R00 * fext[0] + R10 * fext[1] + R20 * fext[2]
    fy = R01 * fext[0] + R11 * fext[1] + R21 * fext[2]
    fz = R02 * fext[0] + R12 * fext[1] + R22 * fext[2]
    tk = rt[1] * fz - rt[2] * fy
    tm = rt[2] * fx - rt[0] * fz
    tn = rt[0] * fy - rt[1] * fx
    r0 = tau[0] + fx - cx - (Dl[0] + Dn[0] * abs(ur)) * ur - g0
    r1 = tau[1] + fy - cy - (Dl[1] + Dn[1] * abs(vr)) * vr - g1
    r2 = tau[2] + fz - cz - (Dl[2] + Dn[2] * abs(wr)) * wr - g2
    r3 = tau[3] + tk - ck - (Dl[3] + Dn[3] * abs(p)) * p - g3
    r4 = tau[4] + tm - cm - (Dl[4] + Dn[4] * abs(q)) * q - g4
    r5 = tau[5] + tn - cn - (Dl[5] + Dn[5] * abs(r)) * r - g5
    r0 += MA[0, 0] * ncx + MA[0, 1] * ncy + MA[0, 2] * ncz
    r1 += MA[1, 0] * ncx + MA[1, 1] * ncy + MA[1, 2] * ncz
    r2 += MA[2, 0] * ncx + MA[2, 1] * ncy + MA[2, 2] * ncz
    r3 += MA[3, 0] * ncx + MA[3, 1] * ncy + MA[3, 2] * ncz
    r4 += MA[4, 0] * ncx + MA[4, 1] * ncy + MA[4, 2] * ncz
    r5 += MA[5, 0] * ncx + MA[5, 1] * ncy + MA[5, 2] * ncz
    for i in range(6):
        out[6 + i] = (
            Minv[i, 0] * r0
            + Minv[i, 1] * r1
            + Minv[i, 2] * r2
            + Minv[i, 3] * r3
            + Minv[i, 4] * r4
            + Minv[i, 5] * r5
        )


# packed parameter layout of _step (par): fmax 0:6, fmin 6:12, db 12, lin 13, lag 14, W 15,
# B 16, r_g 17:20, r_b 20:23, r_t 23:26, D_l 26:32, D_n 32:38
# ext: vc_mean 0:3, tether_mean 3:6, GM current 6:9, GM tether 9:12, a_c 12, b_c 13:16, a_t 16,
# b_t 17:20, vc 20:23, fext 23:26
N_PAR = 38
N_EXT = 26


@njit
def _step(x, thr, tau, ucmd, dt, par, mats, B6, ext, nz, idx, work):
    """One RK4 step in place: Gauss-Markov current / tether, thruster model (thr, tau), then the
    rigid body. Returns the next index into the noise block nz."""
    # current and tether processes (exact discretization)
    for i in range(3):
        ext[6 + i] = ext[12] * ext[6 + i] + ext[13 + i] * nz[idx, i]
        ext[9 + i] = ext[16] * ext[9 + i] + ext[17 + i] * nz[idx, 3 + i]
        ext[20 + i] = ext[i] + ext[6 + i]
        ext[23 + i] = ext[3 + i] + ext[9 + i]
    idx += 1
    db, lin, lag = par[12], par[13], par[14]
    n = thr.shape[0]
    for i in range(n):
        c = ucmd[i]
        if not math.isfinite(c):
            c = 0.0
        if c > 1.0:
            c = 1.0
        elif c < -1.0:
            c = -1.0
        a = abs(c) - db
        if a < 0.0:
            a = 0.0
        a = a / (1.0 - db)
        a = lin * a + (1.0 - lin) * a * a
        fss = a * par[i] if c >= 0.0 else a * par[6 + i]
        thr[i] = fss + (thr[i] - fss) * lag
    for i in range(6):
        s = 0.0
        for j in range(n):
            s += B6[i, j] * thr[j]
        tau[i] = s
    vc = ext[20:23]
    fext = ext[23:26]
    Minv, MRB, MA = mats[0], mats[1], mats[2]
    W, Bf = par[15], par[16]
    rg, rb, rt = par[17:20], par[20:23], par[23:26]
    Dl, Dn = par[26:32], par[32:38]
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    _deriv(x, tau, vc, fext, Minv, MRB, MA, Dl, Dn, W, Bf, rg, rb, rt, k1)
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    _deriv(xt, tau, vc, fext, Minv, MRB, MA, Dl, Dn, W, Bf, rg, rb, rt, k2)
    for i in range(12):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    _deriv(xt, tau, vc, fext, Minv, MRB, MA, Dl, Dn, W, Bf, rg, rb, rt, k3)
    for i in range(12):
        xt[i] = x[i] + dt * k3[i]
    _deriv(xt, tau, vc, fext, Minv, MRB, MA, Dl, Dn, W, Bf, rg, rb, rt, k4)
    for i in range(12):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in (3, 5):
        a = x[i]
        if a > math.pi or a <= -math.pi:
            a = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
            if a <= -math.pi:
                a = math.pi
            x[i] = a
    if x[2] < 0.0:  # free surface: a buoyant vehicle stops at D = 0
        x[2] = 0.0
        if x[8] < 0.0:
            x[8] = 0.0
    return idx


def current_velocity_for_force(vehicle, force_ne) -> np.ndarray:
    """The NED current speed that loads a vehicle at rest like the paper's current force:
    solves D_l v + D_n |v| v = F per axis with the surge damping for N and the sway damping for E
    (at heading 0). [50, 50] N on the Argus Mini -> about [0.163, 0.184] m/s."""
    sd = vehicle.six_dof
    f = np.asarray(force_ne, dtype=float)[:2]
    return steady_state_speed(sd.D_l[:2], sd.D_n[:2], f)


class SixDofPlant(Plant):
    """Fossen 6-DOF plant with thruster dynamics, current and tether (see module docstring).

    The 4-DOF properties (``eta``, ``nu``, ``tau``) follow the contract ([N, E, D, psi],
    [u, v, w, r], [X, Y, Z, N]); ``eta6``, ``nu6``, ``tau6`` give the full state.
    """

    def __init__(
        self,
        vehicle,
        current_ned=(0.0, 0.0, 0.0),
        eta0=(0.0, 0.0, 5.0, 0.0),
        nu0=None,
        current_sigma=0.0,
        current_tau_s=300.0,
        tether_ned=(0.0, 0.0, 0.0),
        tether_sigma=0.0,
        tether_tau_s=120.0,
        seed=1,
        thruster_dynamics=True,
    ):
        if vehicle.six_dof is None:
            raise ValueError(f'vehicle "{vehicle.name}" has no six_dof section')
        sd = vehicle.six_dof
        self.vehicle = vehicle
        self._MRB = np.ascontiguousarray(sd.M_RB)
        self._MA = np.ascontiguousarray(sd.M_A)
        self._M = self._MRB + self._MA
        self._Minv = np.ascontiguousarray(np.linalg.inv(self._M))
        self._Dl = sd.D_l.astype(float).copy()
        self._Dn = sd.D_n.astype(float).copy()
        self._W, self._Bf = float(sd.weight_n), float(sd.buoyancy_n)
        self._rg, self._rb = sd.r_g.astype(float).copy(), sd.r_b.astype(float).copy()
        self._rt = np.asarray(sd.tether_point, dtype=float).copy()
        self._B6 = np.ascontiguousarray(vehicle.B6)
        self._fmax = vehicle.f_max.astype(float).copy()
        self._fmin = vehicle.f_min.astype(float).copy()
        self.thruster_dynamics = bool(thruster_dynamics)
        self._db = sd.thruster_deadband if thruster_dynamics else 0.0
        self._lin = sd.thrust_curve_linear if thruster_dynamics else 1.0
        self._T = sd.thruster_time_constant_s if thruster_dynamics else 0.0
        self._lag_dt = None
        self._par = np.zeros(N_PAR)
        self._par[0:6], self._par[6:12] = self._fmax, self._fmin
        self._par[12], self._par[13] = self._db, self._lin
        self._par[15], self._par[16] = self._W, self._Bf
        self._par[17:20], self._par[20:23], self._par[23:26] = self._rg, self._rb, self._rt
        self._par[26:32], self._par[32:38] = self._Dl, self._Dn
        self._mats = np.ascontiguousarray(np.stack([self._Minv, self._MRB, self._MA]))
        self._ext = np.zeros(N_EXT)
        self._work = np.zeros((5, 12))
        self._idx = NOISE_BLOCK
        self._nz = np.zeros((NOISE_BLOCK, 6))
        x = np.zeros(12)
        eta0 = np.asarray(eta0, dtype=float)
        if eta0.shape == (4,):
            x[0:3], x[5] = eta0[:3], wrap_angle(eta0[3])
        elif eta0.shape == (6,):
            x[0:6] = eta0
            x[3], x[5] = wrap_angle(x[3]), wrap_angle(x[5])
        else:
            raise ValueError('eta0 needs 4 ([N, E, D, psi]) or 6 values')
        if nu0 is not None:
            nu0 = np.asarray(nu0, dtype=float)
            if nu0.shape == (4,):
                x[6:9], x[11] = nu0[:3], nu0[3]
            elif nu0.shape == (6,):
                x[6:12] = nu0
            else:
                raise ValueError('nu0 needs 4 or 6 values')
        if not np.all(np.isfinite(x)):
            raise ValueError('eta0 and nu0 must be finite')
        self._x = x
        n = self._B6.shape[1]
        self._thr = np.zeros(n)
        self._tau6 = np.zeros(6)
        self._u = np.zeros(n)
        self._vc = self._ext[20:23]
        self._fext = self._ext[23:26]
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), 6]))
        self.current_sigma, self.current_tau_s = float(current_sigma), float(current_tau_s)
        self.tether_sigma, self.tether_tau_s = float(tether_sigma), float(tether_tau_s)
        self.set_current_velocity(current_ned)
        self.set_tether(tether_ned)

    # -- inputs -----------------------------------------------------------------------------
    def set_current_velocity(self, v_ned) -> None:
        v = np.asarray(v_ned, dtype=float).reshape(-1)
        if v.shape == (2,):
            v = np.array([v[0], v[1], 0.0])
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError('current velocity needs 3 finite values [v_N, v_E, v_D] (m/s)')
        self._vc_mean = v.copy()
        self._update_external()

    def set_current(self, tau_c_ned) -> None:
        """Paper-style current *force* [X_N, X_E, Z, N] -> the equivalent current velocity
        (:func:`current_velocity_for_force`), so scenario events work on both plants."""
        tc = np.asarray(tau_c_ned, dtype=float).reshape(-1)
        if tc.shape not in ((2,), (4,)) or not np.all(np.isfinite(tc)):
            raise ValueError('current force needs 4 finite values [X_N, X_E, Z, N]')
        v = current_velocity_for_force(self.vehicle, tc[:2])
        self.set_current_velocity([v[0], v[1], 0.0])

    def set_thrust_gain(self, gain) -> None:
        """Per-thruster factor on the thrust (fault injection): scales the forward / reverse
        limits the thruster model maps the command through; None = the vehicle's limits."""
        n = self._fmax.shape[0]
        if gain is None:
            g = np.ones(n)
        else:
            g = np.asarray(gain, dtype=float).reshape(-1)
            if g.shape != (n,) or not np.all((g >= 0.0) & (g <= 1.0)):
                raise ValueError(f'thrust gain needs {n} values in [0, 1]')
        self._par[0:n], self._par[6 : 6 + n] = self._fmax * g, self._fmin * g

    def set_tether(self, f_ned) -> None:
        f = np.asarray(f_ned, dtype=float).reshape(-1)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError('tether force needs 3 finite values (N, NED)')
        self._tether_mean = f.copy()
        self._update_external()

    def _update_external(self):
        e = self._ext
        e[0:3] = self._vc_mean
        e[3:6] = getattr(self, '_tether_mean', np.zeros(3))
        e[20:23] = e[0:3] + e[6:9]
        e[23:26] = e[3:6] + e[9:12]

    def _set_dt(self, dt):
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f'dt must be positive and finite, got {dt}')
        self._lag_dt = dt
        self._par[14] = math.exp(-dt / self._T) if self._T > 0.0 else 0.0
        e = self._ext
        for k, (sig, tau) in enumerate(
            ((self.current_sigma, self.current_tau_s), (self.tether_sigma, self.tether_tau_s))
        ):
            a = math.exp(-dt / tau) if tau > 0.0 else 0.0
            b = sig * math.sqrt(1.0 - a * a)
            e[12 + 4 * k] = a
            e[13 + 4 * k : 15 + 4 * k] = b  # horizontal components only
            e[15 + 4 * k] = 0.0

    @property
    def current_velocity_ned(self) -> np.ndarray:
        """The current acting now (mean plus Gauss-Markov variation)."""
        return self._vc.copy()

    @property
    def tether_force_ned(self) -> np.ndarray:
        return self._fext.copy()

    # -- stepping ---------------------------------------------------------------------------
    def step(self, dt: float, u6) -> None:
        if dt != self._lag_dt:
            self._set_dt(dt)
        u = self._u
        if type(u6) is np.ndarray and u6.shape == u.shape and u6.dtype == np.float64:
            u = u6
        else:
            a = np.asarray(u6, dtype=float).reshape(-1)
            if a.shape != u.shape:
                raise ValueError(f'need {u.shape[0]} thruster commands, got {a.shape[0]}')
            u[:] = a
        if self._idx >= NOISE_BLOCK:
            self._rng.standard_normal(out=self._nz)
            self._idx = 0
        self._idx = _step(
            self._x,
            self._thr,
            self._tau6,
            u,
            self._lag_dt,
            self._par,
            self._mats,
            self._B6,
            self._ext,
            self._nz,
            self._idx,
            self._work,
        )

    def derivative(self, x, tau6=None) -> np.ndarray:
        """State derivative of x = [eta6, nu6] (12) under the body wrench tau6 (default: the
        current thruster wrench), with the current and tether acting now."""
        out = np.zeros(12)
        tau6 = self._tau6 if tau6 is None else np.asarray(tau6, dtype=float)
        _deriv(
            np.asarray(x, dtype=float),
            tau6,
            self._vc,
            self._fext,
            self._Minv,
            self._MRB,
            self._MA,
            self._Dl,
            self._Dn,
            self._W,
            self._Bf,
            self._rg,
            self._rb,
            self._rt,
            out,
        )
        return out

    # -- state ------------------------------------------------------------------------------
    @property
    def eta6(self) -> np.ndarray:
        return self._x[:6].copy()

    @property
    def nu6(self) -> np.ndarray:
        return self._x[6:].copy()

    @property
    def eta(self) -> np.ndarray:
        x = self._x
        return np.array([x[0], x[1], x[2], x[5]])

    @property
    def nu(self) -> np.ndarray:
        x = self._x
        return np.array([x[6], x[7], x[8], x[11]])

    @property
    def nu_dot6(self) -> np.ndarray:
        return self.derivative(self._x)[6:]

    @property
    def nu_dot(self) -> np.ndarray:
        d = self.nu_dot6
        return np.array([d[0], d[1], d[2], d[5]])

    @property
    def thrust(self) -> np.ndarray:
        return self._thr.copy()

    @property
    def tau6(self) -> np.ndarray:
        return self._tau6.copy()

    @property
    def tau(self) -> np.ndarray:
        t = self._tau6
        return np.array([t[0], t[1], t[2], t[5]])

    @property
    def quaternion(self) -> np.ndarray:
        """Orientation body -> NED as [x, y, z, w] (ZYX Euler phi, theta, psi)."""
        phi, th, psi = self._x[3], self._x[4], self._x[5]
        cr, sr = math.cos(phi / 2), math.sin(phi / 2)
        cp, sp = math.cos(th / 2), math.sin(th / 2)
        cy, sy = math.cos(psi / 2), math.sin(psi / 2)
        return np.array(
            [
                sr * cp * cy - cr * sp * sy,
                cr * sp * cy + sr * cp * sy,
                cr * cp * sy - sr * sp * cy,
                cr * cp * cy + sr * sp * sy,
            ]
        )

    @property
    def M(self) -> np.ndarray:
        return self._M.copy()

    def coriolis_matrices(self, nu6, nu_r6=None):
        """(C_RB(nu), C_A(nu_r)) as 6x6 matrices (for tests; the kernel uses C nu directly)."""
        return coriolis(self._MRB, nu6), coriolis(self._MA, nu6 if nu_r6 is None else nu_r6)

    def kinetic_energy(self, relative=False) -> float:
        nu = self._x[6:]
        return float(0.5 * nu @ self._M @ nu)

    def potential_energy(self) -> float:
        """Restoring potential relative to upright at D = 0 (for the submerged body, r_g and r_b
        on the z axis): zw (1 - cos phi cos theta) - (W - B) D."""
        x = self._x
        zw = self._rg[2] * self._W - self._rb[2] * self._Bf
        return float(zw * (1.0 - math.cos(x[3]) * math.cos(x[4])) - (self._W - self._Bf) * x[2])


def coriolis(M, nu6) -> np.ndarray:
    """Skew-symmetric C(nu) of a symmetric 6x6 M (Sagatun & Fossen 1991)."""
    nu6 = np.asarray(nu6, dtype=float)
    p1 = M[:3, :3] @ nu6[:3] + M[:3, 3:] @ nu6[3:]
    p2 = M[3:, :3] @ nu6[:3] + M[3:, 3:] @ nu6[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -Smtrx(p1)
    C[3:, :3] = -Smtrx(p1)
    C[3:, 3:] = -Smtrx(p2)
    return C
