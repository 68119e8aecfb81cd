"""The forward-looking DVL (a Water Linked A50 turned forward; pure: numpy only): 4 beam ranges
to the net by ray intersection (rov_sim.net) and the velocity relative to the net.

Geometry and noise figures: the vehicle file's ``dvl_forward:`` (rov_msgs_py.dvl_forward). Per
sample and beam i, from the beam's origin (the mount, in map_ned) along its direction:

* the true range r_i = NetCage.ray(...), ``math.inf`` when the net is beyond ``max_range_m``
  (REP 117: no return);
* ``math.nan`` (an invalid beam) when r_i < ``min_range_m``, at grazing incidence (the angle
  between the beam and the net's normal above ``max_incidence_deg``), on a random dropout
  (probability ``dropout_prob`` per beam and sample) or a beam fault (rov_sim.faults:
  ``dvlf_beam_lost:B``, ``dvlf_lost``);
* else r_i + hypot(range_sigma_m, range_sigma_frac r_i) * N(0, 1).

The velocity relative to the net is the vehicle's velocity at the mount, v_b + omega x r_mount,
in the sensor frame, plus white noise ``velocity_sigma_m_s``: the net is at rest (the current's
deformation is steady). It is valid when at least 3 beams have a return (as the A50's
``velocity_valid``). The noise is drawn from the sensor's own stream, the same number of draws
per sample whatever the beams do, so a fault does not shift the noise of later samples. The
``none`` profile: no noise and no random dropouts (the geometric ones stay).
"""

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from rov_msgs_py.dvl_forward import N_BEAMS, ForwardDvlGeometry

NS = 1_000_000_000


@dataclass
class ForwardDvlSample:
    """One sample: ``ranges`` (4; m, inf, nan), the true ``truth_ranges`` (4; inf beyond the
    maximum range, before noise and dropouts), ``velocity`` (3, the sensor frame, m/s),
    ``velocity_valid``, its 1-sigma ``velocity_sigma`` and each beam's range sigma."""

    t_ns: int
    ranges: np.ndarray
    truth_ranges: np.ndarray
    velocity: np.ndarray
    velocity_valid: bool
    velocity_sigma: float
    range_sigma: np.ndarray


class ForwardDvlModel:
    """The forward DVL on a net; call :meth:`due` / :meth:`measure` each frame."""

    def __init__(self, geom: ForwardDvlGeometry, net, rng: np.random.Generator, noisy: bool):
        self.geom = geom
        self.net = net
        self.rng = rng
        self.noisy = bool(noisy)
        self.period_ns = int(round(NS / geom.rate_hz))
        self._last_slot = -1
        self._cos_inc = math.cos(math.radians(geom.max_incidence_deg))
        self._beams_body = geom.beams_body
        self.fired = 0
        self.beam_drops = [0] * N_BEAMS  # nan beams (any reason)

    def due(self, t_ns: int) -> bool:
        """The sensor measures at frame time t_ns (the first frame of each period slot)."""
        return int(t_ns) // self.period_ns > self._last_slot

    def measure(
        self,
        t_ns: int,
        pos_ned,
        R_nb,
        v_body,
        omega_body,
        current_ne=None,
        beams_lost: Optional[Sequence[bool]] = None,
    ) -> ForwardDvlSample:
        """Measure at t_ns from the true pose (position, body -> NED rotation R_nb) and body
        velocity / angular rate. ``beams_lost``: per-beam faults (True = no return)."""
        self._last_slot = int(t_ns) // self.period_ns
        self.fired += 1
        g = self.geom
        R = np.asarray(R_nb, dtype=float)
        p = np.asarray(pos_ned, dtype=float)[:3]
        origin = p + R @ g.origin_body
        dirs = self._beams_body @ R.T
        z = self.rng.standard_normal(N_BEAMS + 3)
        u = self.rng.random(N_BEAMS)
        truth = np.empty(N_BEAMS)
        out = np.empty(N_BEAMS)
        sig = np.empty(N_BEAMS)
        for i in range(N_BEAMS):
            d = dirs[i]
            r = self.net.ray(origin, d, current_ne, g.max_range_m)
            truth[i] = r
            sig[i] = g.range_sigma(r if math.isfinite(r) else g.max_range_m)
            if math.isinf(r):
                out[i] = math.inf
                continue
            bad = r < g.min_range_m
            if not bad:
                n = self.net.normal(origin + r * d, current_ne)
                cos_inc = abs(d[0] * n[0] + d[1] * n[1] + d[2] * n[2])
                bad = cos_inc < self._cos_inc
            bad = bad or (self.noisy and u[i] < g.dropout_prob)
            bad = bad or (beams_lost is not None and bool(beams_lost[i]))
            if bad:
                out[i] = math.nan
                self.beam_drops[i] += 1
            else:
                out[i] = r + (sig[i] * z[i] if self.noisy else 0.0)
        w = np.asarray(omega_body, dtype=float)[:3]
        v = np.asarray(v_body, dtype=float)[:3] + np.cross(w, g.origin_body)
        vs = g.R_bs.T @ v
        if self.noisy:
            vs = vs + g.velocity_sigma_m_s * z[N_BEAMS:]
        valid = int(np.sum(np.isfinite(out))) >= 3
        return ForwardDvlSample(
            int(t_ns), out, truth, vs, valid, g.velocity_sigma_m_s if self.noisy else 1e-3, sig
        )
