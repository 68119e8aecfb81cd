"""Fault heading: after a flagged thruster fault, turn to a heading the thrusters left can hold.

With one of the four vectored horizontal thrusters lost, the horizontal forces the other three
can make with zero yaw moment form a small lopsided set, so whether the environmental force
(the current) can be held depends on the heading (``allocation.holding_headings``). Station
first, heading second (commercial DP: weathervaning / minimum power heading): the controller
keeps the setpoint position and moves the setpoint heading into a holdable sector.

* :func:`holdable_heading`: the heading to use, given the holdable sectors: the setpoint heading
  if it lies at least ``margin_deg`` inside a sector, else the nearest heading that does (the
  sector centre if the sector is narrower than 2 margin), None if no heading holds the force
  (then ``allocation.least_residual_heading``: where the thrusters come closest).
* :func:`fault_heading`: the same from the degraded allocator and the NED force, turning the way
  the forced yaw moment turns the vehicle (:func:`forced_yaw_moment`).
* :class:`EnvironmentForceFilter`: the estimate of the horizontal environmental force in NED,
  law-agnostic: F_env ~ -R(psi) [X, Y] of the commanded wrench, averaged (cumulative mean over
  the first time constant, then a first-order low-pass) while DP holds on a healthy thruster
  set; frozen while a fault is flagged (the command is then distorted by the fault).

Pure module: numpy only (and allocation.py).
"""

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from rov_dp_controller.allocation import Allocator, holding_headings, least_residual_heading

#: default angular margin inside a holdable sector's edge (deg)
MARGIN_DEG_DEFAULT = 15.0
#: default time constant of the environmental force estimate (s)
ENV_TIME_CONSTANT_S_DEFAULT = 30.0


def wrap_deg(d: float) -> float:
    """Angle in [-180, 180) deg."""
    return (float(d) + 180.0) % 360.0 - 180.0


def holdable_heading(
    sectors: Sequence[Tuple[float, float]],
    heading_deg: float,
    margin_deg: float = MARGIN_DEG_DEFAULT,
    step_deg: float = 1.0,
    direction: int = 0,
) -> Optional[float]:
    """The heading (deg) to hold, from the holdable sectors of ``holding_headings`` (ranges
    [lo, hi], lo < hi, lo possibly below -180 for a sector across +-180; sampled every
    ``step_deg``).

    ``heading_deg`` itself (unchanged) if it lies at least ``margin_deg`` inside a sector (or a
    sector is the whole circle); else the nearest heading (on the circle) that lies
    ``margin_deg`` inside a sector, or the centre of a sector narrower than 2 ``margin_deg``,
    wrapped to [-180, 180); None if there is no sector (no heading holds the force).
    ``direction`` +1 / -1: the first such heading reached turning that way (positive: heading
    increasing) instead of the nearest, unless that is more than 180 deg away (the reference
    model turns the short way)."""
    if margin_deg < 0.0 or not math.isfinite(margin_deg):
        raise ValueError(f'margin_deg must be finite and >= 0, got {margin_deg}')
    h = float(heading_deg)
    best = None  # (distance, heading)
    best_dir = None
    for lo, hi in sectors:
        lo, hi = float(lo), float(hi)
        if hi - lo >= 360.0 - step_deg - 1e-9:
            return h  # every heading holds
        if hi - lo >= 2.0 * margin_deg:
            a, b = lo + margin_deg, hi - margin_deg
        else:
            a = b = 0.5 * (lo + hi)
        off = (h - a) % 360.0  # heading relative to the inner start, [0, 360)
        if off <= (b - a) + 1e-9:
            return h
        d_hi, d_lo = off - (b - a), 360.0 - off
        cand = (d_hi, b) if d_hi <= d_lo else (d_lo, a)
        if best is None or cand[0] < best[0] - 1e-9:
            best = cand
        if direction:
            cd = (d_lo, a) if direction > 0 else (d_hi, b)
            if best_dir is None or cd[0] < best_dir[0] - 1e-9:
                best_dir = cd
    if best is None:
        return None
    if best_dir is not None and best_dir[0] <= 180.0:
        return wrap_deg(best_dir[1])
    return wrap_deg(best[1])


