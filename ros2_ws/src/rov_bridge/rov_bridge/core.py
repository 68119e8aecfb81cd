"""The bridge's core (pure): every decision the bridge node makes about data, with time passed in.

``BridgeCore(params, now_m)`` builds the decoders, the thruster guard and encoder and the link
layout from the bridge's parameters (a mapping read when used, as the node's ParamSet: the
``<input>.stale_s`` values can change at run time). Then the node only translates:

- a received line -> :meth:`BridgeCore.on_line` (routing to the inputs of its link, decoding,
  the stamp, the contract's values; each sample goes to ``emit``, the node's publisher);
- a link going up or down -> :meth:`BridgeCore.on_link_event`;
- thrusters/enabled and accepted thrusters/command -> :meth:`on_gate`, :meth:`on_command`;
- every poll -> :meth:`drive` (a :class:`ThrusterWrite` when a frame is due), then
  :meth:`wrote` or :meth:`write_failed` with the link's answer;
- the diagnostics timer -> :meth:`diagnostics` (:class:`Status` values).

Times: ``now_m`` and ``t`` are the steady clock (time.monotonic() seconds), ``now_ns`` the node
clock's nanoseconds (system time), ``wall_s`` time.time() (the stamp of frames without a
command stamp). Log lines are returned as :class:`Log` values; the node writes them.
"""

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from rov_bridge import ParseError
from rov_bridge.forward_dvl import ForwardDvlDecoder
from rov_bridge.frames import (
    DepthCorrection,
    DvlMounting,
    HeadingCorrection,
    UsblFrame,
    YawRateEstimator,
)
from rov_bridge.inputs import (
    ALL_INPUTS,
    INPUTS,
    CompassDecoder,
    DepthDecoder,
    DvlDecoder,
    Rejected,
    UsblDecoder,
    resolve_time_of_day,
)
from rov_bridge.output import ThrusterEncoder
from rov_bridge.safety import ARMED, ThrusterGuard
from rov_msgs_py import contract as c

NS = 1_000_000_000
#: diagnostics: bridge/thrusters is WARN for this long after a foreign command was ignored
FOREIGN_WARN_S = 5.0
#: a heading older than this (steady clock) does not rotate a USBL fix's lever arm
HEADING_MAX_AGE_S = 2.0
#: diagnostic levels, those of diagnostic_msgs/DiagnosticStatus
OK, WARN, ERROR = 0, 1, 2
#: seconds between two lines of each throttled kind of Log (rclpy throttles per call site, so
#: the node writes each kind from its own line)
THROTTLE_S = {'malformed': 2.0, 'rejected': 5.0, 'unexpected': 2.0, 'link_down': 5.0}


class Log(NamedTuple):
    level: str  # 'info' | 'warning' | 'error'
    text: str
    throttle: str = ''  # '' = every line; else its THROTTLE_S key


class InputStats:
    def __init__(self):
        self.received = 0
        self.published = 0
        self.parse_errors = 0
        self.rejected = 0
        self.skew = 0
        self.last_error = ''
        self.last_rx = None  # monotonic
        self.last_pub = None  # monotonic


@dataclass
class Sample:
    """One measurement to publish, in the contract's frames and units.

    dvl: ``value`` body velocity [u, v, w] (m/s), ``cov`` 3x3; usbl: ``value`` [N, E, D] (m),
    ``sigma`` (horizontal, vertical) (m); compass: ``value`` psi (rad), ``sigma`` (rad); depth:
    ``value`` absolute pressure (Pa), ``sigma`` its variance (Pa^2)."""

    name: str
    stamp_ns: int
    value: object
    sigma: object = None
    cov: object = None


@dataclass
class LinkSpec:
    """A link to open: transport string, serial baud, the inputs it carries (in order)."""

    name: str
    transport: str
    baud: int
    inputs: List[str] = field(default_factory=list)
    lines: bool = True
    idle_timeout_s: float = 0.0
    backoff: Tuple[float, float] = (0.1, 2.0)  # (initial, maximum) reconnect delay (s)


