"""Assisted flying (pure): a stick [surge, sway, heave, yaw] in [-1, 1] sets a body-frame
velocity reference per axis; the reference pose integrates it in NED.

Each axis is in one of four states:

- ``active``: the stick is out of its deadband; the velocity goes to stick x the axis' full
  speed with a first-order approach (VELOCITY_TIME_CONSTANT_S) within the axis' acceleration
  limit, so it never steps;
- ``brake``: the stick was released (or the axis is held): the axis is captured at the vehicle,
  position and velocity as measured, and brakes on a cosine within its braking acceleration, so
  its reference stops at the braking stop point ahead of the vehicle, not behind it (the cause
  of the "bounce-back" of ArduPilot #28120: a hold on the position at release). This is the
  braking engage of reference_model.ReferenceModel.start_braking, per axis and finite in time;
- ``hold``: at rest on the stop point;
- ``free``: the reference follows the vehicle (manual flying: the law's output on that axis is
  not used, and the axis is captured from the vehicle when it is held).

Heave and yaw are NED depth and heading (4-DOF); a surge or sway capture moves the reference
along that body axis only. An optional fence(position, v_ned) -> v_ned (site.Cage.fade) scales
the stick's velocity near the net, so that the reference slows within its limits, and the
reference velocity itself, so that it never crosses the line.
"""

import math
from dataclasses import dataclass

import numpy as np

from rov_dp_controller.guidance.profile import MIN_BRAKE_S, CosineBrake
from rov_msgs_py.kinematics import wrap_angle

AXES = ('surge', 'sway', 'heave', 'yaw')
ACTIVE, BRAKE, HOLD, FREE = 'active', 'brake', 'hold', 'free'
#: time constant of the velocity's approach to the stick's (s)
VELOCITY_TIME_CONSTANT_S = 0.5


@dataclass(frozen=True)
class AssistLimits:
    """Per axis [surge, sway, heave, yaw]: the velocity at full stick (m/s, rad/s), the
    acceleration towards it, the braking acceleration of a released axis; the stick deadband."""

    velocity: tuple = (0.5, 0.5, 0.3, math.radians(20.0))
    accel: tuple = (0.2, 0.2, 0.2, math.radians(20.0))
    brake_accel: tuple = (0.3, 0.3, 0.3, math.radians(30.0))
    deadband: float = 0.05


def _rot(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


def _axis_unit(i, psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c, s]) if i == 0 else np.array([-s, c])


