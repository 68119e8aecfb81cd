"""The headless twin: the suite's cores in the one-process graph's lockstep order, without rclpy.

``simulate(cfg) -> report`` (cfg: the launcher's option names, argparse or LaunchConfig) writes
the same report and 10 Hz trace as ``./scripts/run`` with the same options; ``run(cfg) -> exit
code`` is the launcher's ``--engine headless``. It runs as fast as it can whatever ``--speed``
says (the report keeps the value: the graph's closed loop is the same at any speed). The order
it follows and what only the graph can show: docs/architecture.md "The headless twin".
"""

import collections
import json
import math
import os
import sys
import time
from typing import Optional

import numpy as np

from rov_bringup import mission
from rov_bringup.operator_core import OperatorCore
from rov_dp_controller.allocator_core import AllocatorCore
from rov_msgs_py import contract as c
from rov_msgs_py import params as pm
from rov_msgs_py import values as mv
from rov_msgs_py.setpoint import validate_setpoint

NS = 1_000_000_000


# ------------------------------------------------------------------------------------------
# parameters: what the graph's nodes would get
# ------------------------------------------------------------------------------------------
def node_values(entries, fqn: str, specs) -> dict:
    """The values a node ``fqn`` with the Param ``specs`` starts on from the parameter files'
    ``entries`` (params.read_params_file of each, in load order: later files win, as with rcl),
    integers coerced where doubles are declared (as node_utils.ParamSet does)."""
    by_name = {s.name: s for s in specs}
    vals = {s.name: pm.plain(s.default) for s in specs}
    for file_entries in entries:
        for pattern, params in file_entries:
            if not pm.matches(pattern, fqn):
                continue
            for k, v in params.items():
                s = by_name.get(k)
                if s is not None:
                    vals[k] = pm.plain(pm.coerce(s, v))
    return vals


def node_schemas() -> dict:
    """{node name: (Param list, cross checks)} of the simulated run's nodes: the pure parameter
    modules the nodes declare from (what their param_schema() returns)."""
    from rov_bringup import operator_core
    from rov_dp_controller import allocator_params, controller_params
    from rov_ekf import ekf_params
    from rov_sim import sim_params

    return {
        c.NODE_SIM: (sim_params.SPECS, sim_params.CROSS_CHECKS),
        c.NODE_EKF: (ekf_params.SPECS, ekf_params.CROSS_CHECKS),
        c.NODE_CONTROLLER: (controller_params.controller_specs(), controller_params.CROSS_CHECKS),
        c.NODE_ALLOCATOR: (allocator_params.allocator_specs(), []),
        c.NODE_OPERATOR: (operator_core.SPECS, []),
    }


class ParameterProblems(ValueError):
    """Values the run's parameter files give its nodes that the nodes would refuse: one line
    each (rov_msgs_py.params.check_files), as the launcher prints them."""

    def __init__(self, lines):
        super().__init__('\n'.join(lines))
        self.lines = list(lines)


def resolve(
    per_node: dict,
    user_files=(),
    namespace: str = c.DEFAULT_NAMESPACE,
    label: str = 'run',
) -> dict:
    """{node name: {param: value}} the run's nodes start on: the packaged YAML files, the run's
    overrides ``per_node`` (suite.run_overrides) and the operator's --params files, in the
    order the launcher gives them to rcl; checked as the launcher checks them
    (ParameterProblems, the overrides named "<label> overrides")."""
    from rov_bringup import suite

    override = suite.write_override_file(per_node)
    try:
        files = suite.config_files() + [override] + list(user_files)
        ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
        sch = node_schemas()  # in the launcher's order of the nodes (its lines name the first)
        schemas = {f'{ns}/{n}': sch[n] for n in suite.run_node_names()}
        problems = pm.check_files(files, schemas, user_files=list(user_files))
        if problems:
            raise ParameterProblems([ln.replace(override, f'{label} overrides') for ln in problems])
        entries = [pm.read_params_file(f) for f in files]
        return {
            fqn.rsplit('/', 1)[-1]: node_values(entries, fqn, sc[0]) for fqn, sc in schemas.items()
        }
    finally:
        os.unlink(override)


# ------------------------------------------------------------------------------------------
# what the messages do to the values (convert.*_to_msg / *_from_msg, without message objects)
# ------------------------------------------------------------------------------------------
_ZERO8 = np.zeros((8, 8))
_yaw_q = mv.yaw_to_quaternion
_q_yaw = mv.quaternion_to_yaw
_ns_to_time = mv.ns_to_time