@dataclass
class ThrusterWrite:
    u: np.ndarray
    frame: bytes
    zero: bool


@dataclass
class Status:
    """One /diagnostics status: ``level`` OK / WARN / ERROR, ``values`` its key-value pairs."""

    name: str
    hardware_id: str
    level: int
    message: str
    values: Dict[str, str]


def _decoder_builders(p, corr_depth):
    return {
        'dvl_forward': lambda: ForwardDvlDecoder(p['dvl_forward.max_range_m']),
        'dvl': lambda: DvlDecoder(
            p['dvl.format'],
            DvlMounting(
                p['dvl.mount_rpy_deg'], p['dvl.mount_xyz_m'], p['dvl.lever_arm_correction']
            ),
            p['dvl.min_sigma'],
            p['dvl.max_sigma'],
        ),
        'usbl': lambda: UsblDecoder(
            UsblFrame(
                p['usbl.transceiver_ned'],
                p['usbl.transceiver_yaw_deg'],
                p['usbl.xy_axes'],
                p['usbl.depth_relative'],
                p['usbl.transponder_xyz_m'],
            ),
            p['usbl.transponder'],
            p['usbl.accept_filters'],
            p['usbl.sigma_h'],
            p['usbl.min_sigma_h'],
            p['usbl.sigma_v'],
            p['usbl.require_checksum'],
        ),
        'compass': lambda: CompassDecoder(
            HeadingCorrection(
                p['compass.declination_deg'],
                p['compass.use_sentence_variation'],
                p['compass.mount_yaw_deg'],
            ),
            p['compass.sigma_deg'],
        ),
        'depth': lambda: DepthDecoder(
            p['depth.format'],
            corr_depth,
            p['depth.sigma_m'],
            p['depth.xdr_name'],
            p['depth.bar30_prom'],
            surface_band_m=p['depth.surface_band_m'],
        ),
    }