class AssistedReference:
    def __init__(self, limits: AssistLimits = None):
        self.limits = limits or AssistLimits()
        self.eta_d = np.zeros(4)
        self.nu_d = np.zeros(4)  # body [u, v, w, r]
        self.acc_d = np.zeros(4)
        self.state = [HOLD] * 4
        self._brake = [None] * 4  # (CosineBrake, elapsed)

    # ------------------------------------------------------------------ start
    def reset(self, eta, nu, ref=None, free=(False,) * 4):
        """Start at the reference ref (eta_d, eta_d_dot, eta_d_ddot) the law tracked (bumpless),
        or without one at the vehicle (eta, nu body); every moving axis brakes."""
        if ref is not None:
            self.eta_d = np.asarray(ref[0], dtype=float).copy()
            psi = float(self.eta_d[3])
            v = np.asarray(ref[1], dtype=float)
            self.nu_d = np.r_[_rot(psi).T @ v[:2], v[2], v[3]]
        else:
            self.eta_d = np.asarray(eta, dtype=float).copy()
            self.nu_d = np.asarray(nu, dtype=float).copy()
        self.eta_d[3] = wrap_angle(self.eta_d[3])
        self.acc_d = np.zeros(4)
        for i in range(4):
            if free[i]:
                self.state[i] = FREE
            else:
                self._start_brake(i)

    def _start_brake(self, i):
        self._brake[i] = [CosineBrake(self.nu_d[i], self.limits.brake_accel[i], MIN_BRAKE_S), 0.0]
        self.state[i] = BRAKE if self._brake[i][0].duration > 0.0 else HOLD
        if self.state[i] == HOLD:
            self.nu_d[i] = 0.0

    def _capture(self, i, eta, nu):
        """Axis i to the vehicle: position along the axis and velocity as measured."""
        if i < 2:
            u = _axis_unit(i, self.eta_d[3])
            self.eta_d[:2] += float((np.asarray(eta[:2]) - self.eta_d[:2]) @ u) * u
        elif i == 2:
            self.eta_d[2] = float(eta[2])
        else:
            self.eta_d[3] = wrap_angle(float(eta[3]))
        self.nu_d[i] = float(nu[i])

    def stop_point(self, i) -> float:
        """The distance (m or rad) axis i still covers before it rests (0 unless braking)."""
        if self.state[i] != BRAKE:
            return 0.0
        b, t = self._brake[i]
        return b.stop - b.at(t)[0]

    # ------------------------------------------------------------------ step
    def step(self, dt, stick, eta, nu, held=(False,) * 4, free=(False,) * 4, fence=None):
        """Advance by dt (s) with the stick (4, [-1, 1]); eta, nu the vehicle (NED pose, body
        velocity); held: axes whose stick is ignored (auto-depth, auto-heading); free: axes
        that follow the vehicle. -> (eta_d, eta_d_dot, eta_d_ddot) in NED."""
        lim = self.limits
        s = np.clip(np.nan_to_num(np.asarray(stick, dtype=float), nan=0.0), -1.0, 1.0)
        nu_prev = self.nu_d.copy()
        acc = np.zeros(4)
        captured = list(free)  # axes that are the vehicle's at this step's end
        on = [(not held[i]) and (not free[i]) and abs(s[i]) > lim.deadband for i in range(4)]
        target = np.zeros(4)
        for i in range(4):
            if on[i]:
                g = math.copysign((abs(s[i]) - lim.deadband) / (1.0 - lim.deadband), s[i])
                target[i] = g * lim.velocity[i]
        if fence is not None:  # slow down toward the net within the acceleration limits
            R = _rot(self.eta_d[3])
            v = fence(self.eta_d[:3], np.r_[R @ target[:2], target[2]])
            target[:3] = np.r_[R.T @ np.asarray(v[:2], dtype=float), v[2]]
        for i in range(4):
            st = self.state[i]
            if free[i]:  # captured after the integration
                self.state[i] = FREE
                continue
            if on[i]:
                if st == FREE:
                    self._capture(i, eta, nu)
                self.state[i] = ACTIVE
                a = (target[i] - self.nu_d[i]) / VELOCITY_TIME_CONSTANT_S
                a = min(max(a, -lim.accel[i]), lim.accel[i])
                if dt > 0.0:  # no overshoot of the target in one step
                    nxt = self.nu_d[i] + a * dt
                    if (nxt - target[i]) * (self.nu_d[i] - target[i]) < 0.0:
                        nxt, a = target[i], (target[i] - self.nu_d[i]) / dt
                    self.nu_d[i] = nxt
                acc[i] = a
                continue
            if st in (ACTIVE, FREE):  # released: at the vehicle now, braking from the next step
                self._capture(i, eta, nu)
                self._start_brake(i)
                captured[i] = True
                continue
            if st == BRAKE:
                b = self._brake[i]
                b[1] += dt
                _x, v, a = b[0].at(b[1])
                self.nu_d[i], acc[i] = v, a
                if b[1] >= b[0].duration:
                    self.state[i] = HOLD
                    self.nu_d[i] = 0.0
            else:
                self.nu_d[i], acc[i] = 0.0, 0.0
        # integrate the pose: yaw first, then the translation at the mean heading and velocity
        psi0 = float(self.eta_d[3])
        self.eta_d[3] = wrap_angle(psi0 + 0.5 * (nu_prev[3] + self.nu_d[3]) * dt)
        psi_m = psi0 + 0.5 * wrap_angle(float(self.eta_d[3]) - psi0)
        vb = 0.5 * (nu_prev + self.nu_d)
        v_ned = np.r_[_rot(psi_m) @ vb[:2], vb[2]]
        if fence is not None:
            v_ned = np.asarray(fence(self.eta_d[:3], v_ned), dtype=float)
        self.eta_d[:3] += v_ned * dt
        for i in range(4):
            if captured[i]:
                self._capture(i, eta, nu)
        v_now = np.r_[_rot(self.eta_d[3]) @ self.nu_d[:2], self.nu_d[2]]
        if fence is not None and not any(free[:3]):
            v_now = np.asarray(fence(self.eta_d[:3], v_now), dtype=float)
        self.acc_d = acc
        R = _rot(self.eta_d[3])
        r = self.nu_d[3]
        a_ned = R @ acc[:2] + r * (np.array([[0.0, -1.0], [1.0, 0.0]]) @ R @ self.nu_d[:2])
        return (
            self.eta_d.copy(),
            np.r_[v_now, self.nu_d[3]],
            np.r_[a_ned, acc[2], acc[3]],
        )