def truth_values(t_ns: int, truth):
    """ground_truth/odometry of a SimCore Truth as its subscribers decode it -> (t, eta, nu,
    P8, stamp_ns): the heading through the quaternion (the 6-DOF plant's full attitude)."""
    e0, e1, e2, e3 = truth.eta.tolist()
    q = _yaw_q(e3) if truth.quaternion is None else tuple(map(float, truth.quaternion))
    eta = np.array((e0, e1, e2, _q_yaw(*q)))
    nu = np.array(truth.nu.tolist()[:4])
    return _ns_to_time(t_ns), eta, nu, _ZERO8, t_ns


def odometry_values(ns: int, x, P):
    """odometry/filtered of the filter output (x, P) at ns as the controller decodes it: the
    heading through the quaternion, the pose and twist blocks of P."""
    x0, x1, x2, x3, x4, x5, x6, x7 = x.tolist()[:8]
    eta = np.array((x0, x1, x2, _q_yaw(*_yaw_q(x3))))
    nu = np.array((x4, x5, x6, x7))
    P8 = np.zeros((8, 8))
    P8[:4, :4] = P[:4, :4]
    P8[4:, 4:] = P[4:8, 4:8]
    return _ns_to_time(ns), eta, nu, P8, ns


def sensor_values(m, rho: float, p_atm: float):
    """(t, z, R) of a SimCore Sample as the EKF node decodes its message (the pressure with the
    sim's default density and the EKF's ``water_density`` / ``atmospheric_pressure_pa``)."""
    t = _ns_to_time(m.t_ns)
    v = m.values
    if m.name == 'usbl':
        sh, sv = max(float(v[1]) ** 2, 1e-12), max(float(v[2]) ** 2, 1e-12)
        p3 = v[0]
        z = np.array((float(p3[0]), float(p3[1]), float(p3[2])))
        return t, z, np.array(((sh, 0.0, 0.0), (0.0, sh, 0.0), (0.0, 0.0, sv)))
    if m.name == 'dvl':
        s2 = max(float(v[1]) ** 2, 1e-12)
        v3 = v[0]
        z = np.array((float(v3[0]), float(v3[1]), float(v3[2])))
        return t, z, np.array(((s2, 0.0, 0.0), (0.0, s2, 0.0), (0.0, 0.0, s2)))
    if m.name == 'depth':
        p = mv.depth_to_pressure(float(v[0]))
        var = (float(v[1]) * c.SEAWATER_DENSITY * c.GRAVITY) ** 2
        k = rho * c.GRAVITY
        return t, mv.pressure_to_depth(p, rho, p_atm), var / (k * k)
    psi = _q_yaw(*_yaw_q(float(v[0])))
    return t, psi, max(float(v[1]) ** 2, 1e-12)


def health_values(effort, stuck):
    """thrusters/health as its subscribers decode it: the efforts, the stuck commands (the
    message carries them only when one is nonzero)."""
    e = np.array([float(x) for x in effort])
    p = [float(x) for x in stuck]
    return e, np.array(p) if any(x != 0.0 for x in p) else np.zeros(len(p))


def wire_state(mode: str, values: dict) -> dict:
    """A dp/state as its subscribers decode it (convert.dp_state_to_msg: floats as '%.6f',
    the rest as str; dp_state_from_msg: back to float where it parses)."""
    out = {'mode': mode}
    for k, x in values.items():
        s = f'{x:.6f}' if isinstance(x, float) else str(x)
        try:
            out[k] = float(s)
        except ValueError:
            out[k] = s
    out['mode'] = mode
    return out


# ------------------------------------------------------------------------------------------
# the lockstep
# ------------------------------------------------------------------------------------------
class _Call:
    """A scenario action's service call (OperatorCore's call in flight): answered when the
    twin has handled it, after the clock of its frame (before the next ground truth)."""

    def __init__(self):
        self.answer = None  # (ok, text)

    def done(self) -> bool:
        return self.answer is not None

    def outcome(self):
        return self.answer