class BridgeCore:
    """See the module docstring. ``startup_logs``: what the configuration gave to say (inputs
    disabled by a rejected configuration, a shared link with two baud rates)."""

    def __init__(self, params, now_m: float):
        self.p = p = params
        self.stats = {name: InputStats() for name in ALL_INPUTS}
        self.yaw_rate = YawRateEstimator()
        self._psi = None  # (monotonic, psi) of the last heading
        self.startup_logs: List[Log] = []

        self.depth_correction = DepthCorrection(
            p['water_density'],
            c.ATMOSPHERIC_PRESSURE_PA,
            p['surface_pressure_pa'],
            p['depth.sensor_z_m'],
            c.GRAVITY,
        )
        self.decoders = {}
        builders = _decoder_builders(p, self.depth_correction)
        for name in ALL_INPUTS:
            if not p[f'{name}.transport']:
                continue
            try:
                self.decoders[name] = builders[name]()
            except (ValueError, ParseError) as e:
                self._startup('error', f'{name}: configuration rejected ({e}); input disabled')

        self.guard = ThrusterGuard(
            c.N_THRUSTERS, p['watchdog_timeout_s'], p['arm_requires_edge'], p['disarm_on_link_loss']
        )
        self.encoder = ThrusterEncoder(
            p['thrusters.protocol'],
            c.N_THRUSTERS,
            p['thrusters.ids'],
            [1.0 if d >= 0 else -1.0 for d in p['thrusters.direction']],
            p['thrusters.imc_src'],
            p['thrusters.imc_src_ent'],
            p['thrusters.imc_dst'],
            p['thrusters.imc_dst_ent'],
        )
        self.writes = 0
        self.write_failures = 0
        self.zero_writes = 0
        self._last_write_t = -math.inf
        self._last_written = None  # u last written (None = nothing yet)
        self._last_state = None

        self.link_specs: Dict[str, LinkSpec] = {}  # transport string -> LinkSpec, in open order
        self._layout_links()
        self.guard.on_link(False, now_m)

    def _startup(self, level, text):
        self.startup_logs.append(Log(level, text))

    def _layout_links(self):
        p = self.p
        backoff = (p['reconnect_min_s'], max(p['reconnect_max_s'], p['reconnect_min_s']))
        for name in ALL_INPUTS:
            tr = p[f'{name}.transport']
            if name not in self.decoders:
                continue
            if tr not in self.link_specs:
                self.link_specs[tr] = LinkSpec(
                    name, tr, int(p[f'{name}.baud']), [], True, p['tcp_idle_timeout_s'], backoff
                )
            elif self.link_specs[tr].baud != p[f'{name}.baud']:
                self._startup(
                    'error',
                    f'{name}: shares {tr} with {self.link_specs[tr].inputs[0]} '
                    f'but asks for another baud rate; using '
                    f'{self.link_specs[tr].baud}',
                )
            self.link_specs[tr].inputs.append(name)
        tr = self.thruster_transport = p['thrusters.transport']
        if tr and tr not in self.link_specs:  # else one tether for telemetry in and commands out
            mx = p['thrusters.reconnect_max_s']
            self.link_specs[tr] = LinkSpec(
                'thrusters', tr, int(p['thrusters.baud']), [], False, 0.0, (min(backoff[0], mx), mx)
            )

    @property
    def link_inputs(self) -> Dict[str, List[str]]:
        """transport string -> the input names it carries."""
        return {tr: s.inputs for tr, s in self.link_specs.items()}

    def zero_frame(self, wall_s: float) -> bytes:
        """The all-zero thruster frame (a link's greeting, the shutdown write)."""
        return self.encoder.encode(np.zeros(c.N_THRUSTERS), wall_s)

    # ------------------------------------------------------------------ inputs
    def stamp_ns(
        self, name: str, t_arrival: float, now_m: float, now_ns: int, device_unix=None
    ) -> int:
        """A message's stamp: the device's time if asked for and within max_clock_skew_s of
        the arrival time (else counted), otherwise the arrival time minus the latency."""
        arrival_ns = now_ns - int((now_m - t_arrival) * NS)
        if device_unix is not None:
            dev_ns = int(round(device_unix * NS))
            if abs(dev_ns - arrival_ns) <= self.p['max_clock_skew_s'] * NS:
                return dev_ns
            self.stats[name].skew += 1
        return arrival_ns - int(self.p[f'{name}.latency_s'] * NS)

    def on_line(
        self,
        transport: str,
        line,
        t: float,
        now_m: float,
        now_ns: int,
        emit: Callable[[Sample], None],
    ) -> List[Log]:
        """One line received at ``t`` on ``transport``: each input of the link that claims it
        decodes it; a sample to publish goes to ``emit`` (whose failure is counted as the
        line's). A line never raises: errors are counted and returned as Log lines."""
        spec = self.link_specs.get(transport)
        names = spec.inputs if spec is not None else []
        logs = []
        for name in names:
            dec = self.decoders[name]
            if len(names) > 1 and not dec.claims(line):
                continue
            st = self.stats[name]
            st.received += 1
            st.last_rx = now_m
            try:
                self._decode(name, dec, line, t, now_m, now_ns, emit)
            except ParseError as e:
                st.parse_errors += 1
                st.last_error = str(e)
                logs.append(Log('warning', f'{name}: malformed line rejected: {e}', 'malformed'))
            except Rejected as e:
                st.rejected += 1
                st.last_error = str(e)
                logs.append(Log('info', f'{name}: {e}', 'rejected'))
            except Exception as e:  # noqa: BLE001 - a line must never kill the node
                st.parse_errors += 1
                st.last_error = f'{type(e).__name__}: {e}'
                logs.append(
                    Log(
                        'error',
                        f'{name}: unexpected error on a line: {st.last_error}',
                        'unexpected',
                    )
                )
        return logs

    def heading_now(self, now_m: float) -> Optional[float]:
        if self._psi is None or now_m - self._psi[0] > HEADING_MAX_AGE_S:
            return None
        return self._psi[1]

    def _decode(self, name, dec, line, t, now_m, now_ns, emit):
        if name == 'dvl_forward':  # ranges in value, the velocity (or None) in sigma
            m = dec.decode(line)
            if m is None:
                return
            dev = m.device_time if self.p['dvl_forward.stamp_source'] == 'device' else None
            ns = self.stamp_ns(name, t, now_m, now_ns, dev)
            s = Sample(name, ns, m.ranges, m.velocity, m.cov)
        elif name == 'dvl':
            m = dec.decode(line, self.yaw_rate.value(t))
            if m is None:
                return
            dev = m.device_time if self.p['dvl.stamp_source'] == 'device' else None
            ns = self.stamp_ns(name, t, now_m, now_ns, dev)
            s = Sample(name, ns, m.value, cov=m.cov)
        elif name == 'usbl':
            m = dec.decode(line, self.heading_now(now_m))
            dev = None
            if self.p['usbl.stamp_source'] == 'device' and m.device_time is not None:
                dev = resolve_time_of_day(m.device_time, now_ns / NS)
            ns = self.stamp_ns(name, t, now_m, now_ns, dev)
            s = Sample(name, ns, m.value, (m.sigma[0], m.sigma[1]))
        elif name == 'compass':
            m = dec.decode(line)
            if m is None:
                return
            ns = self.stamp_ns(name, t, now_m, now_ns)
            psi = float(m.value[0])
            self.yaw_rate.update(t, psi)
            self._psi = (now_m, psi)
            s = Sample(name, ns, psi, m.sigma[0])
        else:
            m = dec.decode(line)
            ns = self.stamp_ns(name, t, now_m, now_ns)
            var = self.depth_correction.depth_variance_to_pressure(m.sigma[0])
            s = Sample(name, ns, m.value[0], var)
        emit(s)
        st = self.stats[name]
        st.published += 1
        st.last_pub = now_m

    def on_link_event(self, transport: str, kind: str, reason, now_m: float) -> List[Log]:
        """A link went 'up' or 'down' (``reason``). The thruster link's zeros go out first
        thing when it is back (its greeting): counted as a write of zeros at ``now_m``."""
        spec = self.link_specs[transport]
        names = spec.inputs or [spec.name]
        if kind == 'up':
            logs = [Log('info', f'link {transport} ({", ".join(names)}) up')]
        else:
            text = f'link {transport} ({", ".join(names)}) down: {reason}; reconnecting'
            logs = [Log('warning', text, 'link_down')]
        if transport == self.thruster_transport:
            msg = self.guard.on_link(kind == 'up', now_m)
            if kind == 'up':
                self.zero_writes += 1
                self._last_written = np.zeros(c.N_THRUSTERS)
                self._last_write_t = now_m
            if msg:
                logs.append(Log('warning', msg))
        return logs

    # ------------------------------------------------------------------ thrusters
    def on_gate(self, enabled: bool, now_m: float) -> List[Log]:
        text = self.guard.on_gate(bool(enabled), now_m)
        return [Log('warning', text)] if text else []

    def on_command(self, u, now_m: float, stamp: Optional[float]) -> None:
        """A thruster command of the trusted source (``stamp``: its header time, s)."""
        self.guard.on_command(u, now_m, stamp=stamp)

    def drive(
        self, now_m: float, link_up: bool, wall_s: float
    ) -> Tuple[List[Log], Optional[ThrusterWrite]]:
        """The guard's output now: a state change to log, and the frame to write if one is due
        (a changed output, at most max_output_rate_hz unless it is zero; the current output at
        least keepalive_rate_hz)."""
        u, state = self.guard.output(now_m)
        logs = []
        if state != self._last_state:
            if self._last_state is not None:
                logs.append(Log('info' if state == ARMED else 'warning', f'thrusters: {state}'))
            self._last_state = state
        if not link_up:
            return logs, None
        zero = not np.any(u)
        changed = self._last_written is None or not np.array_equal(u, self._last_written)
        since = now_m - self._last_write_t
        if (
            changed
            and (zero or since >= 1.0 / self.p['max_output_rate_hz'])
            or since >= 1.0 / self.p['keepalive_rate_hz']
        ):
            g = self.guard
            ts = g.last_stamp if (state == ARMED and g.last_stamp) else wall_s
            return logs, ThrusterWrite(u, self.encoder.encode(u, ts), zero)
        return logs, None

    def wrote(self, w: ThrusterWrite, now_m: float) -> Optional[float]:
        """``w`` was written at ``now_m``. Returns the link's deadline (steady clock) for
        writing zeros by itself when this command gets too old (None: zeros were written)."""
        self.writes += 1
        self.zero_writes += int(w.zero)
        self._last_written = w.u
        self._last_write_t = now_m
        return None if w.zero else self.guard.last_cmd_t + self.guard.timeout_s

    def write_failed(self) -> None:
        self.write_failures += 1

    def shutdown_written(self, ok: bool) -> None:
        """The two zero frames of the shutdown (``ok``: both written)."""
        if ok:
            self.zero_writes += 2

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self, now_m: float, links, cmd_source) -> List[Status]:
        """Per-input and thruster statuses. ``links``: transport string -> the node's link
        (state, up, last_error, reconnects, bytes_in, deadline_writes); ``cmd_source``: the
        command-source guard (expected, rejected, last_rejected, last_rejected_t, foreign)."""
        p = self.p
        out = []
        for name in INPUTS + tuple(n for n in ALL_INPUTS if n not in INPUTS and n in self.decoders):
            st = self.stats[name]
            tr = p[f'{name}.transport']
            link = links.get(tr) if name in self.decoders else None
            age = None if st.last_pub is None else now_m - st.last_pub
            stale_s = p[f'{name}.stale_s']
            stale = link is not None and (age is None or age > stale_s)
            if link is None:
                level, text = WARN, 'not configured'
            elif link.state != 'up':
                level, text = ERROR, f'link {link.state}: {link.last_error}'
            elif stale:
                level = WARN
                text = (
                    'stale: no message yet' if age is None else f'stale: no message for {age:.1f} s'
                )
            else:
                level, text = OK, 'ok'
            kv = dict(
                age_s='' if age is None else f'{age:.3f}',
                stale=str(stale),
                stale_after_s=f'{stale_s:g}',
                received=str(st.received),
                published=str(st.published),
                parse_errors=str(st.parse_errors),
                rejected=str(st.rejected),
                clock_skew=str(st.skew),
                last_error=st.last_error,
                link='none' if link is None else link.state,
                reconnects='0' if link is None else str(link.reconnects),
                bytes_in='0' if link is None else str(link.bytes_in),
            )
            out.append(Status(f'bridge/{name}', tr or 'none', level, text, kv))
        out.append(self._thruster_status(now_m, links.get(self.thruster_transport), cmd_source))
        return out

    def _thruster_status(self, now_m, link, src) -> Status:
        g = self.guard
        u, state = g.output(now_m)
        if link is None:
            level, text = WARN, 'no thruster output configured'
        elif not link.up:
            level, text = ERROR, f'link {link.state}: {link.last_error}'
        else:
            level = OK if state in (ARMED,) or not g.armed else WARN
            text = state
        recent = src.last_rejected_t is not None and now_m - src.last_rejected_t < FOREIGN_WARN_S
        if recent and level == OK:
            level = WARN
        kv = dict(
            state=state,
            armed=str(g.armed),
            gate=str(g.gate),
            arm_refused=g.arm_refused_reason,
            protocol=self.encoder.protocol,
            link='none' if link is None else link.state,
            reconnects='0' if link is None else str(link.reconnects),
            writes=str(self.writes),
            zero_writes=str(self.zero_writes),
            write_failures=str(self.write_failures),
            watchdog_trips=str(g.watchdog_trips),
            deadline_writes='0' if link is None else str(link.deadline_writes),
            last_command_age_s='' if g.last_cmd_t is None else f'{now_m - g.last_cmd_t:.3f}',
            output=' '.join(f'{x:.3f}' for x in u),
            command_source=src.expected or 'any',
            foreign_commands=str(src.rejected),
            foreign_last=src.last_rejected,
            foreign_publishers=' '.join(src.foreign),
        )
        hw = self.p['thrusters.transport'] or 'none'
        return Status('bridge/thrusters', hw, level, text, kv)
