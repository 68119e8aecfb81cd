"""The truth of one Monte Carlo run: the 4-DOF plant of the vehicle file in a random constant NED
current, a rate-limited reference through a station / box / station schedule, a PID(+feed-forward)
on the TRUE state (the estimator is not in the loop, so every filter variant sees the same truth)
through the pseudo-inverse allocation, and the sensor samples of the sim's `field` profile.

The sensor figures (rates, white noise, the DVL bias walk) are read from
``rov_sim.sensors.FIELD_SPECS``; :data:`SENSORS` is what the truth samples with.
"""

import math
from dataclasses import dataclass
from typing import Dict, Tuple

import numpy as np

from rov_ekf.ekf import COMPASS, DEPTH, DVL, USBL, wrap
from rov_msgs_py.vehicle import load_vehicle
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.sensors import FIELD_SPECS
from rov_sim.sensors.base import NS_PER_S, SensorSpec

#: truth integration step (s) and the same in nanoseconds (the sensor periods' unit)
DT = 0.01
DT_NS = int(round(DT * NS_PER_S))
#: the truth vector is recorded (and the filters evaluated) every EVAL_EVERY frames (0.5 s)
EVAL_EVERY = 50
#: slant range (m) at which the `field` USBL's range-dependent sigma is taken: the station is
#: 5 m below the transceiver. The truth keeps that sigma constant (the box manoeuvre stays within
#: 3 m of the origin, where it is 0.150-0.152 m).
USBL_NOMINAL_RANGE_M = 5.0


@dataclass(frozen=True)
class SensorFigure:
    """One sensor of the truth: its EKF channel, sample period in truth frames, white-noise
    sigma per component (unit of the measurement), and the sim's name of it."""

    channel: str
    every: int
    sigma: Tuple[float, ...]
    sim_name: str
    unit: str

    @property
    def rate_hz(self) -> float:
        return 1.0 / (self.every * DT)


def _every(spec: SensorSpec) -> int:
    k, rest = divmod(int(spec.period_ns), DT_NS)
    if rest or k <= 0:
        raise ValueError(
            f'{spec.name}: period {spec.period_ns} ns is not a whole number of '
            f'truth steps ({DT_NS} ns)'
        )
    return k


def _usbl_sigma(spec: SensorSpec, range_m: float) -> Tuple[float, ...]:
    """The USBL sigma per axis at `range_m`: hypot(sigma0, range_coeff * range) as the sim's
    UsblModel reports it, to the centimetre (the figure the docs quote: 0.15 m at 5 m)."""
    kr = float(spec.extra.get('range_coeff', 0.0)) * range_m
    return tuple(round(math.hypot(s, kr), 2) for s in spec.sigma)


def field_sensors(specs: Dict[str, SensorSpec] = FIELD_SPECS) -> Dict[str, SensorFigure]:
    """EKF channel -> the truth's figure for it, from a rov_sim spec set (the `field` profile)."""
    u, v, d, c = specs['usbl'], specs['dvl'], specs['depth'], specs['compass']
    return {
        USBL: SensorFigure(USBL, _every(u), _usbl_sigma(u, USBL_NOMINAL_RANGE_M), 'usbl', 'm'),
        DVL: SensorFigure(DVL, _every(v), tuple(v.sigma), 'dvl', 'm/s'),
        DEPTH: SensorFigure(DEPTH, _every(d), tuple(d.sigma), 'depth', 'm'),
        COMPASS: SensorFigure(COMPASS, _every(c), tuple(c.sigma), 'compass', 'rad'),
    }


SENSORS = field_sensors()


def _isotropic(f: SensorFigure) -> float:
    if len(set(f.sigma)) != 1:
        raise ValueError(
            f'{f.sim_name}: the truth draws one sigma for all components, got {f.sigma}'
        )
    return f.sigma[0]


SIG_USBL = SENSORS[USBL].sigma  # (N, E, D)
SIG_DVL = _isotropic(SENSORS[DVL])
SIG_DEPTH = _isotropic(SENSORS[DEPTH])
SIG_HDG = _isotropic(SENSORS[COMPASS])
#: the truth's DVL bias: the sim's `field` profile (random walk per component, m/s/sqrt(s);
#: initial sigma per component, m/s)
DVL_BIAS_RW = np.asarray(FIELD_SPECS['dvl'].bias_rw or (0.0,) * 3, dtype=float)
DVL_BIAS_SIGMA0 = np.asarray(FIELD_SPECS['dvl'].bias_sigma0 or (0.0,) * 3, dtype=float)

