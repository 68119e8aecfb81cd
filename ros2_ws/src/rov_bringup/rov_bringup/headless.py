"""The headless twin: the suite's cores in the one-process graph's lockstep order, without rclpy.

``run(cfg) -> report`` (cfg: the launcher's argparse names) writes the same report and 10 Hz
trace as ``./scripts/run`` with the same options (docs/architecture.md "The data walk").
"""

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
from rov_msgs_py import convert as cv
from rov_msgs_py import params as pm

NS = 1_000_000_000


# ------------------------------------------------------------------------------------------
# parameters: what the graph's nodes would get
# ------------------------------------------------------------------------------------------
def node_values(files, fqn: str, specs) -> dict:
    """The values a node ``fqn`` with the Param ``specs`` starts on from the parameter files
    (in load order: later files win, as with rcl), integers coerced where doubles are declared
    (node_utils.ParamSet)."""
    by_name = {s.name: s for s in specs}
    vals = {s.name: pm.plain(s.default) for s in specs}
    for path in files:
        for pattern, params in pm.read_params_file(path):
            if not pm.matches(pattern, fqn):
                continue
            for k, v in params.items():
                s = by_name.get(k)
                if s is not None:
                    vals[k] = pm.plain(pm.coerce(s, v))
    return vals


def _specs():
    """{node name: Param specs} (temporary: the node modules' lists)."""
    from rov_bringup import operator_node
    from rov_dp_controller import allocator_params, controller_node
    from rov_ekf import ekf_node
    from rov_sim import sim_node

    return {
        c.NODE_SIM: sim_node.SPECS,
        c.NODE_EKF: ekf_node.SPECS,
        c.NODE_CONTROLLER: controller_node._specs(),
        c.NODE_ALLOCATOR: allocator_params.allocator_specs(),
        c.NODE_OPERATOR: operator_node.SPECS,
    }


def _config_files():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return [
        os.path.join(root, 'rov_sim', 'config', 'sim.yaml'),
        os.path.join(root, 'rov_ekf', 'config', 'ekf.yaml'),
        os.path.join(root, 'rov_dp_controller', 'config', 'controller.yaml'),
        os.path.join(root, 'rov_dp_controller', 'config', 'allocator.yaml'),
    ]


def _override_file(per_node: dict) -> str:
    import tempfile

    import yaml

    doc = {'/**': {'ros__parameters': {'use_sim_time': True}}}
    for name, p in per_node.items():
        doc[f'/**/{name}'] = {'ros__parameters': p}
    f = tempfile.NamedTemporaryFile('w', prefix='rov_twin_', suffix='.yaml', delete=False)
    yaml.safe_dump(doc, f)
    f.close()
    return f.name


def resolve(per_node: dict, user_files=(), namespace: str = c.DEFAULT_NAMESPACE) -> dict:
    """{node name: {param: value}} the run's nodes start on (packaged YAML + overrides +
    the operator's --params files)."""
    override = _override_file(per_node)
    try:
        files = _config_files() + [override] + list(user_files)
        ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
        return {n: node_values(files, f'{ns}/{n}', s) for n, s in _specs().items()}
    finally:
        os.unlink(override)


