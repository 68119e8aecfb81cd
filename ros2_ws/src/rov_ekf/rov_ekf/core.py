"""The EKF node's decisions about data, without ROS (pure): what the node does with a converted
sensor message, an achieved wrench, a timer tick and a reset, and what its diagnostics say.

:class:`EkfCore` owns the filter (rov_ekf.ekf.DpEkf, configured from the node's parameters,
rov_ekf.ekf_params) and the rejection monitor (rov_ekf.rejections). Its API is time-explicit
(``now``: the node clock in s, ``now_ns`` in ns) and returns what the node must do as data:
:class:`Event` lists (a log line, throttled per key by the node, or a diagnostics status to
publish at once) and the output (x, P) of a tick. The node converts messages and does the ROS
I/O; a headless twin calls the same methods in the lockstep order and gets the same numbers
and the same log lines.
"""

import math
import re
from typing import List, NamedTuple, Optional, Tuple

from rov_ekf.ekf import DpEkf
from rov_ekf.layout import COMPASS, DEPTH, DVL, SENSORS, USBL
from rov_ekf.process import MODEL_AIDED
from rov_ekf.rejections import INFO, WARN, RejectionMonitor

#: Event kind: publish ``status`` on /diagnostics now (an alarm edge, a lasting rejection)
DIAGNOSTICS = 'diagnostics'
#: diagnostic levels (diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR)
LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2
#: the node clock jumping back by more than this resets the filter (ns)
CLOCK_JUMP_NS = 1_000_000_000

_NUMBER = re.compile(r'[-+]?\d+(\.\d*)?([eE][-+]?\d+)?')


def reason_kind(reason: str) -> str:
    """The reason's wording without its numbers (a gate rejection's d2 changes every message)."""
    return _NUMBER.sub('#', reason)[:60]


class Status(NamedTuple):
    """The EKF's diagnostics: level (LEVEL_*), message, (key, value) pairs."""

    level: int
    message: str
    values: List[Tuple[str, str]]


class Event(NamedTuple):
    """Something the node must do: kind INFO / WARN (log ``text``; with a ``key`` the node lets
    one line per key through per throttle period) or DIAGNOSTICS (publish ``status``)."""

    kind: str
    text: str = ''
    key: Optional[tuple] = None
    status: Optional[Status] = None


def make_filter(p) -> DpEkf:
    """The filter of the parameters ``p`` (name -> value: rov_ekf.ekf_params.SPECS)."""
    vehicle = None
    if p['process_model'] == MODEL_AIDED:
        from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

        vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
    base = dict(
        accel_sigma=p['accel_noise_sigma'],
        yaw_accel_sigma=p['yaw_accel_noise_sigma'],
        accel_sigma_aided=p['accel_noise_sigma_aided'],
        aided_ramp_s=p['aided_ramp_s'],
        gates={s: p[f'{s}.gate'] for s in SENSORS},
        buffer_s=p['buffer_s'],
        init_vel_sigma=p['init_velocity_sigma'],
        process_model=p['process_model'],
        vehicle=vehicle,
    )
    kw = {}
    if p['extra_states_sigma'] > 0.0:
        kw['extra_sigma'] = p['extra_states_sigma']
    if p['extra_states_init_sigma'] > 0.0:
        kw['init_extra_sigma'] = p['extra_states_init_sigma']
    return DpEkf(**base, extra_states=p['extra_states'], **kw)