#: gains of the PID on the truth [N, E, D, psi]
KP = (150.0, 150.0, 300.0, 40.0)
KD = (300.0, 300.0, 600.0, 40.0)
KI = (10.0, 10.0, 20.0, 2.0)

#: horizons (s) of the equivalent white-acceleration density of the truth
Q_HORIZONS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


def schedule(duration, psi0):
    """Waypoints (t_start, N, E, D, psi): station, box manoeuvre with a turn through 180."""
    p = math.pi
    wps = [(0.0, 0.0, 0.0, 5.0, psi0)]
    box = [
        (3.0, 0.0, psi0),
        (3.0, 3.0, wrap(psi0 + p / 2)),
        (-3.0, 3.0, wrap(psi0 + p)),
        (-3.0, -3.0, wrap(psi0 + 1.5 * p)),
        (0.0, 0.0, psi0),
    ]
    t = 30.0
    for n, e, ps in box:
        wps.append((t, n, e, 5.0 + (0.5 if len(wps) % 2 else 0.0), ps))
        t += 18.0
    return wps


class Reference:
    """Rate-limited reference towards the active waypoint (0.25 m/s, 0.15 rad/s)."""

    def __init__(self, wps):
        self.wps = wps
        self.p = np.array(wps[0][1:4], dtype=float)
        self.psi = wps[0][4]
        self.v = np.zeros(3)
        self.r = 0.0

    def step(self, t, dt):
        wp = [w for w in self.wps if w[0] <= t][-1]
        tgt = np.array(wp[1:4])
        d = tgt - self.p
        dist = np.linalg.norm(d)
        vmax = 0.25
        v_des = d / dist * min(vmax, dist / 2.0) if dist > 1e-6 else np.zeros(3)
        dv = np.clip(v_des - self.v, -0.05 * dt, 0.05 * dt)  # 0.05 m/s^2 accel limit
        self.v = self.v + dv
        self.p = self.p + self.v * dt
        de = wrap(wp[4] - self.psi)
        r_des = math.copysign(min(0.15, abs(de) / 2.0), de)
        self.r += float(np.clip(r_des - self.r, -0.05 * dt, 0.05 * dt))
        self.psi = wrap(self.psi + self.r * dt)


class TruthPid:
    """PID on the true state towards the reference: NED force (feed-forward of the reference
    velocity in the D term), heave with the restoring force g_z, yaw; body wrench -> normalized
    thruster commands through the pseudo-inverse of B, clipped to [-1, 1]."""

    def __init__(self, veh, dt=DT):
        self.veh = veh
        self.dt = dt
        self.Bp = np.linalg.pinv(veh.B)
        self.Kp, self.Kd, self.Ki = np.array(KP), np.array(KD), np.array(KI)
        self.integ = np.zeros(4)

    def command(self, ref: Reference, eta, nu):
        Kp, Kd, Ki = self.Kp, self.Kd, self.Ki
        c, s = math.cos(eta[3]), math.sin(eta[3])
        R = np.array([[c, -s], [s, c]])
        e_ned = ref.p[:2] - eta[:2]
        v_ned = R @ nu[:2]
        e4 = np.array([e_ned[0], e_ned[1], ref.p[2] - eta[2], wrap(ref.psi - eta[3])])
        self.integ += e4 * self.dt
        integ = self.integ
        f_ned = Kp[:2] * e_ned + Kd[:2] * (ref.v[:2] - v_ned) + Ki[:2] * integ[:2]
        tau = np.zeros(4)
        tau[:2] = R.T @ f_ned
        tau[2] = Kp[2] * e4[2] + Kd[2] * (ref.v[2] - nu[2]) + Ki[2] * integ[2] + self.veh.g[2]
        tau[3] = Kp[3] * e4[3] + Kd[3] * (ref.r - nu[3]) + Ki[3] * integ[3]
        return np.clip(self.veh.thrust_to_normalized(self.Bp @ tau), -1.0, 1.0)


