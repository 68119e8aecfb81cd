"""Fault injection of the simulator (pure: numpy only, no ROS): thruster and sensor faults on a
schedule, applied by the sim node to the plant's thrust and to the sensor measurements.

A fault is one spec string (the sim's ``faults`` parameter is a list of them, so a params YAML
and ``ros2 param set /rov/sim faults "['thruster_dead:3@20']"`` both carry it)::

    KIND[:TARGET][=VALUE]@START[+DURATION]

START and DURATION in sim seconds (no ``+DURATION``: from START to the end of the run). Kinds:

===========================  ========================  =====================================
spec                         target / value            effect
===========================  ========================  =====================================
``thruster_dead:N@T``        thruster 1..6             zero thrust
``thruster_stuck:N=U@T``     thruster, command U in    the thruster runs at command U
                             [-1, 1]                   whatever it is told
``thruster_efficiency:N=E``  thruster, E in [0, 1]     thrust times E (fouled / worn)
``usbl_lost@T+D``            -                         no USBL fixes
``usbl_spoof[:B]=X@T+D``     bearing B deg (default 0  a second source: one extra fix per
                             = north), X m             frame (50 Hz), stamped at the frame
                                                       time, the true position offset by X m
                                                       towards B, the genuine fixes go on
``usbl_multipath[:B]=X@T``   bearing B deg (default 0  fixes offset by X m horizontally,
                             = north), X m             towards bearing B
``dvl_lost@T+D``             -                         no DVL messages (lost bottom lock)
``compass_step=X@T``         X deg                     heading offset by X deg
``depth_stuck@T``            -                         the depth sensor repeats its last
                                                       value before T
``clock_offset:S=X@T``       sensor S (usbl, dvl,      stamps of sensor S shifted by X s
                             depth, compass), X s
``transport_loss[:S]=P@T``   sensor S (default all),   P % of the messages dropped (seeded,
                             P in [0, 100]             deterministic)
``dvlf_beam_lost:B@T+D``     forward DVL beam 1..4     that beam gives no return (nan)
``dvlf_lost@T+D``            -                         no forward DVL beam returns (nan)
===========================  ========================  =====================================

Faults of the measurement value (lost, multipath, step, stuck, loss) apply to the measurements
*taken* in the window (their measurement time), so a late USBL fix taken before a loss still
arrives. Several faults on one thruster combine: dead wins, efficiencies multiply, a stuck
command replaces the command. The truth health (:meth:`FaultInjector.health`) is what the sim
publishes on ``thrusters/health`` when its ``publish_thruster_health`` is true: effort = the
available fraction (0 dead or stuck, E for an efficiency fault), position = the stuck command.

With no fault configured the sim does not construct an injector at all (bit-identical runs).
"""

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

NS = 1_000_000_000
N_THRUSTERS = 6
SENSORS = ('usbl', 'dvl', 'depth', 'compass')

THRUSTER_KINDS = ('thruster_dead', 'thruster_stuck', 'thruster_efficiency')
SENSOR_KINDS = (
    'usbl_lost',
    'usbl_multipath',
    'usbl_spoof',
    'dvl_lost',
    'compass_step',
    'depth_stuck',
    'clock_offset',
    'transport_loss',
)
#: the forward DVL's beams (rov_sim.sensors.sensor_dvl_forward), not a SensorSuite sensor
FORWARD_DVL_KINDS = ('dvlf_beam_lost', 'dvlf_lost')
N_FORWARD_BEAMS = 4
KINDS = THRUSTER_KINDS + SENSOR_KINDS + FORWARD_DVL_KINDS

#: per kind: (target: None = none allowed, 'thruster', 'sensor' (required), 'sensor?'
#: (optional), 'bearing?' (optional number); value: None = none allowed, else (lo, hi) required)
_RULES = {
    'thruster_dead': ('thruster', None),
    'thruster_stuck': ('thruster', (-1.0, 1.0)),
    'thruster_efficiency': ('thruster', (0.0, 1.0)),
    'usbl_lost': (None, None),
    'usbl_multipath': ('bearing?', (-1000.0, 1000.0)),
    'usbl_spoof': ('bearing?', (-1000.0, 1000.0)),
    'dvl_lost': (None, None),
    'compass_step': (None, (-360.0, 360.0)),
    'depth_stuck': (None, None),
    'clock_offset': ('sensor', (-60.0, 60.0)),
    'transport_loss': ('sensor?', (0.0, 100.0)),
    'dvlf_beam_lost': ('beam', None),
    'dvlf_lost': (None, None),
}