# ------------------------------------------------------------------------------------------
# the graph's nodes without ROS (temporary replicas until the cores land)
# ------------------------------------------------------------------------------------------
class _Sim:
    """SimNode's frame: plant, sensors, faults, the command in force."""

    def __init__(self, p):
        from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle
        from rov_sim.dynamics import Paper4DofPlant
        from rov_sim.faults import FaultInjector
        from rov_sim.plant6dof import SixDofPlant
        from rov_sim.sensors import SensorSuite

        self.p = p
        self.dt_ns = int(round(p['dt'] * NS))
        self.frame_ns = int(round(p['frame_period_s'] * NS))
        self.substeps = self.frame_ns // self.dt_ns
        self.vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
        pose = p['initial_pose']
        eta0 = [pose[0], pose[1], pose[2], math.radians(pose[3])]
        self.six = p['plant'] == '6dof'
        if self.six:
            cur = p['current_velocity_ned'] if not p['current_from_force'] else [0.0, 0.0, 0.0]
            self.plant = SixDofPlant(
                self.vehicle,
                current_ned=cur,
                eta0=eta0,
                current_sigma=p['current_gm_sigma'],
                current_tau_s=p['current_gm_tau_s'],
                tether_ned=p['tether_force_ned'],
                tether_sigma=p['tether_gm_sigma_n'],
                tether_tau_s=p['tether_gm_tau_s'],
                seed=p['seed'],
                thruster_dynamics=p['thruster_dynamics'],
            )
            if p['current_from_force']:
                self.plant.set_current(p['current_force_ned'])
        else:
            self.plant = Paper4DofPlant(self.vehicle, p['current_force_ned'], eta0)
        self.sensors = SensorSuite(
            p['noise'], p['seed'], usbl_transceiver_ned=p['usbl_transceiver_ned']
        )
        inj = FaultInjector.from_specs(list(p['faults']), seed=p['seed'])
        self.faults = inj if inj.faults else None
        self._thrust_gain = None
        self._health_sent = None
        self.k = 0
        self.cmd_u = None
        self.cmd_ns = None
        self.timeout_ns = p['command_timeout_s'] * NS
        self.rank = {n: i for i, n in enumerate(c.SENSOR_FUSION_ORDER)}

    @property
    def t_ns(self) -> int:
        return self.k * self.dt_ns

    def on_cmd(self, stamp_ns: int, u):
        self.cmd_u = np.asarray(u, dtype=float)
        self.cmd_ns = min(stamp_ns, self.t_ns)

    def set_current(self, value):
        self.plant.set_current(value)

    def _command(self):
        t = self.t_ns
        if self.cmd_u is None or t - self.cmd_ns > self.timeout_ns:
            return np.zeros(c.N_THRUSTERS)
        return self.cmd_u

    def _step(self):
        u = self._command()
        f = self.faults
        if f is not None and f.has_thruster_faults:
            t = self.t_ns
            gain = f.thrust_gain(t)
            if self._thrust_gain is None or not np.array_equal(gain, self._thrust_gain):
                self.plant.set_thrust_gain(gain)
                self._thrust_gain = gain
            u = f.apply_command(t, u)
        self.plant.step(self.dt_ns / NS, u)
        self.k += 1

    def sensors_due(self, frame: bool):
        t_ns = self.t_ns
        f = self.faults
        spoof = frame and f is not None and f.spoof_faults
        if t_ns < self.sensors.next_event_ns and not spoof:
            return []
        eta, nu = self.plant.eta, self.plant.nu
        ms = self.sensors.sample(t_ns, eta, nu) if t_ns >= self.sensors.next_event_ns else []
        if f is not None:
            ms = f.apply_sensors(ms)
            if spoof:
                ms = ms + f.spoof_fixes(t_ns, eta)
        if len(ms) > 1:
            ms = sorted(ms, key=lambda m: self.rank[m.name])
        return ms

    def health(self):
        """(effort, stuck) when thrusters/health would be published in this frame, else None."""
        if self.faults is None or not self.p['publish_thruster_health']:
            return None
        effort, stuck = self.faults.health(self.t_ns)
        if self._health_sent is not None and (
            np.array_equal(effort, self._health_sent[0])
            and np.array_equal(stuck, self._health_sent[1])
        ):
            return None
        self._health_sent = (effort, stuck)
        return effort, stuck

    def truth(self):
        """(t, eta, nu, P8, stamp_ns) of the ground truth as its subscribers decode it
        (convert.odometry_to_cdr / odometry_from_cdr: the heading through the quaternion)."""
        e, n = self.plant.eta, self.plant.nu
        q = tuple(map(float, self.plant.quaternion)) if self.six else _yaw_q(float(e[3]))
        eta = np.array([float(e[0]), float(e[1]), float(e[2]), _q_yaw(*q)])
        nu = np.array([float(n[0]), float(n[1]), float(n[2]), float(n[3])])
        t_ns = self.t_ns
        return cv.ns_to_time(t_ns), eta, nu, _ZERO8, t_ns


