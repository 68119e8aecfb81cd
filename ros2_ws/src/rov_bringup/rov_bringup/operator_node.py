"""Operator node: executes a scenario through the standard interfaces, prints live status, reports.

ROS I/O only; the scenario definitions and the metrics live in `mission.py`. It does what an
operator at the Aqueous-style GUI does: `dp/enable` (std_srvs/SetBool) at the engage time,
setpoints on `dp/setpoint` (geometry_msgs/PoseStamped), current changes through the sim's
`set_parameters` service (what `ros2 param set` calls). Time is sim time: actions fire on the
ground-truth stamps.
"""

import collections
import math
import os
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from rov_bringup import mission
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.node_utils import LeanNode, Param, ParamSet

#: trace rows (10 Hz) and status lines (1 per status_period_s) kept in memory: 10 and 2 minutes
TRACE_ROWS_KEPT = 6000
STATUS_LINES_KEPT = 120


#: a dp/state time beyond this (s) is system time (a vehicle through the bridge), not sim time
SYSTEM_TIME_S = 1.0e8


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


SPECS = [Param('status_period_s', 1.0, 'sim seconds between status lines', lo=0.05, hi=3600.0)]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, []


class OperatorNode(LeanNode):
    def __init__(
        self,
        scenario: mission.Scenario,
        duration_s: float = 0.0,
        print_status: bool = True,
        **kwargs,
    ):
        # a tool node: no parameter services (each service costs the in-process executor time)
        kwargs.setdefault('start_parameter_services', False)
        # it works on message stamps, so it needs no /clock subscription of its own
        kwargs.setdefault('parameter_overrides', [Parameter('use_sim_time', value=False)])
        super().__init__(c.NODE_OPERATOR, **kwargs)
        self.params = ParamSet(self, SPECS)
        self.scenario = scenario
        self.duration_s = float(duration_s)
        self.print_status = print_status
        self.events = scenario.all_events()
        # the --report metrics (mission.RunMetrics: also what scripts/plot.py computes from a
        # recording); dp_state is its newest dp/state
        self.metrics = mission.RunMetrics()
        self.recorder = self.metrics.recorder
        self.done = False
        self.sim_time = 0.0
        self.psi_hat = None
        self.psi_hat_samples = 0  # 1 Hz samples of psi_hat (the full history: --trace)
        self.lines = collections.deque(maxlen=STATUS_LINES_KEPT)  # the newest status lines
        self._next_status = 0.0
        self._pending = None  # in-flight service future
        self._retry_at = -1.0
        self._wall_start = time.monotonic()
        self._t_first = None
        self._wall_first = None
        self._next_trace = 0.0
        # 10 Hz rows of TRACE_COLUMNS: the newest TRACE_ROWS_KEPT in memory; the whole run
        # goes to the file of open_trace() as it runs
        self.trace = collections.deque(maxlen=TRACE_ROWS_KEPT)
        self._trace_file = None
        self._trace_path = None
        self._est_sig = (float('nan'), float('nan'))  # N, E std of odometry/filtered (trace)

        # the per-frame streams arrive serialized (raw: rov_msgs_py.cdr; no message objects)
        self.create_subscription(
            Odometry, c.TOPIC_GROUND_TRUTH, self._on_truth, c.QOS_TRUTH, raw=True
        )
        self.create_subscription(DiagnosticStatus, c.TOPIC_DP_STATE, self._on_state, c.QOS_LATCHED)
        # the EKF's per-sensor counts for the report (ekf_sensors)
        self.ekf_diag = {}
        self._ekf_status_name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        self.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diagnostics, c.QOS_DIAGNOSTICS
        )
        self.create_subscription(
            Float64MultiArray, c.TOPIC_DP_ESTIMATES, self._on_estimates, c.QOS_LATCHED
        )
        self.create_subscription(
            JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND, raw=True
        )
        self.node_loss = None  # NodeLossResponse, made by enable_node_loss_response()
        self.sp_pub = self.create_publisher(PoseStamped, c.TOPIC_SETPOINT, c.QOS_COMMAND)
        self.enable_cli = self.create_client(SetBool, c.SRV_DP_ENABLE, qos_profile=c.QOS_SERVICE)
        self.sim_param_cli = self.create_client(
            SetParameters, f'{c.NODE_SIM}/set_parameters', qos_profile=c.QOS_SERVICE
        )

    def _on_diagnostics(self, msg):
        for st in msg.status:
            if st.name == self._ekf_status_name:
                self.ekf_diag = {kv.key: kv.value for kv in st.values}

    # ---------------------------------------------------------------- start-up
    def connected(self) -> bool:
        """True once the services the scenario needs are discovered (dp/enable, sim params)."""
        return self.enable_cli.service_is_ready() and self.sim_param_cli.service_is_ready()

    def enable_node_loss_response(self, policy: str):
        """The --multiprocess launcher's part: act through the ROS interfaces when a node process
        dies (NodeLossResponse) and measure the zero-thrust time on thrusters/applied."""
        self.node_loss = NodeLossResponse(self, policy)
        self.create_subscription(
            JointState,
            c.TOPIC_THRUSTERS_APPLIED,
            self.node_loss.on_applied,
            c.QOS_COMMAND,
            raw=True,
        )
        return self.node_loss

    def set_sim_parameter(self, name, value):
        """Future of a SetParameters call on the sim (e.g. paused=False releases the run)."""
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.sim_param_cli.call_async(req)

    @property
    def dp_state(self) -> dict:
        return self.metrics.dp_state

    @dp_state.setter
    def dp_state(self, st: dict):
        self.metrics.dp_state = st

    # ---------------------------------------------------------------- callbacks
    def _on_state(self, msg):
        # also the error against the reference model, paired with the truth of the same stamp
        self.metrics.on_state(cv.dp_state_from_msg(msg))

    def _on_est(self, msg):
        cov = msg.pose.covariance
        self._est_sig = (math.sqrt(max(cov[0], 0.0)), math.sqrt(max(cov[7], 0.0)))

    def _on_estimates(self, msg):
        try:
            self.psi_hat = [v for v in cv.estimates_from_msg(msg).values()]
            self.metrics.on_estimates(self.psi_hat)
        except cv.MessageError as e:
            self.get_logger().warn(f'estimates: {e}')

    def _on_cmd(self, data):
        try:
            t, u, _, _ = cv.thruster_command_from_cdr(data)
        except cv.MessageError:
            return
        self.metrics.on_command(t, u)

    def _on_truth(self, data):
        try:
            t, eta, _nu, _, _ = cv.odometry_from_cdr(data)
        except cv.MessageError as e:
            self.get_logger().warn(f'ground truth: {e}')
            return
        if self._t_first is None:
            self._t_first = t
            self._wall_first = time.monotonic()
        self.sim_time = t
        sp = self.metrics.on_truth(t, eta)
        if t + 1e-9 >= self._next_trace:
            self._next_trace = t + 0.1 - 1e-6
            spv = sp if sp is not None else [float('nan')] * 4
            st = self.dp_state
            nan = float('nan')
            ref = [
                st.get('reference_n', nan),
                st.get('reference_e', nan),
                st.get('reference_d', nan),
                math.radians(st['reference_yaw_deg']) if 'reference_yaw_deg' in st else nan,
            ]
            w = [st.get(k, nan) for k in ('wrench_x', 'wrench_y', 'wrench_z', 'wrench_n')]
            ps = list(self.psi_hat) if self.psi_hat is not None else [nan] * c.N_PSI
            # the controller's feedback (EKF estimate, or truth with truth feedback)
            est = [
                st.get('estimate_n', nan),
                st.get('estimate_e', nan),
                st.get('estimate_d', nan),
                math.radians(st['estimate_yaw_deg']) if 'estimate_yaw_deg' in st else nan,
            ]
            alarm = float(st.get('position_alarm', nan))
            row = [t, *eta, *spv, *_nu, *ref, *w, *ps, *est, *self._est_sig, alarm]
            self.trace.append(row)
            if self._trace_file is not None:
                self._trace_file.write(self._trace_line(row))
        self._run_events(t)
        if self.node_loss is not None:
            self.node_loss.tick(t)
        if t + 1e-9 >= self._next_status:
            self._next_status = (
                math.floor(t / self.params['status_period_s'] + 1e-9 + 1)
                * self.params['status_period_s']
            )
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

    # ---------------------------------------------------------------- scenario
    def _run_events(self, t):
        if self._pending is not None:
            if not self._pending.done():
                return
            res = self._pending.result()
            self._pending = None
            ok = getattr(res, 'success', True)
            if hasattr(res, 'results'):
                ok = all(r.successful for r in res.results)
            if not ok:
                self.get_logger().warn(f'operator action refused: {res}; retrying in 0.5 s')
                self._retry_at = t + 0.5
                return
            self.events.pop(0)
        if not self.events or t + 1e-9 < self.events[0].t or t < self._retry_at:
            return
        ev = self.events[0]
        if ev.kind in ('enable', 'disable'):
            if not self.enable_cli.service_is_ready():
                return
            self.get_logger().info(f'[{t:.2f} s] dp {"on" if ev.kind == "enable" else "off"}')
            self._pending = self.enable_cli.call_async(SetBool.Request(data=ev.kind == 'enable'))
        elif ev.kind == 'setpoint':
            n, e, d, yaw = ev.value
            self.get_logger().info(f'[{t:.2f} s] setpoint {n} {e} {d} {yaw} deg')
            self.sp_pub.publish(cv.setpoint_to_msg(t, [n, e, d, math.radians(yaw)]))
            self.events.pop(0)
        elif ev.kind == 'current':
            if not self.sim_param_cli.service_is_ready():
                return
            self.get_logger().info(f'[{t:.2f} s] current {list(ev.value)} N')
            req = SetParameters.Request(
                parameters=[
                    Parameter(
                        'current_force_ned', value=[float(x) for x in ev.value]
                    ).to_parameter_msg()
                ]
            )
            self._pending = self.sim_param_cli.call_async(req)
        else:
            self.get_logger().error(f'unknown scenario event {ev.kind}')
            self.events.pop(0)

    # ---------------------------------------------------------------- report
    TRACE_COLUMNS = (
        (
            't',
            'n',
            'e',
            'd',
            'psi',
            'sp_n',
            'sp_e',
            'sp_d',
            'sp_psi',
            'u',
            'v',
            'w',
            'r',
            'ref_n',
            'ref_e',
            'ref_d',
            'ref_psi',
            'tau_x',
            'tau_y',
            'tau_z',
            'tau_n',
        )
        + tuple(f'psi_{x}' for x in c.PSI_LABELS)
        + ('est_n', 'est_e', 'est_d', 'est_psi', 'est_sig_n', 'est_sig_e', 'position_alarm')
    )

    def _trace_header(self) -> str:
        return ','.join(self.TRACE_COLUMNS + ('metrics_from_s',)) + '\n'

    def _trace_line(self, row) -> str:
        return ','.join(f'{x:.6g}' for x in row) + f',{self.scenario.metrics_from_s:g}\n'

    def open_trace(self, path: str):
        """Write the trace CSV to `path` while the run goes (before the first ground truth; the
        memory keeps only the newest TRACE_ROWS_KEPT rows); write_trace(path) closes it."""
        self._trace_path = os.path.abspath(path)
        self._trace_file = open(path, 'w')
        # the estimate's N and E standard deviations (est_sig_* columns)
        self.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_est, c.QOS_ODOM)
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

    def report(self, controller: str, extra: dict = None) -> dict:
        now = time.monotonic()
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
            startup_wall_s=float(w0 - self._wall_start),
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
        if extra:
            r.update(extra)
        return r


