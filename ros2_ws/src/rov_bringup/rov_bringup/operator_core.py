"""The operator's logic without ROS: the scenario schedule, the status lines, the 10 Hz trace and
the report (pure: numpy only). Time is explicit: every input carries its sim time, and wall time
comes from ``wall`` (only the report's wall-clock fields use it).

``operator_node.OperatorNode`` feeds it the converted messages and carries out its actions
through the ROS interfaces; ``headless.py`` feeds it the same values in the same order, so that
both give the same report and trace from one implementation. ``NodeLossPolicy`` is the
launcher's answer to a dead node process (docs/architecture.md "When a node dies") without ROS.
"""

import collections
import math
import os
import time
from typing import Callable, Optional

import numpy as np

from rov_bringup import mission
from rov_msgs_py import contract as c
from rov_msgs_py.params import Param

#: trace rows (10 Hz) and status lines (1 per status_period_s) kept in memory: 10 and 2 minutes
TRACE_ROWS_KEPT = 6000
STATUS_LINES_KEPT = 120
#: a dp/state time beyond this (s) is system time (a vehicle through the bridge), not sim time
SYSTEM_TIME_S = 1.0e8
#: seconds of sim time before a refused operator action is tried again
RETRY_S = 0.5
NAN = float('nan')

#: the operator node's parameters
SPECS = [Param('status_period_s', 1.0, 'sim seconds between status lines', lo=0.05, hi=3600.0)]

# fmt: off
TRACE_COLUMNS = (
    ('t', 'n', 'e', 'd', 'psi', 'sp_n', 'sp_e', 'sp_d', 'sp_psi', 'u', 'v', 'w', 'r',
     'ref_n', 'ref_e', 'ref_d', 'ref_psi', 'tau_x', 'tau_y', 'tau_z', 'tau_n')
    + tuple(f'psi_{x}' for x in c.PSI_LABELS)
    + ('est_n', 'est_e', 'est_d', 'est_psi', 'est_sig_n', 'est_sig_e', 'position_alarm')
)
# fmt: on


def status_line(st: dict) -> str:
    """One operator line from a dp/state dict (also used by rovctl)."""

    def g(k, fmt='{:7.2f}'):
        v = st.get(k)
        return fmt.format(v) if isinstance(v, float) else '   -   '

    t = st.get('time')
    if isinstance(t, float) and t > SYSTEM_TIME_S:  # a vehicle (system time): its clock time
        when = time.strftime('%H:%M:%S', time.localtime(t))
    else:
        when = g('time', '{:8.1f}') + 's'
    return (
        f't={when} mode={st.get("mode", "?"):<6} '
        f'est=[{g("estimate_n")} {g("estimate_e")} {g("estimate_d")} '
        f'{g("estimate_yaw_deg", "{:6.1f}")}] '
        f'sp=[{g("setpoint_n")} {g("setpoint_e")} {g("setpoint_d")} '
        f'{g("setpoint_yaw_deg", "{:6.1f}")}] '
        f'err_ne={g("error_ne", "{:.3f}")}m err_d={g("error_d", "{:+.3f}")}m '
        f'err_yaw={g("error_yaw_deg", "{:+.2f}")}deg'
        + (f' ALARM {st.get("position_alarm_reason", "")}' if st.get('position_alarm') else '')
    )


def _log_nothing(level: str, text: str):
    pass