_ZERO8 = np.zeros((8, 8))
_yaw_q = cv.yaw_to_quaternion
_q_yaw = cv.quaternion_to_yaw


def _odometry(ns: int, x, P):
    """odometry/filtered of the filter state (x, P) at ns as the controller decodes it
    (convert.odometry_to_cdr / odometry_from_cdr: the heading through the quaternion, the
    pose and twist blocks of P)."""
    eta = np.array([float(x[0]), float(x[1]), float(x[2]), _q_yaw(*_yaw_q(float(x[3])))])
    nu = np.array([float(x[4]), float(x[5]), float(x[6]), float(x[7])])
    P8 = np.zeros((8, 8))
    P8[:4, :4] = P[:4, :4]
    P8[4:, 4:] = P[4:8, 4:8]
    return cv.ns_to_time(ns), eta, nu, P8, ns


def _measurement_values(m, rho, p_atm):
    """(sensor, t, z, R) of a sim measurement as the EKF decodes its message."""
    t = cv.ns_to_time(m.t_ns)
    if m.name == 'usbl':
        sh = max(float(m.sigma[0]) ** 2, 1e-12)
        sv = max(float(m.sigma[2]) ** 2, 1e-12)
        z = np.array([float(m.value[0]), float(m.value[1]), float(m.value[2])])
        return 'usbl', t, z, np.diag([sh, sh, sv])
    if m.name == 'dvl':
        s2 = max(float(np.max(m.sigma)) ** 2, 1e-12)
        z = np.array([float(m.value[0]), float(m.value[1]), float(m.value[2])])
        return 'dvl', t, z, np.diag([s2, s2, s2])
    if m.name == 'depth':
        sig = float(m.sigma[0])
        p = cv.depth_to_pressure(float(m.value[0]))
        var = (sig * c.SEAWATER_DENSITY * c.GRAVITY) ** 2
        k = rho * c.GRAVITY
        return 'depth', t, cv.pressure_to_depth(p, rho, p_atm), var / (k * k)
    psi = cv.quaternion_to_yaw(*cv.yaw_to_quaternion(float(m.value[0])))
    return 'compass', t, psi, float(max(float(m.sigma[0]) ** 2, 1e-12))