#: the scenario actions that are messages (no answer)
MESSAGE_KINDS = ('setpoint', 'goto', 'path', 'cmd_vel')
#: the queued messages (Twin._queue)
WRENCH, STATE, COMMAND, ENABLED, DIAGNOSTICS, ODOMETRY, NET_LOCKED, NET_RELATIVE = range(8)
DIAG_PERIOD_NS = NS  # the EKF's /diagnostics timer (1 Hz, created at t = 0)
TICK_PERIOD_NS = NS // 10  # the controller's odometry watchdog (10 Hz)


class Twin:
    """The suite of one run (a scenario, the per-node parameter values of :func:`resolve`) on
    its cores, wired in the one-process graph's order (docs/architecture.md "The data walk";
    the order each step of :meth:`frame` follows is the executor's, measured callback by
    callback).

    Per frame k: the sim steps to t_k (its inner-step sensors go to the EKF on the previous
    clock), the operator takes the ground truth (and, with truth feedback, the controller),
    thrusters/health and the frame's sensors follow, then /clock = t_k; the operator's actions
    of this truth (service calls, setpoints) are handled after the clock, then the timers: the
    allocator's, the controller's watchdog, the EKF's 1 Hz diagnostics and the EKF's output,
    whose odometry runs the controller, the allocator and the command back to the sim."""

    def __init__(self, scenario, values: dict, duration_s: float, print_status: bool = False):
        from rov_dp_controller.supervisor import DpSupervisor
        from rov_ekf.core import EkfCore
        from rov_sim.core import SimCore

        self.scenario = scenario
        self.sim = SimCore(values[c.NODE_SIM])
        self.ekf = EkfCore(values[c.NODE_EKF])
        self.ctl = DpSupervisor(values[c.NODE_CONTROLLER], ack_when_off=True)
        self.alloc = AllocatorCore(values[c.NODE_ALLOCATOR])
        self.op = OperatorCore(
            scenario,
            duration_s=duration_s,
            status_period_s=values[c.NODE_OPERATOR]['status_period_s'],
            print_status=print_status,
        )
        ctl_p, ekf_p = values[c.NODE_CONTROLLER], values[c.NODE_EKF]
        self.truth_feedback = ctl_p['odometry_topic'] == c.TOPIC_GROUND_TRUTH
        self.rho, self.p_atm = ekf_p['water_density'], ekf_p['atmospheric_pressure_pa']
        # the model-aided filter takes thrusters/achieved_wrench (after the controller)
        self.model_aided = ekf_p['process_model'] == 'model-aided'
        self._current_spec = next(
            s for s in node_schemas()[c.NODE_SIM][0] if s.name == 'current_force_ned'
        )
        self._ctl_specs = {s.name: s for s in node_schemas()[c.NODE_CONTROLLER][0]}
        self.clock_ns = 0  # the nodes' clock: the last /clock
        self.tracing = False  # the operator's odometry/filtered subscription (est_sig columns)
        self._actions = []  # the operator's actions of this truth: handled after the clock
        # the messages published and not yet taken, in publish order: the executor runs their
        # callbacks first in, first out (one process: the publish order)
        self._queue = collections.deque()
        self._state = None  # the newest dp/state + dp/estimates (latched, depth 1)
        self._state_taken = True
        self._next_diag = DIAG_PERIOD_NS
        self._next_tick = TICK_PERIOD_NS
        # the operator flies (operator_node.FlightIO): dp/wrench, the controller's /rosout
        self.flying = any(e.kind in mission.FLIGHT_KINDS for e in scenario.events)
        # the net (issue 28): the EKF node's estimator on the forward DVL's beams, the
        # controller's side of net/relative and net/locked (rov_msgs_py.net_convert)
        self.net_est = self.net_rx = None
        if self.sim.net is not None and ekf_p['net_relative']:
            from rov_ekf.net_relative import NetRelativeEstimator, params_from
            from rov_msgs_py.net_convert import NetReceiver

            self.net_est = NetRelativeEstimator(params_from(ekf_p))
            self.net_rx = NetReceiver()
        self.net_estimates = []  # what the controller was handed (NetEstimate), in order

    # the operator's actions (OperatorCore's ``actions``): every service is there
    def ready(self, kind) -> bool:
        return True

    def start(self, t, ev):
        call = None if ev.kind in MESSAGE_KINDS else _Call()  # a message, no answer
        self._actions.append((ev, call))
        return call

    def cmd_vel(self, t, vel):
        """dp/cmd_vel from the operator's ground-truth callback (handled after the clock)."""
        self._actions.append((mission.Event(t, 'cmd_vel', tuple(vel)), None))

    # -------------------------------------------------------------- messages
    def _emit(self, events):
        """The supervisor's events as the controller node publishes them (LOG and SETPOINT,
        the parameter mirror, reach no core)."""
        q = self._queue
        for ev in events:
            kind = ev[0]
            if kind == 'wrench':
                q.append((WRENCH, ev[1], ev[2]))
            elif kind == 'setpoint':  # the parameter mirror (controller_node._mirror)
                self.ctl.params['setpoint'] = list(ev[1])
            elif kind == 'mode':
                p = self.ctl.params
                p['mode'], p['depth_hold'], p['heading_hold'] = ev[1], bool(ev[2]), bool(ev[3])
            elif kind == 'log' and ev[1] != 'info' and self.flying:  # its /rosout
                self.op.on_controller_log(ev[1], ev[2])
            elif kind == 'state':
                self._state = (ev[2], ev[3], ev[4])
                self._state_taken = False
                q.append((STATE,))
            elif kind == 'enabled':
                q.append((ENABLED, ev[1]))

    def _drain(self):
        """Run the callbacks of the queued messages (and of those they publish) in order."""
        q = self._queue
        while q:
            m = q.popleft()
            kind = m[0]
            if kind == WRENCH:  # dp/wrench: the allocator (and a flying operator)
                stamp_ns, tau = m[1], m[2]  # float64 [X, Y, Z, N]: the values the message carries
                if self.flying:
                    self.op.on_wrench(_ns_to_time(stamp_ns), tau)
                q.append(
                    (
                        COMMAND,
                        self.alloc.on_wrench(self.clock_ns, stamp_ns, _ns_to_time(stamp_ns), tau),
                    )
                )
            elif kind == STATE:  # latched, depth 1: the operator takes the newest once
                if not self._state_taken:
                    self._state_taken = True
                    mode, values, est = self._state
                    self.op.on_state(wire_state(mode, values))
                    self.op.on_estimates([float(x) for x in est])
            elif kind == COMMAND:  # the operator, the sim; the achieved wrench: the controller
                out = m[1]
                t = _ns_to_time(out.stamp_ns)
                self.op.on_command(t, out.u)
                self.sim.on_command(out.stamp_ns, out.u)
                self.ctl.on_achieved(t, out.tau)
                if self.model_aided:
                    self.ekf.on_wrench(self.clock_ns * 1e-9, t, out.tau)
            elif kind == ENABLED:  # dp/enabled: the allocator
                out = self.alloc.on_dp_enabled(m[1], self.clock_ns)
                if out is not None:
                    q.append((COMMAND, out))
            elif kind == DIAGNOSTICS:  # the EKF's status: the operator, the controller
                kv = m[1]
                self.op.on_ekf_diagnostics(kv)
                alarm = (kv['position_alarm'] == 'True', kv.get('position_alarm_reason', ''))
                self._emit(self.ctl.on_position_alarm(alarm))
            elif kind == NET_LOCKED:  # net/locked: the operator, the controller
                self.op.on_net_locked(m[1])
                self._on_net(self.net_rx.on_locked(m[1]))
            elif kind == NET_RELATIVE:  # net/relative: the operator, the controller
                self.op.on_net_relative(*m[1][:3])
                self._on_net(self.net_rx.on_relative(*m[1]))
            elif kind == ODOMETRY:  # odometry/filtered: the controller, the operator's trace
                odom = m[1]
                if not self.truth_feedback:
                    self._odometry(odom)
                if self.tracing:
                    self.op.on_filtered_covariance(odom[3][0, 0], odom[3][1, 1])

    # -------------------------------------------------------------- the EKF
    def _sensors(self, samples):
        now = self.clock_ns * 1e-9
        for m in samples:
            t, z, R = sensor_values(m, self.rho, self.p_atm)
            for ev in self.ekf.on_sensor(m.name, now, t, z, R):
                if ev.kind == 'diagnostics':  # at once: an alarm edge, a lasting rejection
                    self._queue.append((DIAGNOSTICS, dict(ev.status.values)))

    def _net_frame(self, f):
        """The forward DVL's samples of a frame through the EKF node's estimator (its Range
        messages carry float32): net/locked on a change, then net/relative while locked; the
        frame's ground_truth/net to the operator."""
        from rov_msgs_py import net_convert as nc

        self.op.on_net_truth(nc.net_truth_values(f.t_ns, f.net_truth))
        if self.net_est is None:
            return
        for s in f.net:
            ranges = [nc.range_wire(r) for r in s.ranges]
            est = self.net_est.update(_ns_to_time(s.t_ns), ranges)
            if est.event:
                self._queue.append((NET_LOCKED, est.locked))
            if est.locked:
                wire = nc.net_relative_values(s.t_ns, est.distance_m, est.rel_heading_rad, est.cov)
                self._queue.append((NET_RELATIVE, wire))

    def _on_net(self, est):
        self.net_estimates.append(est)
        on_net = getattr(self.ctl, 'on_net', None)  # the net_follow mode (rov_dp_controller)
        if on_net is not None:
            self._emit(on_net(est) or [])

    def _odometry(self, odom):
        t, eta, nu, P8, stamp_ns = odom
        self._emit(self.ctl.on_odometry(self.clock_ns, t, eta, nu, P8, stamp_ns))

    def _run_actions(self):
        for ev, call in self._actions:
            if ev.kind in ('enable', 'disable'):  # dp/enable (std_srvs/SetBool)
                ok, text, events = self.ctl.enable(self.clock_ns, ev.kind == 'enable')
                call.answer = (ok, text)
                self._emit(events)
            elif ev.kind == 'setpoint':  # dp/setpoint: the yaw through its quaternion
                n, e, d, yaw = ev.value
                psi = _q_yaw(*_yaw_q(float(math.radians(yaw))))
                try:
                    eta_r = validate_setpoint([float(n), float(e), float(d), psi])
                except ValueError as err:
                    self._emit(self.ctl.on_setpoint_error(str(err)))
                else:
                    self._emit(self.ctl.on_setpoint(eta_r))
            elif ev.kind in mission.FLIGHT_KINDS:
                self._run_flight(ev, call)
            elif ev.kind == 'current':  # the sim's set_parameters, checked as its ParamSet does
                value = [float(x) for x in ev.value]
                reason = self._current_spec.check(value)
                call.answer = (reason is None, reason or 'ok')
                if reason is None:
                    self.sim.set_param('current_force_ned', value)
        self._actions.clear()

    def _run_flight(self, ev, call):
        """A flying action as the controller node handles it (operator_flight.FlightIO)."""
        ctl, now = self.ctl, self.clock_ns
        p = ctl.params
        if ev.kind in ('mode', 'param'):  # SetParameters: one parameter after the other
            reasons = [r for r in map(self._set_param, mission.flight_params(ev)) if r]
            call.answer = (not reasons, '; '.join(reasons) or 'ok')
        elif ev.kind == 'hold':
            ok, text, events = ctl.hold(now)
            call.answer = (ok, text)
            self._emit(events)
        elif ev.kind == 'goto':  # the goal through its PoseStamped (setpoint_from_msg)
            n, e, d, yaw = ev.value
            psi = _q_yaw(*_yaw_q(float(math.radians(yaw))))
            try:
                goal = validate_setpoint([float(n), float(e), float(d), psi])
            except ValueError as err:
                self._emit(ctl.on_input_error('goto', str(err)))
            else:
                self._emit(ctl.goto(now, goal, speed=p['goto_speed'])[2])
        elif ev.kind == 'path':
            from rov_dp_controller.controller_params import path_heading_args

            wp = np.array([[float(x) for x in q] for q in ev.value], dtype=float).reshape(-1, 3)
            heading, value = path_heading_args(p)
            self._emit(ctl.follow_path(now, wp, p['path_speed'], heading, value)[2])
        else:  # cmd_vel
            self._emit(ctl.on_cmd_vel(now, np.array([float(x) for x in ev.value[:4]])))

    def _set_param(self, pair):
        """One controller parameter set as its ParamSet does (the spec, the cross checks on the
        staged set, then the change applied) -> None or the reason."""
        from rov_dp_controller.controller_params import CROSS_CHECKS

        name, value = pair
        ctl = self.ctl
        spec = self._ctl_specs.get(name)
        if spec is None:
            return f'parameter {name} is not declared'
        v = pm.plain(pm.coerce(spec, value))
        reason = f'{name} is read-only at run time' if spec.read_only else spec.check(v)
        staged = dict(ctl.params, **{name: v})
        for cc in CROSS_CHECKS:
            if reason is None and cc.at_run_time and name in cc.names:
                reason = cc.check(dict(staged))
        if reason is None and name in ('setpoint', 'workspace_min', 'workspace_max'):
            reason = ctl.check_setpoint(staged)
        if reason is None and name == 'mode':
            reason = ctl.check_mode_param(self.clock_ns, staged)
        if reason is not None:
            return reason
        ctl.params[name] = v
        if name == 'mode':
            self._emit(ctl.apply_mode_param(self.clock_ns))
        else:
            self._emit(ctl.param_changed(name, v))
        return None

    # -------------------------------------------------------------- one frame
    def start_up(self):
        """The nodes' first messages: the controller's dp/enabled (off) and dp/state, the
        allocator's zero for DP off."""
        self._emit(self.ctl.start())
        self._drain()

    def frame(self, f) -> bool:
        """One SimCore frame through the graph -> False once the operator is done."""
        for samples in f.substep_sensors:  # on the previous clock
            self._sensors(samples)
        t_ns = f.t_ns
        truth = truth_values(t_ns, f.truth)
        op = self.op
        op.on_truth(truth[0], truth[1], truth[2], self)
        op.after_truth(truth[0], truth[1])
        if op.done:
            return False
        if self.truth_feedback:  # the controller's own ground-truth subscription
            self._odometry(truth)
        if f.health is not None:  # thrusters/health (latched): the allocator, the controller
            effort, stuck = health_values(*f.health)
            self.alloc.on_health(effort, stuck)
            self._emit(self.ctl.on_health(effort, stuck))
        self._sensors(f.sensors)
        if f.net_truth is not None:  # the forward DVL's beams, ground_truth/net
            self._net_frame(f)
        self.clock_ns = t_ns
        self._run_actions()  # queued before what the truth's callbacks published
        self._drain()
        if t_ns == 0:  # timers created at t = 0 first fire one period later
            return True
        # the timers of this clock tick, then what they published
        out = self.alloc.on_timer(t_ns)
        if out is not None:
            self._queue.append((COMMAND, out))
        if t_ns >= self._next_tick:
            self._next_tick += TICK_PERIOD_NS
            self._emit(self.ctl.tick(t_ns))
        if t_ns >= self._next_diag:
            self._next_diag += DIAG_PERIOD_NS
            self._queue.append((DIAGNOSTICS, dict(self.ekf.diagnostics(t_ns * 1e-9).values)))
        _events, xP = self.ekf.on_timer(t_ns)
        if xP is not None:
            self._queue.append((ODOMETRY, odometry_values(t_ns, *xP)))
        self._drain()
        return True

    def run(self):
        self.start_up()
        f = self.sim.first_frame()
        while self.frame(f):
            f = self.sim.frame()