def forced_yaw_moment(alloc: Allocator, force_ne, heading_deg: float) -> float:
    """The yaw moment (N m) the thrusters of ``alloc`` make when asked to hold the NED force
    ``force_ne`` with zero yaw moment at ``heading_deg``: 0 where that is feasible; elsewhere,
    with the allocator's position-before-heading priority (``degraded_dof_priority``), the
    moment that turns the vehicle whatever the controller asks (it weathervanes that way)."""
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    fn, fe = float(force_ne[0]), float(force_ne[1])
    tau = np.array([-(c * fn + s * fe), -(-s * fn + c * fe), 0.0, 0.0])
    return float(alloc.allocate(tau).tau_achieved[3])


def fault_heading(
    alloc: Allocator,
    force_ne,
    heading_deg: float,
    margin_deg: float = MARGIN_DEG_DEFAULT,
    step_deg: float = 1.0,
    sectors=None,
    best_effort: bool = False,
) -> Optional[float]:
    """The heading (deg) to hold after a fault: the setpoint heading if the thrusters of
    ``alloc`` (a DegradedAllocator) hold the horizontal NED force ``force_ne`` there with zero
    yaw moment, ``margin_deg`` inside a holdable sector (``holding_headings``); else the first
    such heading in the direction the forced yaw moment turns the vehicle at ``heading_deg``
    (:func:`forced_yaw_moment`: the vehicle gets there by itself, a turn against it is not
    possible while position comes first), the nearest one if there is no forced moment or that
    is more than 180 deg away; None if no heading holds the force, or with ``best_effort`` the
    heading of the smallest residual (``least_residual_heading``). ``sectors``: the precomputed
    ``holding_headings(alloc, force_ne, step_deg)``."""
    if sectors is None:
        sectors = holding_headings(alloc, force_ne, step_deg=step_deg)
    n = forced_yaw_moment(alloc, force_ne, heading_deg)
    scale = 1e-6 * (1.0 + float(np.hypot(force_ne[0], force_ne[1])))
    direction = 0 if abs(n) <= scale else (1 if n > 0 else -1)
    h = holdable_heading(sectors, heading_deg, margin_deg, step_deg, direction)
    if h is None and best_effort:
        h = least_residual_heading(alloc, force_ne, step_deg)[0]
    return h


def body_to_ned_force(psi: float, x: float, y: float) -> np.ndarray:
    """R(psi) [x, y]: a horizontal body-frame force in NED."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * x - s * y, s * x + c * y])


class EnvironmentForceFilter:
    """Estimate of the horizontal environmental force in NED from the commanded wrench.

    While DP holds, the commanded horizontal force balances the environment on average:
    F_env ~ -R(psi) [X, Y]. ``update(t, psi, X, Y)`` averages it with the weight dt /
    min(T, elapsed): the time-weighted mean of the samples over the first T seconds, then a
    first-order low-pass with time constant T (a fresh estimate is not biased towards 0).
    ``freeze()`` stops the updates (a thruster fault distorts the command), ``thaw()`` resumes
    them; ``pause()`` starts a new time base (DP was off) keeping the estimate. ``force`` is None
    until the first sample.
    """

    def __init__(self, time_constant_s: float = ENV_TIME_CONSTANT_S_DEFAULT, max_gap_s=0.5):
        if not time_constant_s > 0.0:
            raise ValueError('time_constant_s must be > 0')
        self.time_constant_s = float(time_constant_s)
        self.max_gap_s = float(max_gap_s)
        self.force: Optional[np.ndarray] = None
        self.elapsed = 0.0
        self.frozen = False
        self._t: Optional[float] = None

    def update(self, t: float, psi: float, x: float, y: float):
        if self.frozen:
            return
        # -body_to_ned_force(psi, x, y) and the update, component by component
        c, s = math.cos(psi), math.sin(psi)
        f0, f1 = -(c * x - s * y), -(s * x + c * y)
        if not (math.isfinite(f0) and math.isfinite(f1)):
            return
        t_prev, self._t = self._t, float(t)
        if self.force is None:
            self.force = np.array((f0, f1))
            self.elapsed = 0.0
            return
        if t_prev is None or not (0.0 < t - t_prev <= self.max_gap_s):
            return  # new time base (first sample after a pause, a gap, out of order)
        dt = t - t_prev
        self.elapsed += dt
        a = min(1.0, dt / min(self.time_constant_s, self.elapsed))
        F0, F1 = self.force.tolist()
        self.force = np.array((F0 + a * (f0 - F0), F1 + a * (f1 - F1)))

    def pause(self):
        self._t = None

    def freeze(self):
        self.frozen = True
        self._t = None

    def thaw(self):
        self.frozen = False
        self._t = None