class OperatorCore:
    """A scenario run as the operator sees it, fed message by message in receive order.

    Inputs (converted values): ``on_truth(t, eta, nu, actions)`` (ground truth; runs the due
    scenario events through ``actions``), ``on_state(st)`` (a dp/state dict),
    ``on_estimates(psi)``, ``on_command(t, u)``, ``on_ekf_diagnostics(values)`` (the EKF's
    /diagnostics key/values), ``on_filtered_covariance(var_n, var_e)`` (odometry/filtered).

    ``actions`` carries out the scenario: ``ready(kind) -> bool`` (the service is there) and
    ``start(t, event)`` -> None when done at once (a setpoint), else a call in flight with
    ``done() -> bool`` and ``outcome() -> (ok, text)``; the event stays at the head of the
    schedule until its call succeeded (a refused one is tried again after RETRY_S).

    Outputs: ``done`` (the duration reached), ``lines`` / ``trace`` (the newest status lines and
    trace rows), the trace CSV (``open_trace`` / ``write_trace``) and ``report()``.
    """

    def __init__(
        self,
        scenario: mission.Scenario,
        duration_s: float = 0.0,
        status_period_s: float = 1.0,
        print_status: bool = True,
        log: Callable[[str, str], None] = _log_nothing,
        wall: Callable[[], float] = time.monotonic,
    ):
        self.scenario = scenario
        self.duration_s = float(duration_s)
        self.status_period_s = float(status_period_s)
        self.print_status = print_status
        self.log = log
        self.wall = wall
        self.events = scenario.all_events()
        # the --report metrics (mission.RunMetrics: also what scripts/plot.py computes from a
        # recording); its dp_state is the newest dp/state
        self.metrics = mission.RunMetrics()
        self.recorder = self.metrics.recorder
        self.done = False
        self.sim_time = 0.0
        self.psi_hat = None
        self.psi_hat_samples = 0  # 1 Hz samples of psi_hat (the full history: --trace)
        self.lines = collections.deque(maxlen=STATUS_LINES_KEPT)  # the newest status lines
        self.ekf_diag = {}  # the EKF's per-sensor counts for the report (ekf_sensors)
        self.net = None  # rov_bringup.net_report.NetReport, at the first net message
        self._next_status = 0.0
        self._pending = None  # the scenario action in flight
        self._retry_at = -1.0
        self.wall_start = wall()  # startup_wall_s counts from here (the construction)
        self._t_first = None
        self._wall_first = None
        self._next_trace = 0.0
        # 10 Hz rows of TRACE_COLUMNS: the newest TRACE_ROWS_KEPT in memory; the whole run
        # goes to the file of open_trace() as it runs
        self.trace = collections.deque(maxlen=TRACE_ROWS_KEPT)
        self._trace_file = None
        self._trace_path = None
        self._est_sig = (NAN, NAN)  # N, E std of odometry/filtered (trace)
        # the flying actions (mission.FLIGHT_KINDS): their answers [t, kind, ok, text], the
        # controller's warnings and errors [level, text] (its log), the cmd_vel stream
        # (velocity, end time or None) and an optional per-frame log (missions.FlightLog)
        self.outcomes = []
        self.controller_log = []
        self._stream = None
        self.flight = None

    @property
    def dp_state(self) -> dict:
        return self.metrics.dp_state

    @dp_state.setter
    def dp_state(self, st: dict):
        self.metrics.dp_state = st

    # ---------------------------------------------------------------- inputs
    def on_state(self, st: dict):
        # also the error against the reference model, paired with the truth of the same stamp
        self.metrics.on_state(st)

    def on_estimates(self, psi):
        self.psi_hat = list(psi)
        self.metrics.on_estimates(self.psi_hat)

    def on_command(self, t: float, u):
        self.metrics.on_command(t, u)
        if self.flight is not None:
            self.flight.on_command(t, u)

    def on_wrench(self, t: float, tau):
        """dp/wrench (taken only when the scenario flies): the per-frame log."""
        if self.flight is not None:
            self.flight.on_wrench(t, tau)

    def on_controller_log(self, level: str, text: str):
        """A warning or error of the controller (its /rosout; headless: its LOG events)."""
        self.controller_log.append([level, text])

    def on_ekf_diagnostics(self, values: dict):
        self.ekf_diag = values

    def _net(self):
        if self.net is None:
            from rov_bringup.net_report import NetReport

            self.net = NetReport()
        return self.net

    def on_net_truth(self, values):
        """ground_truth/net (issue 28): its values (contract NET_TRUTH_LABELS)."""
        if not self.done:
            self._net().on_truth(values)

    def on_net_relative(self, t: float, d: float, r: float):
        if not self.done:
            self._net().on_relative(t, d, r)

    def on_net_locked(self, locked: bool):
        if not self.done:
            self._net().on_locked(locked)

    def on_filtered_covariance(self, var_n: float, var_e: float):
        self._est_sig = (math.sqrt(max(var_n, 0.0)), math.sqrt(max(var_e, 0.0)))

    def on_truth(self, t: float, eta, nu, actions=None) -> None:
        if self._t_first is None:
            self._t_first = t
            self._wall_first = self.wall()
        self.sim_time = t
        sp = self.metrics.on_truth(t, eta)
        if t + 1e-9 >= self._next_trace:
            self._next_trace = t + 0.1 - 1e-6
            row = self._trace_row(t, eta, nu, sp)
            self.trace.append(row)
            if self._trace_file is not None:
                self._trace_file.write(self._trace_line(row))
        if self.flight is not None:
            self.flight.on_truth(t, eta, nu, self.dp_state)
        if actions is not None:
            if self._stream is not None:
                self._stream_tick(t, actions)
            self._run_events(t, actions)

    def after_truth(self, t: float, eta) -> None:
        """The status line (1 per status_period_s) and the end of the run: after on_truth (and
        the node-loss tick) of the same ground truth."""
        if t + 1e-9 >= self._next_status:
            p = self.status_period_s
            self._next_status = math.floor(t / p + 1e-9 + 1) * p
            if self.psi_hat is not None:
                self.psi_hat_samples += 1
            st = dict(self.dp_state)
            st['time'] = t
            if st.get('mode') != 'dp':
                st.update(
                    estimate_n=float(eta[0]),
                    estimate_e=float(eta[1]),
                    estimate_d=float(eta[2]),
                    estimate_yaw_deg=math.degrees(eta[3]),
                )
            line = status_line(st)
            self.lines.append(line)
            if self.print_status:
                print(line, flush=True)
        if self.duration_s > 0 and t >= self.duration_s - 1e-9:
            self.done = True

    def _trace_row(self, t, eta, nu, sp) -> list:
        spv = sp if sp is not None else [NAN] * 4
        st = self.dp_state
        ref = [
            st.get('reference_n', NAN),
            st.get('reference_e', NAN),
            st.get('reference_d', NAN),
            math.radians(st['reference_yaw_deg']) if 'reference_yaw_deg' in st else NAN,
        ]
        w = [st.get(k, NAN) for k in ('wrench_x', 'wrench_y', 'wrench_z', 'wrench_n')]
        ps = list(self.psi_hat) if self.psi_hat is not None else [NAN] * c.N_PSI
        # the controller's feedback (EKF estimate, or truth with truth feedback)
        est = [
            st.get('estimate_n', NAN),
            st.get('estimate_e', NAN),
            st.get('estimate_d', NAN),
            math.radians(st['estimate_yaw_deg']) if 'estimate_yaw_deg' in st else NAN,
        ]
        alarm = float(st.get('position_alarm', NAN))
        return [t, *eta, *spv, *nu, *ref, *w, *ps, *est, *self._est_sig, alarm]

    # ---------------------------------------------------------------- scenario
    def _stream_tick(self, t, actions):
        """The cmd_vel stream: the velocity on every ground truth until its end, then a zero."""
        vel, t_end = self._stream
        if t_end is not None and t + 1e-9 >= t_end:
            self._stream = None
            actions.cmd_vel(t, [0.0, 0.0, 0.0, 0.0])
        else:
            actions.cmd_vel(t, vel)

    def _run_events(self, t, actions):
        if self._pending is not None:
            if not self._pending.done():
                return
            ok, text = self._pending.outcome()
            self._pending = None
            if self.events[0].kind in mission.FLIGHT_KINDS:  # recorded, not tried again
                ev = self.events.pop(0)
                self.outcomes.append([ev.t, ev.kind, bool(ok), str(text)])
                if not ok:
                    self.log('warn', f'operator action {ev.kind} refused: {text}')
            elif not ok:
                self.log('warn', f'operator action refused: {text}; retrying in {RETRY_S:g} s')
                self._retry_at = t + RETRY_S
                return
            else:
                self.events.pop(0)
        if not self.events or t + 1e-9 < self.events[0].t or t < self._retry_at:
            return
        ev = self.events[0]
        if ev.kind not in mission.EVENT_KINDS:
            self.log('error', f'unknown scenario event {ev.kind}')
            self.events.pop(0)
            return
        if not actions.ready(ev.kind):
            return
        if ev.kind in ('enable', 'disable'):
            self.log('info', f'[{t:.2f} s] dp {"on" if ev.kind == "enable" else "off"}')
        elif ev.kind == 'setpoint':
            n, e, d, yaw = ev.value
            self.log('info', f'[{t:.2f} s] setpoint {n} {e} {d} {yaw} deg')
        elif ev.kind == 'current':
            self.log('info', f'[{t:.2f} s] current {list(ev.value)} N')
        else:
            self.log('info', f'[{t:.2f} s] {ev.kind} {ev.value if ev.value is not None else ""}')
        if ev.kind == 'cmd_vel':
            vel, dur = [float(x) for x in ev.value[:4]], ev.value[4]
            self._stream = (vel, None if dur is None else t + float(dur))
            actions.cmd_vel(t, vel)
            self.events.pop(0)
            self.outcomes.append([ev.t, ev.kind, True, 'published'])
            return
        self._pending = actions.start(t, ev)
        if self._pending is None:
            self.events.pop(0)
            if ev.kind in mission.FLIGHT_KINDS:
                self.outcomes.append([ev.t, ev.kind, True, 'published'])

    # ---------------------------------------------------------------- trace
    def _trace_header(self) -> str:
        return ','.join(TRACE_COLUMNS + ('metrics_from_s',)) + '\n'

    def _trace_line(self, row) -> str:
        return ','.join(f'{x:.6g}' for x in row) + f',{self.scenario.metrics_from_s:g}\n'

    def open_trace(self, path: str):
        """Write the trace CSV to `path` while the run goes (the memory keeps only the newest
        TRACE_ROWS_KEPT rows); write_trace(path) closes it."""
        self._trace_path = os.path.abspath(path)
        self._trace_file = open(path, 'w')
        self._trace_file.write(self._trace_header())
        for row in self.trace:
            self._trace_file.write(self._trace_line(row))

    def write_trace(self, path: str):
        """The trace CSV: closes the file of open_trace(path), else writes the rows in memory
        (the newest TRACE_ROWS_KEPT)."""
        if self._trace_file is not None and os.path.abspath(path) == self._trace_path:
            self._trace_file.close()
            self._trace_file = None
            return
        with open(path, 'w') as f:
            f.write(self._trace_header())
            for row in self.trace:
                f.write(self._trace_line(row))

    # ---------------------------------------------------------------- report
    def report(self, controller: str, extra: Optional[dict] = None) -> dict:
        now = self.wall()
        t0 = self._t_first or 0.0
        w0 = self._wall_first or now
        # wall_time_s: wall seconds while the simulation ran (first to last ground truth);
        # startup_wall_s: process start (imports, node construction, discovery) until then
        r = dict(
            controller=controller,
            scenario=self.scenario.name,
            sim_time_s=float(self.sim_time - t0),
            sim_end_s=float(self.sim_time),
            wall_time_s=float(now - w0),
            startup_wall_s=float(w0 - self.wall_start),
        )
        sc = self.scenario
        m = self.metrics.report(sc.metrics_from_s, sc.checkpoints_s)  # as scripts/plot.py
        rng = m.pop('psi_hat_range')
        r.update(m)
        r['ekf_sensors'] = mission.ekf_sensor_report(self.ekf_diag)
        r['psi_labels'] = list(c.PSI_LABELS)
        r['psi_hat_history'] = dict(
            samples_1hz=self.psi_hat_samples,
            **rng,
            note='full history at 10 Hz in the --trace CSV (psi_* columns)',
        )
        if self.net is not None:
            r['net'] = self.net.report(self.sim_time)
        if extra:
            r.update(extra)
        return r