class _Ekf:
    """EkfNode's data path: sensor checks, the filter, the rejection runs, the report counts."""

    def __init__(self, p):
        from rov_ekf.ekf import MODEL_AIDED, SENSORS, DpEkf
        from rov_ekf.ekf import warm_up as warm_up_kernels
        from rov_ekf.rejections import RejectionMonitor

        self.p = p
        self.SENSORS = SENSORS
        vehicle = None
        if p['process_model'] == MODEL_AIDED:
            from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

            vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
        kw = {}
        if p['extra_states_sigma'] > 0.0:
            kw['extra_sigma'] = p['extra_states_sigma']
        if p['extra_states_init_sigma'] > 0.0:
            kw['init_extra_sigma'] = p['extra_states_init_sigma']
        self.ekf = DpEkf(
            accel_sigma=p['accel_noise_sigma'],
            yaw_accel_sigma=p['yaw_accel_noise_sigma'],
            accel_sigma_aided=p['accel_noise_sigma_aided'],
            aided_ramp_s=p['aided_ramp_s'],
            gates={s: p[f'{s}.gate'] for s in SENSORS},
            buffer_s=p['buffer_s'],
            init_vel_sigma=p['init_velocity_sigma'],
            process_model=p['process_model'],
            vehicle=vehicle,
            extra_states=p['extra_states'],
            **kw,
        )
        for s in SENSORS:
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
        self.ekf.set_usbl_recovery(
            window_s=p['usbl.recovery_window_s'],
            min_fixes=p['usbl.recovery_min_fixes'],
            gate=p['usbl.recovery_gate'],
            alarm_count=p['usbl.alarm_count'],
            alarm_hold_s=p['usbl.alarm_hold_s'],
        )
        self.ekf.dvl_pair_recovery = p['dvl.pair_recovery']
        warm_up_kernels()
        self.rejections = RejectionMonitor()
        self.future_drops = {s: 0 for s in SENSORS}
        self.alarm_published = False
        self.fn = {
            'dvl': self.ekf.update_dvl,
            'usbl': self.ekf.update_usbl,
            'depth': self.ekf.update_depth,
            'compass': self.ekf.update_heading,
        }
        self.rho = p['water_density']
        self.p_atm = p['atmospheric_pressure_pa']

    def on_sensor(self, sensor, t, z, R, now) -> bool:
        """One decoded sensor message at node time ``now`` (s) -> True when the node would
        publish /diagnostics at once (a lasting rejection, a position alarm edge)."""
        p = self.p
        if sensor == 'usbl' and not p['usbl.delay_compensation'] and now > 0.0:
            t = max(t, now)
        lim = p['max_future_s']
        if lim > 0.0 and now > 0.0 and t > now + lim:
            self.future_drops[sensor] += 1
            return False
        was_init = self.ekf.initialized
        res = self.fn[sensor](t, z, R)
        diag = False
        if not was_init and self.ekf.initialized:
            pass
        elif 'duplicate' not in res.reason and 'not initialized' not in res.reason:
            line = self.rejections.on_sample(sensor, t, res.ok, res.reason)
            if line is not None and line[0] == 'warn':
                diag = True
        if sensor == 'usbl' and self.ekf.initialized:
            alarm = self.ekf.position_alarm()
            if alarm['active'] != self.alarm_published:
                diag = True
        return diag

    def diagnostics(self) -> dict:
        """The key/values of the EKF's /diagnostics status the operator and controller read."""
        e = self.ekf
        kv = {}
        for s in self.SENSORS:
            st = e.stats[s]
            kv[f'{s}_accepted'] = str(st.accepted)
            kv[f'{s}_rejected'] = str(st.rejected + self.future_drops[s])
            kv[f'{s}_gated'] = str(st.gated)
            kv[f'{s}_rejected_longest'] = str(self.rejections.longest(s)[0])
            kv[f'{s}_rejected_longest_s'] = f'{self.rejections.longest(s)[1]:.3f}'
        alarm = e.position_alarm()
        kv['position_alarm'] = str(alarm['active'])
        kv['position_alarm_reason'] = alarm['reason']
        kv['dvl_pair_recoveries'] = str(e.stats['dvl'].pair_recoveries)
        self.alarm_published = alarm['active']
        return kv

    def output(self, ns: int):
        """odometry/filtered at node time ns as the controller decodes it, or None."""
        if not self.ekf.initialized:
            return None
        x, P = self.ekf.predict_to(ns * 1e-9)
        return _odometry(ns, x, P)


def _wire_state(mode: str, v: dict) -> dict:
    """A dp/state dict as its subscribers decode it (convert.dp_state_to_msg / _from_msg)."""
    out = {'mode': mode}
    for k, x in v.items():
        s = f'{x:.6f}' if isinstance(x, float) else str(x)
        try:
            out[k] = float(s)
        except ValueError:
            out[k] = s
    out['mode'] = mode
    return out


