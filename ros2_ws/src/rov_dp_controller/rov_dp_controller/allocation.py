"""Thrust allocation: tau = B f (Ohrem et al. 2022, Appendix A), as a swappable strategy.

Two strategies implement :class:`Allocator` (``allocate(tau) -> AllocationResult``):

* :class:`PseudoInverseAllocator` (``'pseudo-inverse'``): f = pinv(B) tau (minimum-norm, exact
  when unsaturated); when a thruster would exceed its asymmetric limit (f_min < 0 < f_max) the
  WHOLE thrust vector is scaled by one common factor so the achieved wrench keeps the direction
  of the commanded one.
* :class:`BoundedLsqAllocator` (``'bounded-lsq'``): the exact lexicographic (hierarchical)
  bounded weighted least-squares allocation

      level 1:   e_1* = min ||W_1 (B_1 f - tau_1)||          s.t. f_min <= f <= f_max
      level 2:   e_2* = min ||W_2 (B_2 f - tau_2)||          s.t. level 1 kept, bounds
      ...
      last:      f*   = argmin ||f||                          s.t. all levels kept, bounds

  where level k holds the DOFs with ``priority == k`` (1 = first) and W_k their weights. The last
  level is the minimum-norm regularisation of the thrust null space (4 DOFs, 6 thrusters).
  pinv(B) tau is returned at once when it is within the limits (then it is exact); otherwise the
  exact optimum comes from enumerating the 3^n active sets, each an affine map of tau
  precomputed at construction (why this is exact: docs/theory.md, section 10).

The normalized command u in [-1, 1] maps to thrust through each thruster's forward / reverse
limit (linear, as ``vehicle.normalized_to_thrust``) or through a monotone piecewise-linear
:class:`ThrustCurve` read from the optional ``thrust_curve`` entry of a thruster in the vehicle
file (see :func:`load_thrust_curves`).

:class:`AllocationPipeline` is the node's whole wrench path without ROS: validate (NaN / inf /
out of bounds -> zero and a reason) -> allocate -> normalize -> slew limit on the stamps ->
achieved wrench of the slewed commands; the enable gate and the DP-disable reset zero the output
and reset the slew state.

Thruster health (``thrusters/health``): :meth:`AllocationPipeline.set_health` swaps in a
:class:`DegradedAllocator` over the healthy allocator: the same strategy, priorities and weights
over the thrusters left, in delivered thrust (effort times each limit), with a stuck thruster's
known force subtracted from the demand; dead and stuck thrusters get command 0 (not slewed).
All healthy again: the healthy allocator itself (bit-identical results).

Pure module: numpy and PyYAML only.
"""

import itertools
import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from rov_dp_controller.slew import RateLimiter, _slew
from rov_msgs_py.jit import njit

DOF_NAMES = ('X', 'Y', 'Z', 'N')
# Scale between consecutive priority levels in the scalar priority-weighted error norm
# (:meth:`Allocator.weighted_error`): the lexicographic optimum is the limit of its minimiser.
LEVEL_GAIN = 1.0e3


@dataclass
class AllocationResult:
    f: np.ndarray  # (n,) thrust after saturation (N)
    f_unsaturated: np.ndarray  # (n,) pinv(B) tau
    scale: float  # common scale factor in (0, 1] (1 for bounded-lsq)
    saturated: bool  # the unconstrained solution was outside the limits
    tau_achieved: np.ndarray  # (m,) B f


# the per-frame element-wise steps, compiled (the same operations element by element as the
# numpy expressions they stand for, NaN included)
@njit
def _linear_to_thrust(u, f_min, f_max):
    """np.where(u >= 0, u f_max, -u f_min) of np.clip(u, -1, 1)."""
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        x = u[i]
        if x < -1.0:
            x = -1.0
        elif x > 1.0:
            x = 1.0
        out[i] = x * f_max[i] if x >= 0.0 else -x * f_min[i]
    return out


@njit
def _linear_to_normalized(f, f_min, f_max):
    """np.clip(np.where(f >= 0, f / f_max, -f / f_min), -1, 1)."""
    out = np.empty(f.shape[0])
    for i in range(f.shape[0]):
        x = f[i]
        y = x / f_max[i] if x >= 0.0 else -x / f_min[i]
        if y < -1.0:
            y = -1.0
        elif y > 1.0:
            y = 1.0
        out[i] = y
    return out


