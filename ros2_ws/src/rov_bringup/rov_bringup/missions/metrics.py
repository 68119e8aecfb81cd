"""The mission metrics (pure: numpy arrays in, floats out), on ground truth. Each can fail:
tests/unit/test_missions_metrics.py feeds them synthetic traces on both sides of a limit."""

import math

import numpy as np


def _unit(v):
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else v * 0.0


def along(p, origin, direction) -> np.ndarray:
    """Signed distance of the N-E points p (n x 2) from origin along direction (2,)."""
    return (np.asarray(p, dtype=float)[:, :2] - np.asarray(origin, dtype=float)[:2]) @ _unit(
        direction[:2]
    )


def cross(p, a, b) -> np.ndarray:
    """Signed cross-track distance (m, + to starboard) of the N-E points p from the line a -> b."""
    d = _unit(np.asarray(b, dtype=float)[:2] - np.asarray(a, dtype=float)[:2])
    e = np.asarray(p, dtype=float)[:, :2] - np.asarray(a, dtype=float)[:2]
    return -e[:, 0] * d[1] + e[:, 1] * d[0]


def stop_and_rebound(t, p, t_release, direction, final_s=5.0):
    """After a release at t_release moving along direction: (stop distance, rebound) (m). The stop
    distance is the farthest the vehicle gets along direction from where it was at the release;
    the rebound how far it comes back from there by the end (the mean of the last final_s)."""
    t = np.asarray(t, dtype=float)
    i0 = int(np.searchsorted(t, t_release))
    s = along(p[i0:], p[i0], direction)
    far = float(np.max(s))
    end = s[t[i0:] >= t[-1] - final_s]
    return far, max(far - float(np.mean(end)), 0.0)


def max_deviation(t, x, t0, t1=None, x0=None) -> float:
    """max |x - x0| over t0 <= t <= t1 (x0: the value at t0)."""
    t = np.asarray(t, dtype=float)
    sel = (t >= t0) & (t <= (t[-1] if t1 is None else t1))
    x = np.asarray(x, dtype=float)
    ref = x[int(np.searchsorted(t, t0))] if x0 is None else x0
    return float(np.max(np.abs(x[sel] - ref)))


def heading_deviation_deg(t, psi, t0, t1=None, psi0=None) -> float:
    """max |psi - psi0| (deg, wrapped) over t0 <= t <= t1."""
    t = np.asarray(t, dtype=float)
    psi = np.asarray(psi, dtype=float)
    ref = psi[int(np.searchsorted(t, t0))] if psi0 is None else psi0
    sel = (t >= t0) & (t <= (t[-1] if t1 is None else t1))
    d = (psi[sel] - ref + math.pi) % (2.0 * math.pi) - math.pi
    return float(np.degrees(np.max(np.abs(d))))


def overshoot(t, p, point, direction, t0) -> float:
    """How far (m, >= 0) the vehicle gets past point along direction after t0."""
    t = np.asarray(t, dtype=float)
    s = along(p[t >= t0], point, direction)
    return max(float(np.max(s)), 0.0)


def settle_time(t, err, tol, t0) -> float:
    """Seconds after t0 until err stays within tol to the end (the end - t0 if it never does)."""
    t = np.asarray(t, dtype=float)
    sel = t >= t0
    tt, e = t[sel], np.asarray(err, dtype=float)[sel]
    out = np.nonzero(e > tol)[0]
    if len(out) == 0:
        return 0.0
    k = out[-1]
    return float((tt[k + 1] if k + 1 < len(tt) else tt[-1]) - t0)


def peak_speed(nu, sel=None) -> float:
    """The largest horizontal speed over ground (m/s) of the body velocities nu (n x 4)."""
    nu = np.asarray(nu, dtype=float)
    if sel is not None:
        nu = nu[sel]
    return float(np.max(np.hypot(nu[:, 0], nu[:, 1])))


def ned_velocity(eta, nu) -> np.ndarray:
    """N-E velocity (n x 2) of body velocities nu at headings eta[:, 3]."""
    c, s = np.cos(eta[:, 3]), np.sin(eta[:, 3])
    return np.c_[c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1]]


def line_following(eta, nu, a, b, speed, heading, end_margin_m=1.0):
    """On one survey line a -> b: (cross-track samples, speed-error fractions, heading errors
    (deg)); the speed error only between end_margin_m of each end (outside the ramps)."""
    xt = cross(eta, a, b)
    s = along(eta, a, np.asarray(b, dtype=float)[:2] - np.asarray(a, dtype=float)[:2])
    L = float(np.linalg.norm(np.asarray(b, dtype=float)[:2] - np.asarray(a, dtype=float)[:2]))
    cruise = (s >= end_margin_m) & (s <= L - end_margin_m)
    v = ned_velocity(eta, nu)[cruise] @ _unit(np.asarray(b, float)[:2] - np.asarray(a, float)[:2])
    herr = np.degrees((eta[:, 3] - heading + math.pi) % (2.0 * math.pi) - math.pi)
    return xt, (v - speed) / speed, herr


def rms(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x**2))) if len(x) else float('nan')


def cage_excursion(eta, inner_radius_m, max_depth_m, centre=(0.0, 0.0)) -> float:
    """How far (m, >= 0) the vehicle got beyond the allowed cylinder (radius - margin
    horizontally, depth - margin vertically)."""
    eta = np.asarray(eta, dtype=float)
    r = np.hypot(eta[:, 0] - centre[0], eta[:, 1] - centre[1])
    return max(float(np.max(r - inner_radius_m)), float(np.max(eta[:, 2] - max_depth_m)), 0.0)


def max_thrust_per_dof(B, f_min, f_max) -> np.ndarray:
    """The largest |tau_i| (N, N m) per DOF the thrusters give (each thruster within limits)."""
    B = np.asarray(B, dtype=float)
    hi = np.maximum(B * np.asarray(f_max, float), B * np.asarray(f_min, float))
    return np.sum(np.maximum(hi, 0.0), axis=1)


def thrust_steps(wt, tau, switch_times, max_thrust) -> list:
    """Per switch time ts: max over DOFs of |tau(first stamp >= ts) - tau(last stamp < ts)| /
    max_thrust (the controller's wrench step at the switch, a fraction of the thrusters' max)."""
    wt = np.asarray(wt, dtype=float)
    tau = np.asarray(tau, dtype=float)
    out = []
    for ts in switch_times:
        k = int(np.searchsorted(wt, ts - 1e-6))
        if k == 0 or k >= len(wt):
            out.append(float('nan'))
            continue
        out.append(float(np.max(np.abs(tau[k] - tau[k - 1]) / np.asarray(max_thrust, float))))
    return out