_NUM = r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?'
_SPEC = re.compile(
    rf'^(?P<kind>[a-z_]+)(?::(?P<target>[A-Za-z0-9_.+-]+))?(?:=(?P<value>{_NUM}))?'
    rf'@(?P<start>{_NUM})(?:\+(?P<dur>{_NUM}))?$'
)

FORMAT = 'KIND[:TARGET][=VALUE]@START[+DURATION]'


@dataclass(frozen=True)
class Fault:
    """One scheduled fault: ``kind``, ``target`` (thruster index 0..5, sensor name, a bearing in
    degrees or None), ``start_s``, ``duration_s`` (inf = to the end) and ``magnitude``."""

    kind: str
    target: object
    start_s: float
    duration_s: float
    magnitude: float

    @property
    def start_ns(self) -> int:
        return int(round(self.start_s * NS))

    @property
    def end_ns(self) -> float:
        return math.inf if math.isinf(self.duration_s) else self.start_ns + self.duration_s * NS

    def active(self, t_ns: int) -> bool:
        return self.start_ns <= t_ns < self.end_ns

    def spec(self) -> str:
        """The canonical spec string (parses back to this fault)."""
        s = self.kind
        if self.kind in THRUSTER_KINDS or self.kind == 'dvlf_beam_lost':
            s += f':{self.target + 1}'
        elif self.target is not None:
            s += f':{self.target:g}' if isinstance(self.target, float) else f':{self.target}'
        if _RULES[self.kind][1] is not None:
            s += f'={self.magnitude:g}'
        s += f'@{self.start_s:g}'
        if not math.isinf(self.duration_s):
            s += f'+{self.duration_s:g}'
        return s


def parse_fault(spec: str, n_thrusters: int = N_THRUSTERS) -> Fault:
    """One spec string -> Fault; ValueError with the reason when it is malformed."""
    if not isinstance(spec, str):
        raise ValueError(f'fault spec must be a string, got {spec!r}')
    s = spec.strip()
    m = _SPEC.match(s)
    if m is None:
        raise ValueError(f'fault "{spec}": not of the form {FORMAT}')
    kind = m['kind']
    if kind not in _RULES:
        raise ValueError(f'fault "{spec}": unknown kind "{kind}", known: {", ".join(KINDS)}')
    tgt_rule, val_rule = _RULES[kind]
    raw_t, raw_v = m['target'], m['value']
    start = float(m['start'])
    dur = math.inf if m['dur'] is None else float(m['dur'])
    if not (math.isfinite(start) and start >= 0.0):
        raise ValueError(f'fault "{spec}": start must be >= 0 s')
    if not dur > 0.0:
        raise ValueError(f'fault "{spec}": duration must be > 0 s')
    target = None
    if tgt_rule is None:
        if raw_t is not None:
            raise ValueError(f'fault "{spec}": {kind} takes no target')
    elif tgt_rule == 'thruster':
        if raw_t is None or not raw_t.isdigit() or not 1 <= int(raw_t) <= n_thrusters:
            raise ValueError(f'fault "{spec}": {kind} needs a thruster 1..{n_thrusters}')
        target = int(raw_t) - 1
    elif tgt_rule == 'beam':
        if raw_t is None or not raw_t.isdigit() or not 1 <= int(raw_t) <= N_FORWARD_BEAMS:
            raise ValueError(f'fault "{spec}": {kind} needs a beam 1..{N_FORWARD_BEAMS}')
        target = int(raw_t) - 1
    elif tgt_rule in ('sensor', 'sensor?'):
        if raw_t is None and tgt_rule == 'sensor':
            raise ValueError(f'fault "{spec}": {kind} needs a sensor ({", ".join(SENSORS)})')
        if raw_t is not None and raw_t not in SENSORS:
            raise ValueError(
                f'fault "{spec}": unknown sensor "{raw_t}", known: {", ".join(SENSORS)}'
            )
        target = raw_t
    elif tgt_rule == 'bearing?':
        if raw_t is not None:
            try:
                target = float(raw_t)
            except ValueError:
                raise ValueError(f'fault "{spec}": bearing "{raw_t}" is not a number') from None
            if not math.isfinite(target):
                raise ValueError(f'fault "{spec}": bearing must be finite')
    mag = 0.0
    if val_rule is None:
        if raw_v is not None:
            raise ValueError(f'fault "{spec}": {kind} takes no value')
    else:
        if raw_v is None:
            raise ValueError(f'fault "{spec}": {kind} needs a value (={val_rule[0]:g}..)')
        mag = float(raw_v)
        if not (math.isfinite(mag) and val_rule[0] <= mag <= val_rule[1]):
            raise ValueError(
                f'fault "{spec}": value {mag:g} outside [{val_rule[0]:g}, {val_rule[1]:g}]'
            )
    return Fault(kind, target, start, dur, mag)