@njit
def _within(f, lo, hi) -> bool:
    """np.all(f <= hi) and np.all(f >= lo)."""
    for i in range(f.shape[0]):
        if not (f[i] <= hi[i] and f[i] >= lo[i]):
            return False
    return True


@njit
def _wrench_ok(tau, mw) -> bool:
    """validate_wrench(tau, mw) is None: every component finite, none |tau_i| > mw_i."""
    for i in range(tau.shape[0]):
        if not math.isfinite(tau[i]) or abs(tau[i]) > mw[i]:
            return False
    return True


def _vec(a, n: int) -> bool:
    """a is a float64 (n,) ndarray (what the compiled steps take)."""
    return type(a) is np.ndarray and a.dtype == np.float64 and a.shape == (n,)


def warm_up():
    """Compile (or load from numba's cache) the compiled steps now (a node starting up)."""
    z = np.zeros(2)
    _linear_to_thrust(z, z - 1.0, z + 1.0)
    _linear_to_normalized(z, z - 1.0, z + 1.0)
    _within(z, z - 1.0, z + 1.0)
    _wrench_ok(z, z + 1.0)
    _slew(z, z, 1.0)


class ThrustCurve:
    """Monotone piecewise-linear map u in [-1, 1] <-> thrust f per thruster.

    ``u_pts``/``f_pts``: (n, k) increasing breakpoints with u from -1 to 1 and f(0) = 0. The
    default (``linear``) is [-1, 0, 1] -> [f_min, 0, f_max], identical to
    ``vehicle.normalized_to_thrust``.
    """

    def __init__(self, u_pts, f_pts):
        self.u_pts = [np.asarray(u, dtype=float) for u in u_pts]
        self.f_pts = [np.asarray(f, dtype=float) for f in f_pts]
        for u, f in zip(self.u_pts, self.f_pts):
            if (
                u.shape != f.shape
                or u.size < 2
                or np.any(np.diff(u) <= 0)
                or np.any(np.diff(f) <= 0)
                or abs(u[0] + 1) > 1e-9
                or abs(u[-1] - 1) > 1e-9
                or abs(np.interp(0.0, u, f)) > 1e-9 * max(1.0, np.abs(f).max())
            ):
                raise ValueError(
                    'thrust curve: u from -1 to 1 and thrust strictly increasing, f(0) = 0'
                )
        self.f_min = np.array([f[0] for f in self.f_pts])
        self.f_max = np.array([f[-1] for f in self.f_pts])
        self.is_linear = all(u.size == 3 and abs(u[1]) < 1e-12 for u in self.u_pts)

    @classmethod
    def linear(cls, f_min, f_max):
        return cls([[-1.0, 0.0, 1.0]] * len(f_min), [[lo, 0.0, hi] for lo, hi in zip(f_min, f_max)])

    def to_thrust(self, u) -> np.ndarray:
        n = self.f_max.shape[0]
        if self.is_linear and _vec(u, n):
            return _linear_to_thrust(u, self.f_min, self.f_max)
        u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
        if self.is_linear:
            return np.where(u >= 0.0, u * self.f_max, -u * self.f_min)
        return np.array([np.interp(x, up, fp) for x, up, fp in zip(u, self.u_pts, self.f_pts)])

    def to_normalized(self, f) -> np.ndarray:
        n = self.f_max.shape[0]
        if self.is_linear and _vec(f, n):
            return _linear_to_normalized(f, self.f_min, self.f_max)
        f = np.asarray(f, dtype=float)
        if self.is_linear:
            return np.clip(np.where(f >= 0.0, f / self.f_max, -f / self.f_min), -1.0, 1.0)
        return np.array([np.interp(x, fp, up) for x, up, fp in zip(f, self.u_pts, self.f_pts)])


class VehicleCurve:
    """Thrust curve of the vehicle description's 6-DOF thruster model (deadband, then
    a u' + (1 - a) u'|u'|): any object with ``thrust_curve(u, f_max, f_min)`` and
    ``thrust_curve_inverse(f, f_max, f_min)`` (``vehicle.six_dof``)."""

    is_linear = False

    def __init__(self, model, f_min, f_max):
        self.model = model
        self.f_min = np.asarray(f_min, dtype=float)
        self.f_max = np.asarray(f_max, dtype=float)

    def to_thrust(self, u) -> np.ndarray:
        return np.asarray(self.model.thrust_curve(u, self.f_max, self.f_min), dtype=float)

    def to_normalized(self, f) -> np.ndarray:
        return np.clip(self.model.thrust_curve_inverse(f, self.f_max, self.f_min), -1.0, 1.0)