class NodeLossPolicy:
    """What the launcher does when a supervised node process dies, without ROS (the calls go
    through ``operator_node.NodeLossResponse``; policy in docs/architecture.md "When a node
    dies"):

    * at once: ``thrusters off`` (unless the allocator is the lost node) and ``dp off`` (unless
      it is the controller): zero thrust without waiting for a watchdog, and no adaptation
      while nothing acts;
    * when every lost node is back: ``thrusters on`` (DP stays off: zero thrust); with policy
      ``hold`` also ``dp hold`` (retried until the controller has fresh odometry), which latches
      the current position as the setpoint (braking a moving vehicle). With ``off`` DP
      re-engages only by operator command (``rovctl dp on`` / ``rovctl hold``).
    * neither re-engaging call goes out before ``thrusters/applied`` has shown zero thrust since
      the loss (when something publishes it: the simulator does under the launcher). A
      respawned allocator answers in about a second, and in lockstep the sim steps one frame
      per ``lockstep_timeout_s`` meanwhile: without this, DP could be back before the plant had
      integrated a single zero (the dead allocator's last command stays applied for at most
      the sim's ``command_timeout_s``, then the plant gets zero in any case).

    The queue holds [label, deadline] on ``wall`` time. Per ground truth the caller sets
    ``sim_t``, reports the answer of the call in flight (``answered`` / ``abandoned``, or
    waits while ``call_timed_out`` is false) and starts the call ``next_call`` names. Every
    step is in ``events`` (sim time, wall time, text) for the report and goes to ``log``.
    """

    CALL_TIMEOUT_S = 1.0  # wall: a call to a dead (still discovered) server is abandoned
    REENGAGE = ('thrusters on', 'dp hold')  # the calls that wait for zero thrust (see above)
    RETRY_S = 0.5
    GIVE_UP_S = 120.0
    LOSS_DEADLINE_S = 5.0

    def __init__(
        self,
        policy: str = 'off',
        log: Callable[[str], None] = print,
        wall: Callable[[], float] = time.monotonic,
        wall_start: float = 0.0,
    ):
        if policy not in ('off', 'hold'):
            raise ValueError(f'node-loss policy {policy!r}: off or hold')
        self.policy = policy
        self.log_fn = log
        self.wall = wall
        self.wall_start = wall_start
        self.lost = set()
        self.queue = collections.deque()  # [label, deadline_wall]
        self.pending = None  # (label, started_wall)
        self.retry_at = 0.0
        self.events = collections.deque(maxlen=200)
        self.sim_t = 0.0
        self.kills = []  # drills: dict(node, t_kill, wall_kill, t_zero, wall_zero)
        self.loss_t = None  # sim time of the last loss
        self.zero_since_loss = True
        self._waiting_logged = False

    def _log(self, text):
        self.events.append((round(self.sim_t, 3), round(self.wall() - self.wall_start, 3), text))
        self.log_fn(text)

    def node_died(self, name: str):
        self.lost.add(name)
        self.loss_t, self.zero_since_loss, self._waiting_logged = self.sim_t, False, False
        self._log(f'node {name} died: thrusters gate off, DP off')
        self.queue.clear()
        deadline = self.wall() + self.LOSS_DEADLINE_S
        if name != c.NODE_ALLOCATOR:
            self.queue.append(['thrusters off', deadline])
        if name != c.NODE_CONTROLLER:
            self.queue.append(['dp off', deadline])

    def node_back(self, name: str):
        self.lost.discard(name)
        self._log(f'node {name} respawned')
        if self.lost:
            return
        deadline = self.wall() + self.GIVE_UP_S
        self.queue.append(['thrusters on', deadline])
        if self.policy == 'hold':
            self.queue.append(['dp hold', deadline])

    def mark_kill(self, name: str):
        """A drill (launch.py --kill): measure the time to zero thrust on thrusters/applied."""
        self.kills.append(
            dict(
                node=name, t_kill=self.sim_t, wall_kill=self.wall(), t_zero=None, zero_after_s=None
            )
        )

    def on_applied(self, t: float, u):
        """thrusters/applied: the commands the plant integrated in the frame of stamp t."""
        if np.any(u):
            return
        if not self.zero_since_loss and t >= self.loss_t:
            self.zero_since_loss = True
        for k in self.kills:
            if k['t_zero'] is None and t >= k['t_kill']:
                k['t_zero'] = t
                k['wall_zero'] = self.wall()
                k['zero_after_s'] = t - k['t_kill']
                k['zero_after_wall_s'] = k['wall_zero'] - k['wall_kill']
                self._log(f'thrust zero {k["zero_after_s"]:.3f} s after the kill of {k["node"]}')

    def answered(self, ok: bool, message: str, now: float) -> bool:
        """The answer of the call in flight; True: it succeeded (nothing more this tick)."""
        label = self.pending[0]
        self.pending = None
        if ok:
            self._log(f'{label}: {message or "ok"}')
            self.queue.popleft()
            return True
        self.retry_at = now + self.RETRY_S
        return False

    def call_timed_out(self, now: float) -> bool:
        return now - self.pending[1] > self.CALL_TIMEOUT_S

    def abandoned(self, now: float):
        """The call in flight timed out (its server died): try again at once."""
        self.pending = None
        self.retry_at = now

    def next_call(self, now: float, ready, zero_seen) -> Optional[str]:
        """The label of the call to start now (then in flight), or None; only without a call
        in flight. ``ready(label)``: its service is there; ``zero_seen()``: nothing publishes
        thrusters/applied (then zero thrust is not waited for)."""
        if not self.queue or now < self.retry_at:
            return None
        label, deadline = self.queue[0]
        if now > deadline:
            self._log(f'{label}: gave up (no answer before its deadline)')
            self.queue.popleft()
            return None
        if label in self.REENGAGE and not (self.zero_since_loss or zero_seen()):
            if not self._waiting_logged:
                self._log(f'{label}: waiting for zero thrust on {c.TOPIC_THRUSTERS_APPLIED}')
                self._waiting_logged = True
            return None
        if ready(label):
            self.pending = (label, now)
            return label
        return None

    def summary(self) -> dict:
        keep = ('node', 't_kill', 't_zero', 'zero_after_s', 'zero_after_wall_s')
        return dict(
            policy=self.policy,
            kills=[{k: v for k, v in kill.items() if k in keep} for kill in self.kills],
            events=[list(e) for e in self.events],
        )