def parse_faults(specs: Sequence[str], n_thrusters: int = N_THRUSTERS) -> List[Fault]:
    """The list of spec strings (empty strings skipped: ``['']`` = no fault) -> Faults;
    ValueError naming the first bad one."""
    if isinstance(specs, str):
        specs = [specs]
    out = []
    for s in specs:
        if isinstance(s, str) and not s.strip():
            continue
        out.append(parse_fault(s, n_thrusters))
    return out


def check_faults(specs) -> Optional[str]:
    """Parameter validator: None if every spec parses, else the reason."""
    try:
        parse_faults(list(specs))
    except (ValueError, TypeError) as e:
        return f'faults: {e}'
    return None


class FaultInjector:
    """Applies a schedule of :class:`Fault` s.

    Thrusters: :meth:`thrust_gain` (per-thruster thrust factor the plant multiplies its thrust
    with: 0 dead, E efficiency, 1 healthy) and :meth:`apply_command` (stuck commands replace the
    command). Sensors: :meth:`apply_sensors` on the measurements of one frame (drops, offsets,
    held values, shifted stamps). ``seed`` seeds the transport-loss draws (a stream of its own:
    the sensor noise does not change).
    """

    def __init__(self, faults: Sequence[Fault], seed: int = 1, n_thrusters: int = N_THRUSTERS):
        self.faults = list(faults)
        self.n = int(n_thrusters)
        self.thruster_faults = [f for f in self.faults if f.kind in THRUSTER_KINDS]
        self.sensor_faults = [f for f in self.faults if f.kind in SENSOR_KINDS]
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), 17]))
        self._last_depth: Optional[np.ndarray] = None  # last depth value delivered unfaulted
        self.dropped = {s: 0 for s in SENSORS}
        self.spoofed = 0  # extra USBL fixes made (usbl_spoof)
        self._usbl_sigma = np.array([0.15, 0.15, 0.3])  # of the last genuine fix (the spoof's)
        self.spoof_faults = [f for f in self.sensor_faults if f.kind == 'usbl_spoof']
        self.forward_dvl_faults = [f for f in self.faults if f.kind in FORWARD_DVL_KINDS]

    @classmethod
    def from_specs(cls, specs: Sequence[str], seed: int = 1, n_thrusters: int = N_THRUSTERS):
        return cls(parse_faults(specs, n_thrusters), seed, n_thrusters)

    def carry_state(self, other: Optional['FaultInjector']) -> 'FaultInjector':
        """Keep the run-time state (held depth value, RNG, counters) of the injector this one
        replaces (a run-time change of the schedule)."""
        if other is not None:
            self._last_depth = other._last_depth
            self._rng = other._rng
            self.dropped = dict(other.dropped)
            self.spoofed = other.spoofed
            self._usbl_sigma = other._usbl_sigma
        return self

    # ------------------------------------------------------------------ thrusters
    @property
    def has_thruster_faults(self) -> bool:
        return bool(self.thruster_faults)

    @property
    def has_sensor_faults(self) -> bool:
        return bool(self.sensor_faults)

    def thruster_state(self, t_ns: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gain (n,), stuck mask (n,), stuck command (n,)) at sim time t_ns."""
        gain = np.ones(self.n)
        stuck = np.zeros(self.n, dtype=bool)
        u_stuck = np.zeros(self.n)
        dead = np.zeros(self.n, dtype=bool)
        for f in self.thruster_faults:
            if not f.active(t_ns):
                continue
            i = f.target
            if f.kind == 'thruster_dead':
                dead[i] = True
            elif f.kind == 'thruster_efficiency':
                gain[i] *= f.magnitude
            else:
                stuck[i], u_stuck[i] = True, f.magnitude
        gain[dead] = 0.0
        return gain, stuck, u_stuck

    def thrust_gain(self, t_ns: int) -> np.ndarray:
        return self.thruster_state(t_ns)[0]

    def apply_command(self, t_ns: int, u) -> np.ndarray:
        """The commands the thrusters actually run: stuck ones replaced (u itself when none)."""
        _, stuck, u_stuck = self.thruster_state(t_ns)
        if not stuck.any():
            return u
        return np.where(stuck, u_stuck, np.asarray(u, dtype=float))

    def health(self, t_ns: int) -> Tuple[np.ndarray, np.ndarray]:
        """The truth ``thrusters/health``: (effort = available fraction in [0, 1], stuck command
        (0 where not stuck)). A stuck thruster is not controllable: effort 0."""
        gain, stuck, u_stuck = self.thruster_state(t_ns)
        effort = np.where(stuck, 0.0, gain)
        return effort, np.where(stuck & (gain > 0.0), u_stuck, 0.0)

    # ------------------------------------------------------------------ forward DVL
    def forward_beams_lost(self, t_ns: int) -> Optional[Tuple[bool, ...]]:
        """Per forward-DVL beam: lost (no return) at measurement time t_ns; None when no
        forward-DVL fault is active."""
        lost = [False] * N_FORWARD_BEAMS
        hit = False
        for f in self.forward_dvl_faults:
            if f.active(t_ns):
                hit = True
                if f.kind == 'dvlf_lost':
                    lost = [True] * N_FORWARD_BEAMS
                else:
                    lost[f.target] = True
        return tuple(lost) if hit else None

    # ------------------------------------------------------------------ sensors
    def _covers(self, f: Fault, name: str) -> bool:
        k = f.kind
        if k in ('usbl_lost', 'usbl_multipath'):
            return name == 'usbl'
        if k == 'usbl_spoof':  # adds fixes (spoof_fixes), changes none
            return False
        if k == 'dvl_lost':
            return name == 'dvl'
        if k == 'compass_step':
            return name == 'compass'
        if k == 'depth_stuck':
            return name == 'depth'
        return f.target is None or f.target == name  # clock_offset, transport_loss

    def apply_sensors(self, measurements) -> list:
        """The measurements of one frame (rov_sim.sensors.Measurement) with the active sensor
        faults applied: a new list; faulted measurements are copies."""
        if not self.sensor_faults:
            return measurements
        out = []
        for m in measurements:
            m2 = self._apply_one(m)
            if m2 is not None:
                out.append(m2)
        return out

    def spoof_fixes(self, t_ns: int, eta) -> list:
        """The spoofer's fixes at frame time t_ns (usbl_spoof): the true position offset by X m
        towards bearing B, with the sigma of the genuine fixes (a plausible spoof)."""
        from rov_sim.sensors.base import Measurement

        out = []
        for f in self.spoof_faults:
            if f.active(t_ns):
                b = math.radians(f.target or 0.0)
                pos = np.asarray(eta[:3], dtype=float) + f.magnitude * np.array(
                    [math.cos(b), math.sin(b), 0.0]
                )
                out.append(Measurement('usbl', int(t_ns), pos, self._usbl_sigma.copy()))
                self.spoofed += 1
        return out

    def _apply_one(self, m):
        if m.name == 'usbl':
            self._usbl_sigma = np.asarray(m.sigma, dtype=float)
        t = m.t_ns
        value, t_new, faulted = m.value, t, False
        for f in self.sensor_faults:
            if not (f.active(t) and self._covers(f, m.name)):
                continue
            k = f.kind
            if k in ('usbl_lost', 'dvl_lost'):
                self.dropped[m.name] += 1
                return None
            if k == 'transport_loss':
                if self._rng.random() < f.magnitude / 100.0:
                    self.dropped[m.name] += 1
                    return None
                continue
            faulted = True
            if k == 'usbl_multipath':
                b = math.radians(f.target or 0.0)
                value = np.asarray(value, dtype=float) + f.magnitude * np.array(
                    [math.cos(b), math.sin(b), 0.0]
                )
            elif k == 'compass_step':
                a = float(value[0]) + math.radians(f.magnitude)
                a = math.atan2(math.sin(a), math.cos(a))
                value = np.array([a])
            elif k == 'depth_stuck':
                if self._last_depth is None:  # stuck from the first sample: holds that one
                    self._last_depth = np.array(m.value, dtype=float)
                value = self._last_depth.copy()
            elif k == 'clock_offset':
                t_new = t_new + int(round(f.magnitude * NS))
        if m.name == 'depth' and not any(
            f.kind == 'depth_stuck' and f.active(t) for f in self.sensor_faults
        ):
            self._last_depth = np.array(m.value, dtype=float)
        if not faulted:
            return m
        return dataclasses.replace(m, value=np.asarray(value, dtype=float), t_ns=int(t_new))