def make_thrust_curve(kind: str, vehicle, path: Optional[str] = None):
    """'linear': through each thruster's forward / reverse limit (vehicle.normalized_to_thrust);
    'vehicle': the per-thruster ``thrust_curve`` tables of the vehicle file if it has any, else
    the 6-DOF thruster model of the vehicle description (``vehicle.six_dof``) if it has one, else
    linear."""
    if kind == 'linear':
        return ThrustCurve.linear(vehicle.f_min, vehicle.f_max)
    if kind != 'vehicle':
        raise ValueError(f'unknown thrust curve "{kind}"')
    tab = load_thrust_curves(path, vehicle.f_min, vehicle.f_max)
    if not tab.is_linear:
        return tab
    model = getattr(vehicle, 'six_dof', None)
    if (
        model is not None
        and hasattr(model, 'thrust_curve')
        and hasattr(model, 'thrust_curve_inverse')
    ):
        return VehicleCurve(model, vehicle.f_min, vehicle.f_max)
    return tab


def load_thrust_curves(path: Optional[str], f_min, f_max) -> ThrustCurve:
    """Thrust curves from the vehicle file, read defensively.

    A thruster entry may carry ``thrust_curve: {u: [...], thrust_n: [...]}`` (increasing, u from
    -1 to 1, thrust 0 at u = 0). A thruster without one (or a file without any) uses the linear
    map through its forward / reverse limit. The end points of a curve must equal the thruster's
    limits (``max_forward_n`` / ``-max_reverse_n``), else ValueError.
    """
    lin = ThrustCurve.linear(f_min, f_max)
    if not path:
        return lin
    import yaml

    with open(path) as fh:
        d = yaml.safe_load(fh) or {}
    th = d.get('thrusters') or []
    if not any(isinstance(t, dict) and t.get('thrust_curve') for t in th):
        return lin
    us, fs = [], []
    for i, t in enumerate(th):
        tc = t.get('thrust_curve') if isinstance(t, dict) else None
        if tc:
            u, f = list(map(float, tc['u'])), list(map(float, tc['thrust_n']))
            if abs(f[0] - f_min[i]) > 1e-6 or abs(f[-1] - f_max[i]) > 1e-6:
                raise ValueError(
                    f'thrust curve of thruster {i + 1}: end points must be the '
                    f'limits {f_min[i]} / {f_max[i]} N'
                )
        else:
            u, f = [-1.0, 0.0, 1.0], [f_min[i], 0.0, f_max[i]]
        us.append(u)
        fs.append(f)
    return ThrustCurve(us, fs)


class Allocator:
    """Strategy interface: wrench (m) -> thrust (n) within [f_min, f_max]."""

    def __init__(self, B, f_min, f_max, priority=None, weights=None, curve=None):
        self.B = np.asarray(B, dtype=float)
        m, n = self.B.shape
        self.f_min = np.asarray(f_min, dtype=float).reshape(n)
        self.f_max = np.asarray(f_max, dtype=float).reshape(n)
        if np.any(self.f_max <= 0) or np.any(self.f_min >= 0):
            raise ValueError('thruster limits must satisfy f_min < 0 < f_max')
        self.priority = (
            np.ones(m, dtype=int)
            if priority is None
            else np.asarray(priority, dtype=int).reshape(m)
        )
        self.weights = (
            np.ones(m) if weights is None else np.asarray(weights, dtype=float).reshape(m)
        )
        if np.any(self.priority < 1) or np.any(~(self.weights > 0)):
            raise ValueError('priorities must be >= 1 and weights > 0')
        self.levels = [np.flatnonzero(self.priority == p) for p in np.unique(self.priority)]
        # scalar priority-weighted norm: level k (0 = first) scaled by LEVEL_GAIN^(L-1-k)
        scale = np.empty(m)
        for k, idx in enumerate(self.levels):
            scale[idx] = LEVEL_GAIN ** (len(self.levels) - 1 - k)
        self.norm_weights = self.weights * scale
        self.curve = curve if curve is not None else ThrustCurve.linear(self.f_min, self.f_max)
        self.B_pinv = np.linalg.pinv(self.B)

    @property
    def n(self) -> int:
        return self.B.shape[1]

    def allocate(self, tau) -> AllocationResult:
        raise NotImplementedError

    def achieved(self, f) -> np.ndarray:
        """tau = B f."""
        return self.B @ np.asarray(f, dtype=float)

    def normalize(self, f) -> np.ndarray:
        """Thrust -> normalized command u in [-1, 1] (forward/reverse limit or thrust curve)."""
        return self.curve.to_normalized(f)

    def denormalize(self, u) -> np.ndarray:
        """Normalized command -> thrust (inverse of normalize)."""
        return self.curve.to_thrust(u)

    def level_errors(self, tau, f) -> np.ndarray:
        """||W_k (B_k f - tau_k)|| for each priority level k (first level first)."""
        e = self.weights * (self.B @ np.asarray(f, dtype=float) - np.asarray(tau, dtype=float))
        return np.array([np.linalg.norm(e[idx]) for idx in self.levels])

    def weighted_error(self, tau, f) -> float:
        """The allocator's scalar priority-weighted wrench error norm ||diag(w_j s_j) (B f - tau)||,
        s_j = LEVEL_GAIN^(levels after the DOF's level)."""
        return float(
            np.linalg.norm(
                self.norm_weights
                * (self.B @ np.asarray(f, dtype=float) - np.asarray(tau, dtype=float))
            )
        )


