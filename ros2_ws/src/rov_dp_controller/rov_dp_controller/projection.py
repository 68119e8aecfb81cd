"""Smooth parameter projection (Krstic, Kanellakopoulos & Kokotovic 1995, App. E) for box bounds,
per parameter (diagonal Gamma)::

    Proj(tau_i) = tau_i * (1 - s_i)   if theta_i is in the boundary layer and tau_i points outward
    Proj(tau_i) = tau_i               otherwise

with s_i = clip((theta_i - hi_i) / eps_i, 0, 1) above (or (lo_i - theta_i) / eps_i below). It
keeps theta within [lo - eps, hi + eps] and Theorem 1's V_dot bound (Lemma E.1: docs/theory.md,
section 3). Infinite bounds disable it. Pure module: numpy only.
"""

import numpy as np


def project(theta, theta_dot, lo, hi, eps):
    """Smooth projection of the update theta_dot (per element, diagonal-Gamma form)."""
    theta = np.asarray(theta, dtype=float)
    td = np.asarray(theta_dot, dtype=float).copy()
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    eps = np.maximum(np.asarray(eps, dtype=float), 1e-12)
    with np.errstate(invalid='ignore'):
        s_hi = np.clip((theta - hi) / eps, 0.0, 1.0)
        s_lo = np.clip((lo - theta) / eps, 0.0, 1.0)
    s_hi = np.where(np.isfinite(hi), s_hi, 0.0)
    s_lo = np.where(np.isfinite(lo), s_lo, 0.0)
    out_hi = td > 0.0
    out_lo = td < 0.0
    td = np.where(out_hi, td * (1.0 - s_hi), td)
    td = np.where(out_lo, td * (1.0 - s_lo), td)
    return td


def clamp_to_layer(theta, lo, hi, eps):
    """Numerical safeguard of the discrete step: keep theta within [lo - eps, hi + eps]."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    eps = np.asarray(eps, dtype=float)
    return np.minimum(np.maximum(theta, lo - eps), hi + eps)