class NodeLossResponse:
    """What the launcher does through the ROS interfaces when a supervised node process dies
    (rov_bringup/supervisor.py restarts it; policy in docs/architecture.md "When a node dies"):

    * at once: ``thrusters/enable false`` (unless the allocator is the lost node) and
      ``dp/enable false`` (unless it is the controller): zero thrust without waiting for a
      watchdog, and no adaptation while nothing acts;
    * when every lost node is back: ``thrusters/enable true`` (DP stays off: zero thrust); with
      policy ``hold`` also ``dp/hold`` (retried until the controller has fresh odometry), which
      latches the current position as the setpoint (braking a moving vehicle). With ``off`` DP
      re-engages only by operator command (``rovctl dp on`` / ``rovctl hold``).
    * neither re-engaging call goes out before ``thrusters/applied`` has shown zero thrust since
      the loss (when something publishes it: the simulator does under the launcher). A
      respawned allocator answers in about a second, and in lockstep the sim steps one frame
      per ``lockstep_timeout_s`` meanwhile: without this, DP could be back before the plant had
      integrated a single zero (the dead allocator's last command stays applied for at most
      the sim's ``command_timeout_s``, then the plant gets zero in any case).

    Every step is logged and kept in ``events`` (sim time, wall time, text) for the report.
    """

    CALL_TIMEOUT_S = 1.0  # wall: a call to a dead (still discovered) server is abandoned
    REENGAGE = ('thrusters on', 'dp hold')  # the calls that wait for zero thrust (see above)
    RETRY_S = 0.5
    GIVE_UP_S = 120.0

    def __init__(self, node, policy: str = 'off'):
        if policy not in ('off', 'hold'):
            raise ValueError(f'node-loss policy {policy!r}: off or hold')
        self.node = node
        self.policy = policy
        self.thr_cli = node.create_client(
            SetBool, c.SRV_THRUSTERS_ENABLE, qos_profile=c.QOS_SERVICE
        )
        self.hold_cli = node.create_client(Trigger, c.SRV_DP_HOLD, qos_profile=c.QOS_SERVICE)
        self.lost = set()
        self.queue = collections.deque()  # [label, client, request, deadline_wall]
        self.pending = None  # (action, future, started_wall)
        self.retry_at = 0.0
        self.events = collections.deque(maxlen=200)
        self.sim_t = 0.0
        self.kills = []  # drills: dict(node, t_kill, wall_kill, t_zero, wall_zero)
        self.loss_t = None  # sim time of the last loss
        self.zero_since_loss = True
        self._waiting_logged = False

    def _log(self, text):
        wall = time.monotonic() - self.node._wall_start
        self.events.append((round(self.sim_t, 3), round(wall, 3), text))
        self.node.get_logger().warn(text)

    def node_died(self, name: str):
        self.lost.add(name)
        self.loss_t, self.zero_since_loss, self._waiting_logged = self.sim_t, False, False
        if name == c.NODE_CONTROLLER:  # its last latched dp/state no longer holds
            self.node.dp_state = dict(self.node.dp_state, mode='lost')
        self._log(f'node {name} died: thrusters gate off, DP off')
        self.queue.clear()
        deadline = time.monotonic() + 5.0
        if name != c.NODE_ALLOCATOR:
            self.queue.append(
                ['thrusters off', self.thr_cli, SetBool.Request(data=False), deadline]
            )
        if name != c.NODE_CONTROLLER:
            self.queue.append(
                ['dp off', self.node.enable_cli, SetBool.Request(data=False), deadline]
            )

    def node_back(self, name: str):
        self.lost.discard(name)
        self._log(f'node {name} respawned')
        if self.lost:
            return
        deadline = time.monotonic() + self.GIVE_UP_S
        self.queue.append(['thrusters on', self.thr_cli, SetBool.Request(data=True), deadline])
        if self.policy == 'hold':
            self.queue.append(['dp hold', self.hold_cli, Trigger.Request(), deadline])

    def mark_kill(self, name: str):
        """A drill (launch.py --kill): measure the time to zero thrust on thrusters/applied."""
        self.kills.append(
            dict(
                node=name,
                t_kill=self.sim_t,
                wall_kill=time.monotonic(),
                t_zero=None,
                zero_after_s=None,
            )
        )

    def on_applied(self, data):
        try:
            t, u, _, _ = cv.thruster_command_from_cdr(data)
        except cv.MessageError:
            return
        if np.any(u):
            return
        if not self.zero_since_loss and t >= self.loss_t:
            self.zero_since_loss = True
        for k in self.kills:
            if k['t_zero'] is None and t >= k['t_kill']:
                k['t_zero'] = t
                k['wall_zero'] = time.monotonic()
                k['zero_after_s'] = t - k['t_kill']
                k['zero_after_wall_s'] = k['wall_zero'] - k['wall_kill']
                self._log(f'thrust zero {k["zero_after_s"]:.3f} s after the kill of {k["node"]}')

    def tick(self, t: float):
        self.sim_t = t
        now = time.monotonic()
        if self.pending is not None:
            action, fut, started = self.pending
            if fut.done():
                self.pending = None
                res = fut.result()
                if res is not None and res.success:
                    self._log(f'{action[0]}: {res.message or "ok"}')
                    self.queue.popleft()
                    return
                self.retry_at = now + self.RETRY_S
            elif now - started > self.CALL_TIMEOUT_S:
                action[1].remove_pending_request(fut)
                self.pending = None
                self.retry_at = now
            else:
                return
        if not self.queue or now < self.retry_at:
            return
        action = self.queue[0]
        label, client, req, deadline = action
        if now > deadline:
            self._log(f'{label}: gave up (no answer before its deadline)')
            self.queue.popleft()
            return
        if label in self.REENGAGE and not self._zero_seen():
            if not self._waiting_logged:
                self._log(f'{label}: waiting for zero thrust on {c.TOPIC_THRUSTERS_APPLIED}')
                self._waiting_logged = True
            return
        if client.service_is_ready():
            self.pending = (action, client.call_async(req), now)

    def _zero_seen(self) -> bool:
        """Zero thrust applied since the loss, or nothing publishes thrusters/applied."""
        return self.zero_since_loss or self.node.count_publishers(c.TOPIC_THRUSTERS_APPLIED) == 0

    def summary(self) -> dict:
        keep = ('node', 't_kill', 't_zero', 'zero_after_s', 'zero_after_wall_s')
        return dict(
            policy=self.policy,
            kills=[{k: v for k, v in kill.items() if k in keep} for kill in self.kills],
            events=[list(e) for e in self.events],
        )
