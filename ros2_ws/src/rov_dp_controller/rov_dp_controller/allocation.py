"""Thrust allocation: tau = B f (Ohrem et al. 2022, Appendix A), as a swappable strategy.

:class:`PseudoInverseAllocator` solves f = pinv(B) tau (minimum-norm, exact for the 4 controlled
DOFs when unsaturated) and, when a thruster would exceed its asymmetric limit (f_min < 0 < f_max),
scales the WHOLE thrust vector by one common factor so that the achieved wrench keeps the direction
of the commanded one. A bounded least-squares strategy can implement the same :class:`Allocator`
interface later.

Pure module: numpy only.
"""
from dataclasses import dataclass

import numpy as np


@dataclass
class AllocationResult:
    f: np.ndarray             # (n,) thrust after saturation (N)
    f_unsaturated: np.ndarray
    scale: float              # common scale factor in (0, 1]
    saturated: bool
    tau_achieved: np.ndarray  # (4,) B f


class Allocator:
    """Strategy interface: wrench (4) -> thrust (n) within [f_min, f_max]."""

    def __init__(self, B, f_min, f_max):
        self.B = np.asarray(B, dtype=float)
        self.f_min = np.asarray(f_min, dtype=float).reshape(self.B.shape[1])
        self.f_max = np.asarray(f_max, dtype=float).reshape(self.B.shape[1])
        if np.any(self.f_max <= 0) or np.any(self.f_min >= 0):
            raise ValueError('thruster limits must satisfy f_min < 0 < f_max')

    @property
    def n(self) -> int:
        return self.B.shape[1]

    def allocate(self, tau) -> AllocationResult:
        raise NotImplementedError

    def achieved(self, f) -> np.ndarray:
        """tau = B f."""
        return self.B @ np.asarray(f, dtype=float)

    def normalize(self, f) -> np.ndarray:
        """Thrust -> normalized command u in [-1, 1] (asymmetric; as vehicle.thrust_to_normalized)."""
        f = np.asarray(f, dtype=float)
        return np.clip(np.where(f >= 0.0, f / self.f_max, -f / self.f_min), -1.0, 1.0)

    def denormalize(self, u) -> np.ndarray:
        """Normalized command -> thrust (as vehicle.normalized_to_thrust)."""
        u = np.asarray(u, dtype=float)
        return np.where(u >= 0.0, u * self.f_max, -u * self.f_min)


def common_scale(f, f_min, f_max) -> float:
    """Largest s in (0, 1] with f_min <= s f <= f_max (direction-keeping saturation)."""
    f = np.asarray(f, dtype=float)
    s = 1.0
    for fi, lo, hi in zip(f, f_min, f_max):
        if fi > hi:
            s = min(s, hi / fi)
        elif fi < lo:
            s = min(s, lo / fi)
    return s


class PseudoInverseAllocator(Allocator):
    def __init__(self, B, f_min, f_max):
        super().__init__(B, f_min, f_max)
        self.B_pinv = np.linalg.pinv(self.B)

    def allocate(self, tau) -> AllocationResult:
        tau = np.asarray(tau, dtype=float).reshape(self.B.shape[0])
        f0 = self.B_pinv @ tau                       # f = B^+ tau
        s = common_scale(f0, self.f_min, self.f_max)
        f = f0 * s
        return AllocationResult(f=f, f_unsaturated=f0, scale=s, saturated=s < 1.0,
                                tau_achieved=self.B @ f)


ALLOCATORS = {'pseudo-inverse': PseudoInverseAllocator}


def make_allocator(name: str, B, f_min, f_max) -> Allocator:
    try:
        cls = ALLOCATORS[name]
    except KeyError:
        raise ValueError(f'unknown allocator "{name}", known: {sorted(ALLOCATORS)}') from None
    return cls(B, f_min, f_max)
