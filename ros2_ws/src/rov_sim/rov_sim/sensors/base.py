"""Common machinery of the sensor models: timing, white noise, bias random walk, latency,
dropouts, outliers; all seeded, all integer-nanosecond timing, noise drawn in blocks."""

import math
from dataclasses import dataclass, field
from typing import Tuple

import numpy as np

NS_PER_S = 1_000_000_000
BLOCK = 512


@dataclass(frozen=True)
class SensorSpec:
    name: str
    period_ns: int
    sigma: Tuple[float, ...]  # white noise, per measured component
    bias_sigma0: Tuple[float, ...] = ()  # initial bias std per component (() = none)
    bias_rw: Tuple[float, ...] = ()  # bias random walk (unit / sqrt(s))
    latency_s: float = 0.0  # delivery delay after the measurement time
    latency_jitter_s: float = 0.0  # + uniform [0, jitter)
    dropout_every_s: float = 0.0  # mean time between dropouts (0 = never)
    dropout_s: Tuple[float, float] = (0.0, 0.0)  # dropout duration, uniform [min, max]
    outlier_prob: float = 0.0  # probability that a sample is an outlier
    outlier_m: float = 0.0  # outlier magnitude (unit of the measurement)
    extra: dict = field(default_factory=dict)  # model-specific settings


@dataclass
class Measurement:
    """One sensor sample, stamped at its measurement time ``t_ns`` (delivered later when the
    sensor has latency): ``value`` (usbl [N,E,D], dvl [u,v,w], depth [D], compass [psi]) and the
    1-sigma per component that the message reports."""

    name: str
    t_ns: int
    value: np.ndarray
    sigma: np.ndarray
    outlier: bool = False


class SensorModel:
    """Base sensor: call :meth:`fire` at the first frame of each period slot."""

    n = 1

    def __init__(self, spec: SensorSpec, rng: np.random.Generator, noisy: bool):
        self.spec = spec
        self.rng = rng
        self.noisy = noisy
        self.period_ns = int(spec.period_ns)
        n = self.n
        self.sigma = np.asarray(spec.sigma, dtype=float) if noisy else np.zeros(n)
        self.bias = np.zeros(n)
        if noisy and spec.bias_sigma0:
            self.bias = np.asarray(spec.bias_sigma0, dtype=float) * rng.standard_normal(n)
        self.bias_rw = np.asarray(spec.bias_rw, dtype=float) if noisy and spec.bias_rw else None
        self._blk = rng.standard_normal((BLOCK, 2 * n + 4))
        self._i = 0
        self._last_slot = -1
        self._last_t_ns = None
        self.drop_until_ns = -1
        self.next_drop_ns = self._draw_next_drop(0)
        self.fired = 0
        self.dropped = 0
        self.outliers = 0

    def _row(self):
        if self._i >= BLOCK:
            self.rng.standard_normal(out=self._blk)
            self._i = 0
        r = self._blk[self._i]
        self._i += 1
        return r

    def _uniform(self):
        return self.rng.random()

    def _draw_next_drop(self, t_ns):
        if not self.noisy or self.spec.dropout_every_s <= 0.0:
            return 1 << 62
        return t_ns + int(self.rng.exponential(self.spec.dropout_every_s) * NS_PER_S)

    def latency_ns(self) -> int:
        s = self.spec
        if not self.noisy or (s.latency_s <= 0.0 and s.latency_jitter_s <= 0.0):
            return 0
        return int(round((s.latency_s + s.latency_jitter_s * self._uniform()) * NS_PER_S))

    def truth(self, x):
        raise NotImplementedError

    def reported_sigma(self, truth) -> np.ndarray:
        return self.sigma

    def fire(self, t_ns: int, x):
        """Measure the true state x (dict-free: [N, E, D, psi, u, v, w, r]) at t_ns; None if
        the sensor is in a dropout."""
        self.fired += 1
        if self.bias_rw is not None and self._last_t_ns is not None:
            dts = (t_ns - self._last_t_ns) / NS_PER_S
            self.bias += self.bias_rw * math.sqrt(dts) * self._row()[: self.n]
        self._last_t_ns = t_ns
        if t_ns >= self.next_drop_ns:
            lo, hi = self.spec.dropout_s
            self.drop_until_ns = t_ns + int((lo + (hi - lo) * self._uniform()) * NS_PER_S)
            self.next_drop_ns = self._draw_next_drop(self.drop_until_ns)
        if t_ns < self.drop_until_ns:
            self.dropped += 1
            return None
        truth = self.truth(x)
        sig = self.reported_sigma(truth)
        if self.noisy:
            r = self._row()
            value = truth + self.bias + sig * r[self.n : 2 * self.n]
        else:
            value = truth.copy()
            sig = np.full(self.n, NONE_SIGMA)
        outlier = False
        if self.noisy and self.spec.outlier_prob > 0.0 and self._uniform() < self.spec.outlier_prob:
            d = self._row()[: self.n]
            nd = float(np.sqrt(d @ d)) or 1.0
            value = value + self.spec.outlier_m * d / nd
            outlier = True
            self.outliers += 1
        return Measurement(self.spec.name, int(t_ns), self.post(value), np.asarray(sig), outlier)

    def post(self, value):
        return value


NONE_SIGMA = 1.0e-3