class _Controller:
    """ControllerNode's data path (nominal: no fault heading, no stale odometry)."""

    def __init__(self, p):
        from rov_dp_controller.controller_node import FREEZE_AFTER_S, GZ_INDEX
        from rov_dp_controller.laws import GAIN_KEYS, make_law
        from rov_dp_controller.laws.adaptive_backstepping import warm_up
        from rov_dp_controller.reference_model import ReferenceModel
        from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

        self.p = p
        self.freeze_after = FREEZE_AFTER_S
        vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
        self.ref_model = ReferenceModel(p['ref_omega'], p['ref_zeta'])
        warm_up()
        d = {k: p[k] for k in GAIN_KEYS}
        pi = [float(x) for x in d['psi_hat_initial']]
        if p['gz_prior_from_vehicle']:
            pi[GZ_INDEX] = float(vehicle.g[2])
        d['psi_hat_initial'] = pi
        self.law = make_law(p['controller'], d)
        self.eta_r = cv.validate_setpoint(
            cv.setpoint_from_param(p['setpoint']), p['workspace_min'], p['workspace_max']
        )
        self.enabled = False
        self.mode = 'off'
        self.odom = None
        self.odom_rx_ns = None
        self.t_prev = None
        self.last_state_t = None
        self.achieved_wrench = None
        self.last_ref = None
        self.last_tau = np.zeros(4)
        self.last_cmd = None
        self.position_alarm = (False, '')
        self.adaptation_held = False
        self._sigma_high_since = None
        self.mw = np.asarray(p['max_wrench'])
        self.period = 1.0 / p['state_rate_hz']
        self.out = []  # ('state', dict, psi) / ('enabled', bool), in publish order

    def _state(self, t=None, force=False):
        from rov_msgs_py.kinematics import wrap_angle_array

        if t is None:
            t = self.odom[0] if self.odom is not None else 0.0
        if (
            not force
            and self.last_state_t is not None
            and self.last_state_t <= t < self.last_state_t + self.period - 1e-9
        ):
            return
        self.last_state_t = t
        v = {'controller': self.p['controller'], 'time': float(t)}
        alarm, why = self.position_alarm
        v['position_alarm'] = int(alarm)
        v['adaptation_held'] = int(self.adaptation_held)
        if alarm:
            v['position_alarm_reason'] = why
        if self.eta_r is not None:
            v.update(
                setpoint_n=float(self.eta_r[0]),
                setpoint_e=float(self.eta_r[1]),
                setpoint_d=float(self.eta_r[2]),
                setpoint_yaw_deg=math.degrees(self.eta_r[3]),
            )
        if self.enabled and self.last_ref is not None:
            r = self.last_ref[0]
            v.update(
                reference_n=float(r[0]),
                reference_e=float(r[1]),
                reference_d=float(r[2]),
                reference_yaw_deg=math.degrees(wrap_angle_array(r[3])),
            )
            w = self.last_tau
            v.update(
                wrench_x=float(w[0]),
                wrench_y=float(w[1]),
                wrench_z=float(w[2]),
                wrench_n=float(w[3]),
            )
            aw = getattr(self.law, 'aw_active', None)
            if aw is not None:
                v['anti_windup_dofs'] = int(sum(1 << i for i, a in enumerate(aw) if a))
        if self.odom is not None:
            eta = self.odom[1]
            v.update(
                estimate_n=float(eta[0]),
                estimate_e=float(eta[1]),
                estimate_d=float(eta[2]),
                estimate_yaw_deg=math.degrees(eta[3]),
            )
            if self.eta_r is not None:
                e = eta - self.eta_r
                v.update(
                    error_n=float(e[0]),
                    error_e=float(e[1]),
                    error_d=float(e[2]),
                    error_yaw_deg=math.degrees(wrap_angle_array(e[3])),
                    error_ne=float(math.hypot(e[0], e[1])),
                )
        self.out.append(
            ('state', _wire_state(self.mode, v), [float(x) for x in self.law.estimates])
        )

    def on_odom(self, t, eta, nu, P8, stamp_ns, now_ns):
        """-> the wrench (stamp_ns, tau) it publishes, or None."""
        self.odom = (t, eta, nu, stamp_ns)
        self.odom_rx_ns = now_ns
        if not self.enabled:
            self._state(t=t)
            return stamp_ns, np.zeros(4)
        if self.t_prev is None:
            dt = 0.0
        else:
            dt = t - self.t_prev
            if dt <= 0.0:
                return None
            if dt > 0.5:
                dt = 0.0
        self.t_prev = t
        ref = self.ref_model.step(self.eta_r, dt)
        self._hold(t, P8)
        if hasattr(self.law, 'set_achieved'):
            aw = self.achieved_wrench
            ok = (
                aw is not None
                and self.last_cmd is not None
                and abs(aw[0] - self.last_cmd[0]) <= 0.1
            )
            self.law.set_achieved(self.last_cmd[1] if ok else None, aw[1] if ok else None)
        tau = self.law.compute(eta, nu, ref, dt)
        self.last_cmd = (t, np.array(tau))
        tau = np.clip(tau, -self.mw, self.mw)
        self.last_ref, self.last_tau = ref, tau
        self._state(t=t)
        return stamp_ns, tau

    def _hold(self, t, P8):
        if not hasattr(self.law, 'adaptation_frozen'):
            return
        thr = self.p['freeze_adaptation_velocity_sigma']
        sig = math.sqrt(max(float(P8[4, 4]), float(P8[5, 5]), 0.0))
        if thr > 0.0 and sig > thr:
            if self._sigma_high_since is None:
                self._sigma_high_since = t
        else:
            self._sigma_high_since = None
        held = (
            self._sigma_high_since is not None and t - self._sigma_high_since >= self.freeze_after
        )
        self.adaptation_held = held
        self.law.adaptation_frozen = held

    def fresh(self, now_ns) -> bool:
        if self.odom is None or self.odom_rx_ns is None:
            return False
        return (now_ns - self.odom_rx_ns) * 1e-9 <= self.p['odom_timeout_s']

    def enable(self, on: bool, now_ns) -> bool:
        from rov_msgs_py.kinematics import J, wrap_angle_array

        if not on:
            if self.enabled:
                self.enabled = False
                self.t_prev = None
                self._mode('off')
                self.out.append(('enabled', False))
            return True
        if self.enabled:
            return True
        if not self.fresh(now_ns):
            return False
        t, eta, nu, _ = self.odom
        T = self.p['engage_brake_s']
        ws_min, ws_max = self.p['workspace_min'], self.p['workspace_max']

        def clamp(x):
            out = np.array(x, dtype=float)
            out[:3] = np.clip(out[:3], ws_min, ws_max)
            out[3] = wrap_angle_array(out[3])
            return out

        if T > 0.0:
            stop = self.ref_model.start_braking(eta, J(float(eta[3])) @ nu, T)
            self.eta_r = clamp(stop)
        else:
            self.eta_r = clamp(eta)
            self.ref_model.reset(eta)
        if self.p['reset_estimates_on_enable']:
            self.law.reset()
        self.t_prev = None
        self.last_cmd = None
        self.enabled = True
        self._mode('dp')
        self.out.append(('enabled', True))
        return True

    def _mode(self, mode):
        if mode != self.mode:
            self.mode = mode
            self._state(force=True)

    def on_setpoint(self, eta_r):
        self.eta_r = cv.validate_setpoint(eta_r, self.p['workspace_min'], self.p['workspace_max'])
        self.ref_model.end_braking()
        self._state(force=True)

    def on_diagnostics(self, kv: dict):
        a = (kv['position_alarm'] == 'True', kv.get('position_alarm_reason', ''))
        if a == self.position_alarm:
            return
        was = self.position_alarm[0]
        self.position_alarm = a
        if a[0] != was:
            self._state(force=True)