#: launcher options that only the graph has (what only the graph can show)
GRAPH_ONLY = (
    ('multiprocess', '--multiprocess'),
    ('kill', '--kill'),
    ('record', '--record'),
    ('foxglove', '--foxglove'),
    ('console', '--console'),
)


def problem(cfg) -> Optional[str]:
    """Why the launcher options ``cfg`` cannot run headless, else None."""
    for attr, opt in GRAPH_ONLY:
        if getattr(cfg, attr, None):
            return f'{opt} needs the graph (--engine graph)'
    if getattr(cfg, 'vehicle', 'sim') != 'sim':
        return '--engine headless runs the simulated suite (not --vehicle bridge)'
    scenario = mission.get_scenario(cfg.scenario)
    if mission.run_duration(scenario, cfg.duration) <= 0:
        return (
            f'--engine headless needs a length: --duration S ({scenario.name} runs until stopped)'
        )
    return None


def simulate(cfg) -> dict:
    """A run of the launcher's options ``cfg`` (its argparse / LaunchConfig names) without ROS
    -> the report, also written to cfg.report (and the trace to cfg.trace) as the launcher
    writes them."""
    from rov_bringup import suite

    wall0 = time.monotonic()
    reason = problem(cfg)
    if reason:
        raise ValueError(reason)
    scenario = mission.get_scenario(cfg.scenario)
    duration = mission.run_duration(scenario, cfg.duration)
    per_node = suite.run_overrides(
        scenario,
        noise=cfg.noise,
        seed=cfg.seed,
        speed=cfg.speed,
        controller=cfg.controller,
        plant=cfg.plant,
        faults=cfg.faults,
        thruster_health=cfg.thruster_health,
    )
    user = [os.path.abspath(p) for p in cfg.params]
    for f in user:
        if not os.path.exists(f):
            raise ParameterProblems([f'parameter file not found: {f}'])
    values = resolve(per_node, user, cfg.namespace, scenario.name)
    twin = Twin(scenario, values, duration, print_status=not cfg.quiet)
    twin.op.wall_start = wall0
    if cfg.trace:  # written as the run goes
        twin.op.open_trace(cfg.trace)
        twin.tracing = True
    try:
        twin.run()
    finally:
        if cfg.trace:
            twin.op.write_trace(cfg.trace)
    op = twin.op
    ctl = op.dp_state.get('controller') or cfg.controller or 'unknown'
    rep = op.report(
        ctl,
        extra=dict(
            noise=cfg.noise or scenario.noise,
            seed=cfg.seed,
            speed=cfg.speed,
            multiprocess=False,
            duration_requested_s=duration,
            **({'faults': list(cfg.faults)} if cfg.faults else {}),
            **({'thruster_health': True} if cfg.thruster_health else {}),
        ),
    )
    if cfg.report:
        with open(cfg.report, 'w') as f:
            json.dump(rep, f, indent=2)
    return rep