class EkfCore:
    """The EKF node without ROS. ``params``: name -> value (the node's ParamSet, read live, or a
    dict of rov_ekf.ekf_params.SPECS values)."""

    def __init__(self, params):
        self.params = params
        self.ekf = make_filter(params)
        for s in SENSORS:
            self._configure_sensor(s)
        self._configure_recovery()
        self.ekf.dvl_pair_recovery = params['dvl.pair_recovery']
        self.alarm_published = False  # the position alarm of the last diagnostics status
        self.msg_errors = {s: 0 for s in SENSORS}  # conversion failures (MessageError)
        self.rx_count = {s: 0 for s in SENSORS}
        self._rate_mark = (None, {s: 0 for s in SENSORS})
        self.rate_hz = {s: 0.0 for s in SENSORS}
        self.n_inputs = 0
        self.input_errors = 0
        self.last_input_rx = None
        self.future_drops = {s: 0 for s in SENSORS}
        self.last_rx = {s: None for s in SENSORS}  # node time (s) of the last message
        self.n_published = 0
        self._last_now_ns = None
        self.rejections = RejectionMonitor()
        e = self.ekf
        self._update = {
            DVL: e.update_dvl,
            USBL: e.update_usbl,
            DEPTH: e.update_depth,
            COMPASS: e.update_heading,
        }

    # ------------------------------------------------------------------------------------
    # parameters
    # ------------------------------------------------------------------------------------
    def _configure_sensor(self, s):
        """Apply the <sensor>.enabled / fuse / sigma / gate parameters (validated by their
        Param checks)."""
        p = self.params
        sig = [float(v) for v in p[f'{s}.sigma']]
        override = all(v > 0.0 for v in sig)
        self.ekf.configure_sensor(
            s,
            enabled=p[f'{s}.enabled'],
            fuse=[bool(v) for v in p[f'{s}.fuse']],
            sigma=sig if override else None,
            use_message_covariance=not override,
            gate=p[f'{s}.gate'],
        )

    def _configure_recovery(self):
        p = self.params
        self.ekf.set_usbl_recovery(
            window_s=p['usbl.recovery_window_s'],
            min_fixes=p['usbl.recovery_min_fixes'],
            gate=p['usbl.recovery_gate'],
            alarm_count=p['usbl.alarm_count'],
            alarm_hold_s=p['usbl.alarm_hold_s'],
        )

    def on_param(self, name, value):
        """Apply a changed parameter value (``params`` already holds it)."""
        pre, _, key = name.partition('.')
        if pre == USBL and (key.startswith('recovery_') or key.startswith('alarm_')):
            self._configure_recovery()
        elif name == 'dvl.pair_recovery':
            self.ekf.dvl_pair_recovery = bool(value)
        elif pre in SENSORS and key == 'gate':
            self.ekf.set_gate(pre, value)
        elif pre in SENSORS and key in ('enabled', 'fuse', 'sigma'):
            self._configure_sensor(pre)
        elif name in (
            'accel_noise_sigma',
            'yaw_accel_noise_sigma',
            'accel_noise_sigma_aided',
            'aided_ramp_s',
        ):
            p = self.params
            self.ekf.set_process_noise(
                p['accel_noise_sigma'],
                p['yaw_accel_noise_sigma'],
                p['accel_noise_sigma_aided'],
                p['aided_ramp_s'],
            )
        elif name == 'buffer_s':
            self.ekf.buffer_s = float(value)
        elif name == 'init_velocity_sigma':
            self.ekf.init_vel_sigma = float(value)

    def startup_event(self) -> Event:
        p = self.params
        return Event(
            INFO,
            f'ekf up: {p["process_model"]} ({self.ekf.n} states), {p["publish_rate_hz"]:.0f} Hz '
            f'output, buffer {p["buffer_s"]:.1f} s, waiting for USBL + compass to initialize',
        )

    # ------------------------------------------------------------------------------------
    # inputs
    # ------------------------------------------------------------------------------------
    def on_bad_message(self, sensor: str, now: float, error) -> List[Event]:
        """A message of ``sensor`` received at ``now`` that did not convert."""
        self.last_rx[sensor] = now
        self.msg_errors[sensor] += 1
        return [Event(WARN, f'dropped {sensor} message: {error}', (sensor, 'malformed'))]

    def on_sensor(self, sensor: str, now: float, t: float, z, R) -> List[Event]:
        """A converted measurement (stamp t, value z, covariance R) received at ``now``."""
        self.last_rx[sensor] = now
        self.rx_count[sensor] += 1
        if sensor == USBL and not self.params['usbl.delay_compensation'] and now > 0.0:
            t = max(t, now)  # applied at arrival: ignore the stamp
        lim = self.params['max_future_s']
        if lim > 0.0 and now > 0.0 and t > now + lim:
            self.future_drops[sensor] += 1
            return [
                Event(
                    WARN,
                    f'dropped {sensor} message stamped {t:.3f} s, {t - now:.3f} s ahead of the '
                    'clock',
                    (sensor, 'future'),
                )
            ]
        ekf = self.ekf
        events = []
        was_init = ekf.initialized
        res = self._update[sensor](t, z, R)
        if not was_init and ekf.initialized:
            x = ekf.x
            events.append(
                Event(
                    INFO,
                    f'initialized at t={ekf.t:.3f}: N {x[0]:.2f} E {x[1]:.2f} D {x[2]:.2f} '
                    f'psi {math.degrees(x[3]):.1f} deg',
                )
            )
        elif 'duplicate' not in res.reason and 'not initialized' not in res.reason:
            # a single rejection is normal operation (INFO, counted); a lasting one is a WARN
            line = self.rejections.on_sample(sensor, t, res.ok, res.reason)
            if line is not None and line[0] == WARN:
                events += [Event(WARN, line[1]), self._status_event(now)]
            elif line is not None:
                events.append(Event(INFO, line[1], (sensor, 'rejected', reason_kind(res.reason))))
        if sensor == USBL and ekf.initialized:
            alarm = ekf.position_alarm()
            if alarm['active'] != self.alarm_published:  # raise / clear it at once
                if alarm['active']:
                    text = f'position alarm: {alarm["reason"]}: holding on dead reckoning'
                    events.append(Event(WARN, text))
                else:
                    events.append(Event(INFO, 'position alarm cleared: USBL fixes fused again'))
                events.append(self._status_event(now))
        return events

    def on_bad_wrench(self, now: float, error) -> List[Event]:
        """An achieved wrench received at ``now`` that did not convert."""
        self.last_input_rx = now
        self.input_errors += 1
        return [Event(WARN, f'dropped achieved wrench: {error}', ('wrench', 'malformed'))]

    def on_wrench(self, now: float, t: float, tau) -> List[Event]:
        """A converted achieved wrench (stamp t, [X, Y, Z, N]) received at ``now``."""
        self.last_input_rx = now
        r = self.ekf.add_input(t, tau)
        if r.ok:
            self.n_inputs += 1
            return []
        self.input_errors += 1
        key = ('wrench', 'rejected', reason_kind(r.reason))
        return [Event(WARN, f'achieved wrench rejected: {r.reason}', key)]

    # ------------------------------------------------------------------------------------
    # outputs
    # ------------------------------------------------------------------------------------
    def on_timer(self, now_ns: int):
        """The output tick at node time now_ns -> (events, (x, P) to publish or None). A clock
        that jumped back by more than CLOCK_JUMP_NS resets the filter."""
        events = []
        last = self._last_now_ns
        if last is not None and now_ns < last - CLOCK_JUMP_NS:
            events.append(
                Event(
                    WARN,
                    f'clock jumped back by more than 1 s ({last * 1e-9:.3f} -> '
                    f'{now_ns * 1e-9:.3f} s): resetting the filter',
                )
            )
            self.ekf.reset()
            self.rejections.reset()
        self._last_now_ns = now_ns
        if not self.ekf.initialized:
            return events, None
        return events, self.ekf.predict_to(now_ns * 1e-9)

    def published(self):
        """The output of the last tick was published."""
        self.n_published += 1

    def reset(self) -> List[Event]:
        """The ekf/reset service: re-initialize on the next USBL fix and compass heading."""
        self.ekf.reset()
        self.rejections.reset()
        return [Event(INFO, 'filter reset on request; waiting for USBL + compass')]

    def _status_event(self, now: float) -> Event:
        return Event(DIAGNOSTICS, status=self.diagnostics(now, rate=False))

    def diagnostics(self, now: float, rate: bool = True) -> Status:
        """The EKF's status at node time ``now``; rate False: an extra status (alarm edge) that
        leaves the per-sensor rate window alone. The status is taken to be published (only a
        shutting-down context fails to, and then no further message arrives)."""
        ekf, rej = self.ekf, self.rejections
        level, msg = LEVEL_OK, 'ok'
        kv = [
            ('initialized', str(ekf.initialized)),
            ('filter_time', f'{ekf.t if ekf.t is not None else -1.0:.3f}'),
            ('published', str(self.n_published)),
            ('replays', str(ekf.n_replays)),
        ]
        t_mark, n_mark = self._rate_mark
        if rate and t_mark is not None and now > t_mark:
            self.rate_hz = {s: (self.rx_count[s] - n_mark[s]) / (now - t_mark) for s in SENSORS}
        if rate:
            self._rate_mark = (now, dict(self.rx_count))
        kv += [('process_model', ekf.process_model), ('states', ' '.join(ekf.labels))]
        for s in SENSORS:
            stt = ekf.stats[s]
            rx = self.last_rx[s]
            age = now - rx if rx is not None else float('inf')
            kv += [
                (f'{s}_rate_hz', f'{self.rate_hz[s]:.2f}'),
                (f'{s}_invalid', str(stt.invalid)),
                (f'{s}_accepted', str(stt.accepted)),
                (f'{s}_rejected', str(stt.rejected + self.msg_errors[s] + self.future_drops[s])),
                (f'{s}_gated', str(stt.gated)),
                (f'{s}_bad_messages', str(self.msg_errors[s])),
                (f'{s}_age_s', f'{age:.3f}'),
                (f'{s}_last_reason', stt.last_reason),
                (f'{s}_rejected_in_a_row', str(rej.run_length(s))),
                (f'{s}_rejected_longest', str(rej.longest(s)[0])),
                (f'{s}_rejected_longest_s', f'{rej.longest(s)[1]:.3f}'),
            ]
        alarm = ekf.position_alarm()
        kv += [
            ('position_alarm', str(alarm['active'])),
            ('position_alarm_reason', alarm['reason']),
            ('usbl_lockout_fixes', str(alarm['fixes'])),
            ('usbl_lockout_s', f'{alarm["duration_s"]:.1f}'),
            ('usbl_offset_m', f'{alarm["offset_m"]:.2f}'),
            ('usbl_lockout_verdict', alarm['verdict']),
            ('usbl_recoveries', str(ekf.stats[USBL].lockout_recoveries)),
            ('usbl_conflicting', str(ekf.stats[USBL].conflicting)),
            ('dvl_pair_recoveries', str(ekf.stats[DVL].pair_recoveries)),
            ('stuck_sensors', ' '.join(ekf.stuck())),
        ]
        health = ekf.covariance_health() if ekf.initialized else None
        if health is not None:
            kv += [
                ('cov_trace', f'{health["trace"]:.6g}'),
                ('cov_min_eig', f'{health["min_eig"]:.3g}'),
                ('cov_positive_definite', str(health['ok'])),
                ('sigma_h_m', f'{health["sigma_h_m"]:.4f}'),
                ('sigma_d_m', f'{health["sigma_d_m"]:.4f}'),
                ('sigma_psi_deg', f'{health["sigma_psi_deg"]:.3f}'),
                ('sigma_vel_mps', f'{health["sigma_vel_mps"]:.4f}'),
            ]
        if ekf.model is not None:
            iage = now - self.last_input_rx if self.last_input_rx is not None else float('inf')
            kv += [
                ('inputs', str(self.n_inputs)),
                ('input_errors', str(self.input_errors)),
                ('input_age_s', f'{iage:.3f}'),
            ]
        if not ekf.initialized:
            level, msg = LEVEL_WARN, 'not initialized: waiting for USBL and compass'
        elif not health['ok']:
            level = LEVEL_ERROR
            msg = (
                'covariance unhealthy (not finite / symmetric / positive definite): call ekf/reset'
            )
        elif alarm['active']:
            level = LEVEL_WARN
            msg = f'position alarm: {alarm["reason"]}: dead reckoning on DVL + compass'
        elif ekf.stuck():
            level = LEVEL_WARN
            msg = f'stuck sensor rejected: {" ".join(ekf.stuck())} (identical readings)'
        elif rej.persistent():
            level = LEVEL_WARN
            msg = f'rejected persistently: {" ".join(rej.persistent())}'
        else:
            usbl_age = ekf.t - (ekf.stats[USBL].last_t or ekf.t)
            rx = self.last_rx[USBL]
            if rx is not None:
                usbl_age = max(usbl_age, now - rx)
            p = self.params
            if usbl_age > p['stale_timeout_s']:
                level = LEVEL_WARN
                msg = f'no USBL fix for {usbl_age:.1f} s: dead reckoning'
            elif health['sigma_h_m'] > p['max_sigma_h_m']:
                level = LEVEL_WARN
                msg = f'horizontal sigma {health["sigma_h_m"]:.2f} m is large'
            elif ekf.model is not None and (
                self.last_input_rx is None or now - self.last_input_rx > p['input_timeout_s']
            ):
                level = LEVEL_WARN
                msg = 'model-aided without an achieved wrench: the model sees zero thrust'
        self.alarm_published = bool(alarm['active'])
        return Status(level, msg, kv)