def simulate(seed, duration, model_error, dvl_bias_sigma0=None):
    """One truth run. The truth vector (every 0.5 s): eta (4), nu (4), the NED current force
    (2), the DVL bias on u and v (2)."""
    rng = np.random.default_rng([seed, 7])
    brng = np.random.default_rng([seed, 11])
    s0 = DVL_BIAS_SIGMA0 if dvl_bias_sigma0 is None else np.full(3, float(dvl_bias_sigma0))
    bias = s0 * brng.standard_normal(3)
    veh = load_vehicle()
    if model_error > 0:  # the truth differs from the filter's file
        for k in ('M_RB', 'M_A', 'D_l', 'D_n'):
            setattr(veh, k, getattr(veh, k) * (1.0 + model_error * rng.standard_normal(4)))
    tc_mag, tc_dir = rng.uniform(20.0, 60.0), rng.uniform(-math.pi, math.pi)
    tau_c = (tc_mag * math.cos(tc_dir), tc_mag * math.sin(tc_dir))
    psi0 = wrap(math.radians(160.0) + rng.uniform(-0.3, 0.3))
    plant = Paper4DofPlant(
        veh, tau_c_ned=(tau_c[0], tau_c[1], 0.0, 0.0), eta0=(0.0, 0.0, 5.0, psi0)
    )
    pid = TruthPid(veh)
    ref = Reference(schedule(duration, psi0))
    srng = {s: np.random.default_rng([seed, i]) for i, s in enumerate((USBL, DVL, DEPTH, COMPASS))}
    every = {s: f.every for s, f in SENSORS.items()}
    n = int(round(duration / DT))
    meas, inputs, truth = [], [], []
    acc = []
    for k in range(n + 1):
        t = k * DT
        eta, nu = plant.eta, plant.nu
        if k % every[USBL] == 0:
            z = eta[:3] + srng[USBL].standard_normal(3) * SIG_USBL
            meas.append((t, USBL, z, np.diag(np.square(SIG_USBL))))
        if k % every[DVL] == 0:
            if k > 0:
                bias = bias + DVL_BIAS_RW * math.sqrt(every[DVL] * DT) * brng.standard_normal(3)
            meas.append(
                (
                    t,
                    DVL,
                    nu[:3] + bias + srng[DVL].standard_normal(3) * SIG_DVL,
                    np.eye(3) * SIG_DVL**2,
                )
            )
        if k % every[DEPTH] == 0:
            meas.append(
                (
                    t,
                    DEPTH,
                    np.array([eta[2] + srng[DEPTH].standard_normal() * SIG_DEPTH]),
                    np.array([[SIG_DEPTH**2]]),
                )
            )
        if k % every[COMPASS] == 0:
            meas.append(
                (
                    t,
                    COMPASS,
                    np.array([wrap(eta[3] + srng[COMPASS].standard_normal() * SIG_HDG)]),
                    np.array([[SIG_HDG**2]]),
                )
            )
        if k % EVAL_EVERY == 0:
            truth.append((t, np.concatenate([eta, nu, tau_c, bias[:2]])))
        if k == n:
            break
        ref.step(t, DT)
        plant.step(DT, pid.command(ref, eta, nu))
        inputs.append((t, plant.tau))
        acc.append(plant.nu_dot)
    acc = np.array(acc)
    return dict(
        meas=meas,
        inputs=inputs,
        truth=truth,
        tau_c=tau_c,
        acc_rms=np.sqrt(np.mean(acc**2, axis=0)).tolist(),
        acc_max=np.max(np.abs(acc), axis=0).tolist(),
    )


def velocity_increments(sim, settle):
    """Sum of squared truth velocity increments over each horizon T and their count (u v w r),
    from `settle` on: the equivalent white-noise density at T is sqrt(E[dv_T^2] / T), the
    process noise that makes a white-acceleration model's velocity spread match the truth's
    over T."""
    t = np.array([x[0] for x in sim['truth']])
    V = np.array([x[1][4:8] for x in sim['truth']])
    V = V[t >= settle]
    out = []
    for T in Q_HORIZONS:
        k = int(round(T / (EVAL_EVERY * DT)))
        d = V[k:] - V[:-k]
        out.append(((d**2).sum(axis=0).tolist(), int(d.shape[0])))
    return out


def sensors_section():
    """The truth's sensor figures for the report (rates in Hz, sigma in the measurement's unit;
    the DVL bias figures are the run's, in the report's ``truth`` section)."""
    return {
        f.sim_name: dict(channel=ch, rate_hz=f.rate_hz, sigma=list(f.sigma), unit=f.unit)
        for ch, f in SENSORS.items()
    }