def run(cfg) -> int:
    """The launcher's ``--engine headless``: :func:`simulate` -> the exit code (0; 2: options
    the twin cannot run, said in one line on stderr)."""
    reason = problem(cfg)
    if reason:
        print(f'[launch] {reason}', file=sys.stderr, flush=True)
        return 2
    try:
        rep = simulate(cfg)
    except ParameterProblems as e:  # no run on a value that was asked for and refused
        for line in e.lines:
            print(f'[launch] {line}', file=sys.stderr, flush=True)
        return 2
    if cfg.report:
        print(
            f'[launch] report written to {cfg.report}: ne_mean_m={rep["ne_mean_m"]} '
            f'heading_rms_deg={rep["heading_rms_deg"]} sim {rep["sim_time_s"]:.1f} s in '
            f'{rep["wall_time_s"]:.1f} s wall (headless)',
            flush=True,
        )
    return 0


#: report fields measured on the wall clock: they differ between any two runs
WALL_FIELDS = ('wall_time_s', 'startup_wall_s')


def flat(x, prefix=''):
    """(dotted field name, value) of every leaf of a report."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from flat(v, f'{prefix}.{k}' if prefix else k)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from flat(v, f'{prefix}[{i}]')
    else:
        yield prefix, x


def differences(a: dict, b: dict, rtol: float = 1e-9, skip=WALL_FIELDS) -> list:
    """[(field, value a, value b)] of two reports: numbers further apart than ``rtol``
    (relative), anything else unequal; the ``skip`` fields (wall clock) are left out."""
    fa, fb = dict(flat(a)), dict(flat(b))
    out = []
    for k in sorted(set(fa) | set(fb)):
        if k.split('.')[0].split('[')[0] in skip:
            continue
        va, vb = fa.get(k, '<missing>'), fb.get(k, '<missing>')
        num = (int, float)
        if isinstance(va, num) and isinstance(vb, num) and not isinstance(va, bool):
            if va == vb or (math.isnan(va) and math.isnan(vb)):
                continue
            if abs(va - vb) <= rtol * max(abs(va), abs(vb)):
                continue
        elif va == vb:
            continue
        out.append((k, va, vb))
    return out


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--scenario', default='station-keeping')
    ap.add_argument('--plant', default=None)
    ap.add_argument('--controller', default=None)
    ap.add_argument('--duration', type=float, default=None)
    ap.add_argument('--speed', type=float, default=0.0)
    ap.add_argument('--noise', default=None)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--faults', nargs='+', action='extend', default=[])
    ap.add_argument('--thruster-health', action='store_true')
    ap.add_argument('--params', action='append', default=[])
    ap.add_argument('--report', default=None)
    ap.add_argument('--trace', default=None)
    ap.add_argument('--quiet', action='store_true')
    ap.add_argument('--namespace', default=c.DEFAULT_NAMESPACE)
    a = ap.parse_args(argv)
    rep = simulate(a)
    print(
        f'[headless] ne_mean_m={rep["ne_mean_m"]} sim {rep["sim_time_s"]:.1f} s in '
        f'{rep["wall_time_s"]:.2f} s wall',
        file=sys.stderr,
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