# ------------------------------------------------------------------------------------------
# the lockstep
# ------------------------------------------------------------------------------------------
class _Done:
    """A scenario action carried out by the twin: its answer comes with the next frame."""

    def __init__(self, ok=True, text='ok'):
        self.ok, self.text = ok, text

    def done(self) -> bool:
        return True

    def outcome(self):
        return self.ok, self.text


class Twin:
    """The suite of one run (scenario, per-node parameters) wired in the lockstep order."""

    def __init__(self, scenario, values: dict, duration_s: float, print_status=False):
        self.scenario = scenario
        self.v = values
        self.sim = _Sim(values[c.NODE_SIM])
        self.ekf = _Ekf(values[c.NODE_EKF])
        self.ctl = _Controller(values[c.NODE_CONTROLLER])
        self.alloc = AllocatorCore(values[c.NODE_ALLOCATOR])
        self.op = OperatorCore(
            scenario,
            duration_s=duration_s,
            status_period_s=values[c.NODE_OPERATOR]['status_period_s'],
            print_status=print_status,
        )
        self.truth_feedback = values[c.NODE_CONTROLLER]['odometry_topic'] == c.TOPIC_GROUND_TRUTH
        self.clock_ns = 0
        self._actions = []  # scenario actions of this frame, carried out after the clock
        self.tracing = False
        ekf_p = values[c.NODE_EKF]
        self.rho, self.p_atm = ekf_p['water_density'], ekf_p['atmospheric_pressure_pa']
        self.diag_next_ns = NS  # the EKF's 1 Hz diagnostics timer (created at t = 0)

    # the operator's actions (OperatorCore's ``actions``)
    def ready(self, kind):
        return True

    def start(self, t, ev):
        self._actions.append((t, ev))
        return None if ev.kind == 'setpoint' else _Done()

    # -------------------------------------------------------------- message delivery
    def _deliver_ctl(self, cmds):
        """The controller's queued dp/state + dp/estimates to the operator and dp/enabled to
        the allocator (its zero command appended to ``cmds``). dp/state and dp/estimates are
        latched, depth 1: of the states published before the operator's callback runs it
        takes only the newest (in the graph: those of one callback, and those of the truth's
        controller step and the operator's action of the same frame)."""
        last = None
        for item in self.ctl.out:
            if item[0] == 'state':
                last = item
            else:
                cmd = self.alloc.on_dp_enabled(item[1], self.clock_ns)
                if cmd is not None:
                    cmds.append(cmd)
        if last is not None:
            self.op.on_state(last[1])
            self.op.on_estimates(last[2])
        self.ctl.out.clear()

    def _commands(self, cmds):
        """thrusters/command to the operator and the sim, thrusters/achieved_wrench to the
        controller."""
        for stamp_ns, u, tau in cmds:
            t = cv.ns_to_time(stamp_ns)
            self.op.on_command(t, u)
            self.sim.on_cmd(stamp_ns, u)
            self.ctl.achieved_wrench = (t, np.asarray(tau, dtype=float))

    def _sensors(self, ms):
        now = self.clock_ns * 1e-9
        for m in ms:
            sensor, t, z, R = _measurement_values(m, self.rho, self.p_atm)
            if self.ekf.on_sensor(sensor, t, z, R, now):
                self._diagnostics()

    def _diagnostics(self):
        cmds = []
        self._deliver_ctl(cmds)  # what the controller published before: taken before this
        kv = self.ekf.diagnostics()
        self.op.on_ekf_diagnostics(kv)
        self.ctl.on_diagnostics(kv)
        self._deliver_ctl(cmds)
        self._commands(cmds)

    def _wrench(self, wrench, now_ns):
        """dp/wrench (stamp_ns, tau) to the allocator -> its Output."""
        stamp_ns, tau = wrench
        tau = np.array([float(tau[0]), float(tau[1]), float(tau[2]), float(tau[3])])
        return self.alloc.on_wrench(now_ns, stamp_ns, cv.ns_to_time(stamp_ns), tau)

    def _run_actions(self):
        for t, ev in self._actions:
            if ev.kind in ('enable', 'disable'):
                self.ctl.enable(ev.kind == 'enable', self.clock_ns)
            elif ev.kind == 'setpoint':
                n, e, d, yaw = ev.value
                self.ctl.on_setpoint(
                    cv.setpoint_from_msg(cv.setpoint_to_msg(t, [n, e, d, math.radians(yaw)]))
                )
            elif ev.kind == 'current':
                self.sim.set_current([float(x) for x in ev.value])
        self._actions.clear()

    # -------------------------------------------------------------- one frame
    def start_up(self):
        self.ctl._state(force=True)
        cmds = [self.alloc.on_dp_enabled(False, 0)]
        self._deliver_ctl([])
        self._commands(cmds)

    def frame(self, first: bool) -> bool:
        """One frame: the plant to t_k (not for frame 0), its messages, the chain's answer.
        -> False once the operator is done."""
        sim, op, ctl, alloc = self.sim, self.op, self.ctl, self.alloc
        if not first:
            for i in range(sim.substeps):
                sim._step()
                if i < sim.substeps - 1:
                    self._sensors(sim.sensors_due(frame=False))
        t_ns = sim.t_ns
        t, eta, nu, _P, _ = sim.truth()
        op.on_truth(t, eta, nu, self)
        op.after_truth(t, eta)
        if op.done:
            return False
        wrench = None
        if self.truth_feedback:  # the controller's own subscription to the same message
            odom = sim.truth()
            wrench = ctl.on_odom(odom[0], odom[1], odom[2], odom[3], odom[4], self.clock_ns)
        h = sim.health()
        if h is not None:  # thrusters/health (latched): the allocator, then the controller
            _t, effort, stuck = cv.thruster_health_from_msg(cv.thruster_health_to_msg(t, *h))
            alloc.on_health(effort, stuck)
        self._sensors(sim.sensors_due(frame=True))
        self.clock_ns = t_ns
        self._run_actions()
        cmds = []
        if wrench is not None:
            cmds.append(self._wrench(wrench, t_ns))
        self._deliver_ctl(cmds)
        self._commands(cmds)
        if first:
            return True
        cmd = alloc.on_timer(t_ns)
        if cmd is not None:
            self._commands([cmd])
        if t_ns >= self.diag_next_ns:
            self.diag_next_ns += NS
            self._diagnostics()
        odom = self.ekf.output(t_ns)
        if odom is not None:
            if self.tracing and self.truth_feedback:
                op.on_filtered_covariance(odom[3][0, 0], odom[3][1, 1])
            if not self.truth_feedback:
                wrench = ctl.on_odom(odom[0], odom[1], odom[2], odom[3], odom[4], t_ns)
                if self.tracing:
                    op.on_filtered_covariance(odom[3][0, 0], odom[3][1, 1])
                cmds = []
                if wrench is not None:
                    cmds.append(self._wrench(wrench, t_ns))
                self._deliver_ctl(cmds)
                self._commands(cmds)
        return True

    def run(self):
        self.start_up()
        first = True
        while self.frame(first):
            first = False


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
    values = resolve(per_node, [os.path.abspath(p) for p in cfg.params], cfg.namespace)
    twin = Twin(scenario, values, duration, print_status=not cfg.quiet)
    twin.op._wall_start = wall0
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
    rep = simulate(cfg)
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


def _flat(x, prefix=''):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flat(v, f'{prefix}.{k}' if prefix else k)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _flat(v, f'{prefix}[{i}]')
    else:
        yield prefix, x


def differences(a: dict, b: dict, rtol: float = 1e-9, skip=WALL_FIELDS) -> list:
    """[(field, value a, value b)] of two reports: numbers further apart than ``rtol``
    (relative), anything else unequal; the ``skip`` fields (wall clock) are left out."""
    fa, fb = dict(_flat(a)), dict(_flat(b))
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