def common_scale(f, f_min, f_max) -> float:
    """Largest s in (0, 1] with f_min <= s f <= f_max (direction-keeping saturation)."""
    f = np.asarray(f, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        r = np.where(f > f_max, f_max / f, np.where(f < f_min, f_min / f, 1.0))
    return float(min(1.0, r.min()))


class PseudoInverseAllocator(Allocator):
    def allocate(self, tau) -> AllocationResult:
        tau = np.asarray(tau, dtype=float).reshape(self.B.shape[0])
        f0 = self.B_pinv @ tau  # f = B^+ tau
        s = common_scale(f0, self.f_min, self.f_max)
        f = f0 * s
        return AllocationResult(
            f=f, f_unsaturated=f0, scale=s, saturated=s < 1.0, tau_achieved=self.B @ f
        )


def _hierarchical_map(Bf, rows_w):
    """Linear map K (nF x m) of the hierarchical least-squares solution on free variables:
    x = K r solves level by level min ||W_k (B_k x - r_k)|| then min ||x||, no bounds.
    ``rows_w``: list of (row indices, weights) per level."""
    m, nF = Bf.shape
    K = np.zeros((nF, m))
    P = np.eye(nF)
    for ix, w in rows_w:
        M = w[:, None] * Bf[ix]  # W_k B_k
        Mp = np.linalg.pinv(M @ P, rcond=1e-10)
        # x <- x + Mp (W_k r_k - M x)
        Sel = np.zeros((len(ix), m))
        Sel[np.arange(len(ix)), ix] = w
        K = K + Mp @ (Sel - M @ K)
        P = P - Mp @ (M @ P)
    K = K - P @ K  # min-norm in the remaining null space
    return K


def _blocks(B, tol=1e-12):
    """Independent sub-problems: connected components of the DOF-thruster incidence of B
    (e.g. heave on the vertical thrusters, surge/sway/yaw on the horizontal ones)."""
    m, n = B.shape
    nz = np.abs(B) > tol * np.abs(B).max()
    col_block = -np.ones(n, dtype=int)
    blocks = []
    for j0 in range(n):
        if col_block[j0] >= 0:
            continue
        cols, rows, todo = {j0}, set(), [j0]
        while todo:
            j = todo.pop()
            for i in np.flatnonzero(nz[:, j]):
                if i not in rows:
                    rows.add(i)
                    for j2 in np.flatnonzero(nz[i]):
                        if j2 not in cols:
                            cols.add(j2)
                            todo.append(j2)
        for j in cols:
            col_block[j] = len(blocks)
        blocks.append((np.array(sorted(rows), dtype=int), np.array(sorted(cols), dtype=int)))
    return blocks


class _EnumBlock:
    """One independent block: all 3^nb active-set candidates, precomputed as affine maps."""

    def __init__(self, B, f_min, f_max, weights, priority, rows, cols):
        self.rows, self.cols = rows, cols
        Bb = B[np.ix_(rows, cols)]
        lo, hi = f_min[cols], f_max[cols]
        w = weights[rows]
        pr = priority[rows]
        m, n = Bb.shape
        lv = [np.flatnonzero(pr == p) for p in np.unique(pr)]
        rows_w = [(ix, w[ix]) for ix in lv]
        G, h = [], []
        for states in itertools.product((0, -1, 1), repeat=n):
            s = np.array(states)
            free = s == 0
            c = np.where(s < 0, lo, np.where(s > 0, hi, 0.0))
            Gs = np.zeros((n, m))
            if free.any():
                Gs[free] = _hierarchical_map(Bb[:, free], rows_w)
            G.append(Gs)  # f = c + E K (tau - B c)
            h.append(c - Gs @ (Bb @ c))
        G, h = np.array(G), np.array(h)  # (S, n, m), (S, n)
        self.S, self.n, self.m = G.shape
        self.G2 = G.reshape(-1, m)
        self.h = h
        EG = np.einsum('ij,sjk->sik', Bb, G) - np.eye(m)  # B f - tau = EG tau + Eh
        self.EG2 = EG.reshape(-1, m)
        self.Eh = h @ Bb.T
        self.lvl_masks = [np.isin(np.arange(m), ix) for ix in lv]
        self.w2 = w**2
        span = np.maximum(hi, -lo)
        self.lo, self.hi = lo - 1e-9 * span, hi + 1e-9 * span
        self.f_lo, self.f_hi = lo, hi
        self.wscale = float(np.abs(w[:, None] * Bb).sum(axis=1).max() * span.max())
        self.w = w

    def solve(self, tau_b) -> np.ndarray:
        F = (self.G2 @ tau_b).reshape(self.S, self.n) + self.h  # every candidate
        ok = np.flatnonzero(((F >= self.lo) & (F <= self.hi)).all(axis=1))
        E = (self.EG2 @ tau_b).reshape(self.S, self.m)[ok] + self.Eh[ok]
        E2 = E * E * self.w2
        tol = 1e-10 * (self.wscale + float(np.abs(self.w * tau_b).max()))
        for mask in self.lvl_masks:  # lexicographic
            if ok.size == 1:
                break
            c = np.sqrt(E2[:, mask].sum(axis=1))
            keep = c <= c.min() + tol
            ok, E2 = ok[keep], E2[keep]
        if ok.size > 1:
            Fk = F[ok]
            k = ok[np.argmin((Fk * Fk).sum(axis=1))]  # minimum norm
        else:
            k = ok[0]
        return np.clip(F[k], self.f_lo, self.f_hi)


class BoundedLsqAllocator(Allocator):
    """Exact lexicographic bounded weighted least squares (see module docstring).

    B is split into independent blocks (connected DOF-thruster components: here heave on
    thrusters 5-6 and surge/sway/yaw on 1-4, 9 + 81 candidates instead of 729); each block is
    solved by exact candidate enumeration. The blocks share no DOF and no thruster, so the
    per-block lexicographic optima form the joint one.
    """

    def __init__(self, B, f_min, f_max, priority=None, weights=None, curve=None):
        super().__init__(B, f_min, f_max, priority, weights, curve)
        self.blocks = []
        for rows, cols in _blocks(self.B):
            if len(cols) > 9:
                raise ValueError(
                    'bounded-lsq enumerates 3^n active sets: at most 9 thrusters '
                    'per independent block'
                )
            if len(rows) == 0:
                continue  # thrusters that act on no DOF: 0
            self.blocks.append(
                _EnumBlock(self.B, self.f_min, self.f_max, self.weights, self.priority, rows, cols)
            )

    def allocate(self, tau) -> AllocationResult:
        tau = np.asarray(tau, dtype=float).reshape(self.B.shape[0])
        f0 = self.B_pinv @ tau
        if _within(f0, self.f_min, self.f_max):  # fast path: exact
            return AllocationResult(
                f=f0, f_unsaturated=f0, scale=1.0, saturated=False, tau_achieved=self.B @ f0
            )
        f = np.zeros(self.n)
        for b in self.blocks:
            fb = f0[b.cols]
            if np.all(fb <= b.f_hi) and np.all(fb >= b.f_lo):
                f[b.cols] = fb  # this block is feasible as it is
            else:
                f[b.cols] = b.solve(tau[b.rows])
        return AllocationResult(
            f=f, f_unsaturated=f0, scale=1.0, saturated=True, tau_achieved=self.B @ f
        )


ALLOCATORS = {'pseudo-inverse': PseudoInverseAllocator, 'bounded-lsq': BoundedLsqAllocator}

#: an available fraction below this counts as no thrust at all (the thruster is left out)
HEALTH_MIN_EFFORT = 1.0e-3


def validate_health(effort, stuck=None, n: int = 6) -> Optional[str]:
    """None if (effort, stuck) is a usable thruster health, else the reason."""
    e = np.asarray(effort, dtype=float).reshape(-1)
    if e.shape != (n,):
        return f'thruster health needs {n} efforts, got {e.size}'
    if not np.all(np.isfinite(e)) or np.any(e < 0.0) or np.any(e > 1.0):
        return f'thruster health effort must be finite in [0, 1], got {e}'
    if stuck is not None:
        p = np.asarray(stuck, dtype=float).reshape(-1)
        if p.shape != (n,) or not np.all(np.isfinite(p)) or np.any(np.abs(p) > 1.0):
            return f'stuck commands must be {n} finite values in [-1, 1], got {p}'
        if np.any((p != 0.0) & (e >= HEALTH_MIN_EFFORT)):
            return 'a stuck command needs effort 0 on that thruster'
    return None


class DegradedAllocator(Allocator):
    """The base allocator's problem re-posed over the thrusters that are left (thrusters/health).

    Thruster i delivers e_i f_i for the commanded thrust f_i (e = the available fraction), and
    a stuck one the fixed thrust f_s,i = curve(u_s,i) whatever it is told. So the demand left
    for the healthy part is tau - B f_s, and it is allocated by the same strategy (same
    priorities, weights) over the columns with e_i > 0, in *delivered* thrust g_i = e_i f_i
    within [e_i f_min, e_i f_max]; the commands are f_i = g_i / e_i (so a half-efficiency
    thruster is commanded up to twice the thrust, never beyond its limits), 0 for a dead or
    stuck thruster. ``achieved(f)`` = B (e f + f_s) is what the degraded thrusters deliver.
    ``priority``: the DOF priorities of the degraded problem (default the base allocator's);
    they only matter when the demand is out of reach of the thrusters left.
    """

    def __init__(self, base: Allocator, effort, stuck=None, priority=None):
        n = base.n
        reason = validate_health(effort, stuck, n)
        if reason is not None:
            raise ValueError(reason)
        super().__init__(
            base.B, base.f_min, base.f_max, base.priority, base.weights, curve=base.curve
        )
        self.base = base
        e = np.asarray(effort, dtype=float).reshape(n).copy()
        self.effort = e
        self.stuck_u = np.zeros(n) if stuck is None else np.asarray(stuck, dtype=float).copy()
        avail = e >= HEALTH_MIN_EFFORT
        self.unavailable = ~avail  # dead or stuck: command 0
        self.gain = np.where(avail, e, 0.0)
        f_s = np.where(
            self.unavailable & (self.stuck_u != 0.0), base.curve.to_thrust(self.stuck_u), 0.0
        )
        self.f_stuck = np.asarray(f_s, dtype=float)
        self.tau_stuck = self.B @ self.f_stuck
        self.cols = np.flatnonzero(avail)
        self.sub = None
        if self.cols.size:
            ge = e[self.cols]
            self.sub = type(base)(
                self.B[:, self.cols],
                ge * self.f_min[self.cols],
                ge * self.f_max[self.cols],
                priority=self.priority if priority is None else priority,
                weights=self.weights,
            )

    def allocate(self, tau) -> AllocationResult:
        tau = np.asarray(tau, dtype=float).reshape(self.B.shape[0])
        f = np.zeros(self.n)
        f0 = np.zeros(self.n)
        scale, sat = 1.0, False
        if self.sub is not None:
            r = self.sub.allocate(tau - self.tau_stuck)
            ge = self.effort[self.cols]
            f[self.cols] = np.clip(r.f / ge, self.f_min[self.cols], self.f_max[self.cols])
            f0[self.cols] = r.f_unsaturated / ge
            scale, sat = r.scale, r.saturated
        return AllocationResult(
            f=f, f_unsaturated=f0, scale=scale, saturated=sat, tau_achieved=self.achieved(f)
        )

    def achieved(self, f) -> np.ndarray:
        """B (e f + f_stuck): the wrench the degraded thrusters deliver for commanded thrust f."""
        return self.B @ (self.gain * np.asarray(f, dtype=float) + self.f_stuck)

    def describe(self) -> str:
        parts = []
        for i in range(self.n):
            if self.unavailable[i] and self.stuck_u[i] != 0.0:
                parts.append(f'thruster_{i + 1} stuck at {self.stuck_u[i]:+.2f}')
            elif self.unavailable[i]:
                parts.append(f'thruster_{i + 1} dead')
            elif self.effort[i] < 1.0:
                parts.append(f'thruster_{i + 1} at {self.effort[i]:.2f}')
        return ', '.join(parts)


def make_allocator(
    name: str, B, f_min, f_max, priority=None, weights=None, curve=None
) -> Allocator:
    try:
        cls = ALLOCATORS[name]
    except KeyError:
        raise ValueError(f'unknown allocator "{name}", known: {sorted(ALLOCATORS)}') from None
    return cls(B, f_min, f_max, priority=priority, weights=weights, curve=curve)


def holding_headings(alloc: Allocator, force_ne, step_deg: float = 1.0, tol: float = 1e-6):
    """Headings (deg, ranges [lo, hi] in [-180, 180)) at which the thrusters of ``alloc`` (a
    DegradedAllocator after a thruster fault) can hold the vehicle against the horizontal NED
    force ``force_ne`` (e.g. the current's [X_N, X_E]) with zero yaw moment: the demand
    tau = [-R(psi)^T F, 0, 0] is met exactly within the limits. A lost horizontal thruster
    makes this set lopsided, so the heading decides whether station can be kept at all."""
    fn, fe = float(force_ne[0]), float(force_ne[1])
    degs = np.arange(-180.0, 180.0, float(step_deg))
    ok = []
    for d in degs:
        c, s = math.cos(math.radians(d)), math.sin(math.radians(d))
        tau = np.array([-(c * fn + s * fe), -(-s * fn + c * fe), 0.0, 0.0])
        r = alloc.allocate(tau)
        ok.append(bool(np.all(np.abs(r.tau_achieved - tau) <= tol * (1.0 + np.abs(tau).max()))))
    ranges = []
    for d, good in zip(degs, ok):
        if good and ranges and ranges[-1][1] == d - step_deg:
            ranges[-1][1] = float(d)
        elif good:
            ranges.append([float(d), float(d)])
    if len(ranges) > 1 and ranges[0][0] == degs[0] and ranges[-1][1] == degs[-1]:
        ranges[0][0] = ranges.pop()[0] - 360.0  # joined across +-180
    return [tuple(r) for r in ranges]


def least_residual_heading(alloc: Allocator, force_ne, step_deg: float = 1.0):
    """When no heading holds (``holding_headings`` empty): the heading (deg, [-180, 180)) where
    the thrusters of ``alloc`` come closest to the demand tau = [-R(psi)^T F, 0, 0], and that
    residual -> (heading, force residual N, yaw moment residual N m). The cost adds the yaw
    moment residual over the thrusters' longest yaw lever arm to the horizontal force residual:
    a moment the vehicle cannot cancel turns it away from that heading, so it weighs as much as
    the force it would take at that arm. A stuck thruster leaves headings where the residual is
    a fraction of a newton (e.g. thruster 4 stuck at +50 % in a 70 N current)."""
    fn, fe = float(force_ne[0]), float(force_ne[1])
    B = np.asarray(alloc.B, dtype=float)
    arm = float(np.max(np.abs(B[3]))) / max(float(np.max(np.hypot(B[0], B[1]))), 1e-9)
    arm = max(arm, 1e-3)
    best = None
    for d in np.arange(-180.0, 180.0, float(step_deg)):
        c, s = math.cos(math.radians(d)), math.sin(math.radians(d))
        tau = np.array([-(c * fn + s * fe), -(-s * fn + c * fe), 0.0, 0.0])
        res = alloc.allocate(tau).tau_achieved - tau
        rf, rn = float(np.hypot(res[0], res[1])), float(abs(res[3]))
        cost = rf + rn / arm
        if best is None or cost < best[0] - 1e-12:
            best = (cost, float(d), rf, rn)
    return best[1], best[2], best[3]


def validate_wrench(tau, max_wrench) -> Optional[str]:
    """None if the wrench may be allocated, else the reason it is rejected."""
    tau = np.asarray(tau, dtype=float)
    if not np.all(np.isfinite(tau)):
        return f'non-finite wrench {tau}'
    mw = np.asarray(max_wrench, dtype=float)
    if np.any(np.abs(tau) > mw):
        return f'wrench {np.array2string(tau, precision=1)} exceeds max_wrench {mw}'
    return None


class AllocationPipeline:
    """The allocator node's wrench path without ROS (the node only does I/O).

    ``step(t, tau)`` -> (u, tau_achieved, reason): reason is None, or why the output is zero
    (invalid wrench, thrusters disabled). ``zero(t)`` outputs zero and resets the slew state
    (DP disabled, watchdog, disabled gate).
    """

    def __init__(
        self,
        alloc: Allocator,
        slew_rate: float = 1.5,
        max_wrench: Sequence[float] = (2000.0, 2000.0, 2000.0, 1000.0),
        lag_time_constant_s: float = 0.0,
        degraded_priority: Optional[Sequence[int]] = None,
    ):
        self.alloc = alloc
        #: DOF priorities while a thruster is degraded (None = the allocator's own)
        self.degraded_priority = degraded_priority
        self.slew = RateLimiter(slew_rate, alloc.n)
        self.max_wrench = np.asarray(max_wrench, dtype=float)
        self.thrusters_enabled = True
        self.last: Optional[AllocationResult] = None
        #: first-order thruster lag in the achieved-wrench model (0 = thrust follows at once)
        self.lag_time_constant_s = float(lag_time_constant_s)
        self._f_lag = np.zeros(alloc.n)
        self._t_lag: Optional[float] = None
        #: the allocator of the healthy vehicle (``alloc`` is a DegradedAllocator over it while
        #: thrusters/health reports a fault)
        self.healthy_alloc = alloc

    def set_health(self, effort, stuck=None) -> str:
        """Re-allocate over the thrusters that are left (thrusters/health): the healthy
        allocator itself when every effort is 1 and nothing is stuck, else a
        :class:`DegradedAllocator` over it. ValueError (nothing changed) on a bad health.
        Returns a description ('healthy' or the faults)."""
        base = self.healthy_alloc
        reason = validate_health(effort, stuck, base.n)
        if reason is not None:
            raise ValueError(reason)
        e = np.asarray(effort, dtype=float)
        if np.all(e == 1.0) and (stuck is None or not np.any(np.asarray(stuck) != 0.0)):
            self.alloc = base
            return 'healthy'
        self.alloc = DegradedAllocator(base, e, stuck, priority=self.degraded_priority)
        return self.alloc.describe()

    def zero(self, t: Optional[float] = None):
        self.slew.reset(t)
        u = np.zeros(self.alloc.n)
        return u, self.achieved(u, t)

    def achieved(self, u, t: Optional[float] = None) -> np.ndarray:
        """B f of the thrust the thrusters deliver for the commands u: the commanded thrust, or,
        with a lag time constant T, the exact zero-order-hold response of
        T f_dot = f_cmd - f on message stamps (the 6-DOF plant's thruster model)."""
        f_cmd = self.alloc.denormalize(u)
        T = self.lag_time_constant_s
        if T <= 0.0 or t is None:
            self._f_lag, self._t_lag = f_cmd, t
            return self.alloc.achieved(f_cmd)
        if self._t_lag is None or t <= self._t_lag:
            dt = 0.0 if self._t_lag is not None else None
        else:
            dt = t - self._t_lag
        if dt is None:
            self._f_lag = np.zeros_like(f_cmd)
        elif dt > 0.0:
            a = math.exp(-dt / T)
            self._f_lag = f_cmd + (self._f_lag - f_cmd) * a
        self._t_lag = t if self._t_lag is None or t > self._t_lag else self._t_lag
        return self.alloc.achieved(self._f_lag)

    def step(self, t: float, tau, achieved: bool = True):
        """-> (u, tau_achieved, reason); ``achieved`` False: tau_achieved None when the output
        is not zero (the caller computes :meth:`achieved` itself, once)."""
        if not self.thrusters_enabled:
            return (*self.zero(), 'thrusters disabled')
        mw = self.max_wrench
        if not (_vec(tau, 4) and _vec(mw, 4) and _wrench_ok(tau, mw)):
            reason = validate_wrench(tau, mw)
            if reason is not None:
                return (*self.zero(), reason)
        self.last = self.alloc.allocate(tau)
        u = self.slew.update(t, self.alloc.normalize(self.last.f))
        off = getattr(self.alloc, 'unavailable', None)
        if off is not None and off.any():  # dead / stuck: 0 at once, not slewed down
            u[off] = 0.0
            self.slew.y[off] = 0.0
        return u, self.achieved(u, t) if achieved else None, None
