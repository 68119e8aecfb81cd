"""The simulator without ROS: plant, sensors, faults and the thruster command hold, one lockstep
frame per call. Pure (numpy only).

``SimNode`` (sim_node.py) and the headless twin drive the same :class:`SimCore`, so that both
give the same numbers; the node adds only ROS I/O (parameters, messages, /clock, the wall-time
ack wait and pacing, waiting for the graph, pause).

Protocol (docs/architecture.md): :meth:`SimCore.first_frame` gives frame 0 (t = 0, no step);
each :meth:`SimCore.frame` integrates ``frame_period_s`` in ``dt`` RK4 steps with the newest
command and gives what is published at the new frame time t_k = k * dt (integer ns). Commands
come in through :meth:`SimCore.on_command` (a valid message of the command source), which says
whether the command is the frame's ack (stamped >= t_k), or :meth:`SimCore.reject_command`
(a malformed one). Log lines about data come back as :class:`Event` s.

Plants (``plant``): ``paper4dof`` (default, the paper's model, a constant current force
``current_force_ned``) or ``6dof`` (Fossen 6-DOF with thruster dynamics; the current is a NED
velocity: the equivalent of ``current_force_ned`` when ``current_from_force``, else
``current_velocity_ned``, plus a Gauss-Markov variation; optional tether force). The held
command is zero when older than ``command_timeout_s`` or when none has arrived yet.

Fault injection (rov_sim/faults.py): ``faults`` is a list of spec strings
(``KIND[:TARGET][=VALUE]@START[+DURATION]``, e.g. ``thruster_dead:3@20``,
``usbl_multipath=5@60+10``), validated as a whole by the node's parameter check and settable at
run time. Thruster faults act on the plant's thrust (a dead or weak thruster: the plant's thrust
gain; a stuck one: its command replaced), sensor faults on the measurements before they are
published. With ``publish_thruster_health`` a frame carries the truth ``thrusters/health``
whenever it changes (a flagged fault); without it the allocator is not told (an unflagged
fault). No fault configured: nothing of this runs.
"""

import math
from dataclasses import dataclass, field
from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from rov_msgs_py import contract as c
from rov_msgs_py.kinematics import rotate_ne
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.faults import FaultInjector
from rov_sim.net_sensing import NetSensing, NetTruth
from rov_sim.net_sensing import enabled as net_enabled
from rov_sim.plant6dof import SixDofPlant
from rov_sim.plants import SIXDOF
from rov_sim.sensors import SensorSuite
from rov_sim.sim_params import default_config

NS = 1_000_000_000
_FUSION_RANK = {n: i for i, n in enumerate(c.SENSOR_FUSION_ORDER)}


class Event(NamedTuple):
    """A log line: level 'info' or 'warning', the text, and the wall-time throttle (s, 0 = none)
    the node logs it with."""

    level: str
    text: str
    throttle_s: float = 0.0


class Sample(NamedTuple):
    """One sensor message: ``name`` (usbl, dvl, depth, compass), its stamp ``t_ns`` (the
    measurement time) and ``values``, the arguments of ``convert.<name>_to_msg`` after its time:
    usbl (pos3, sigma_h, sigma_v), dvl (v3, sigma), depth (depth, sigma), compass (psi, sigma)."""

    name: str
    t_ns: int
    values: tuple


def sample_of(m) -> Sample:
    """The published form of a rov_sim.sensors Measurement."""
    if m.name == 'usbl':
        return Sample('usbl', m.t_ns, (m.value, m.sigma[0], m.sigma[2]))
    if m.name == 'dvl':
        return Sample('dvl', m.t_ns, (m.value, float(np.max(m.sigma))))
    if m.name == 'depth':
        return Sample('depth', m.t_ns, (float(m.value[0]), float(m.sigma[0])))
    return Sample('compass', m.t_ns, (float(m.value[0]), float(m.sigma[0])))


class Truth(NamedTuple):
    """Ground truth at a frame: eta [N, E, D, psi], nu [u, v, w, r]; on the 6-DOF plant also the
    attitude quaternion [x, y, z, w] and the roll / pitch rates [p, q] (else None)."""

    eta: np.ndarray
    nu: np.ndarray
    quaternion: Optional[np.ndarray]
    rates: Optional[np.ndarray]


@dataclass
class Frame:
    """What the node publishes for one frame, in its publish order: the sensors due at the inner
    steps (one list per step before the last, each in fusion order), the ground truth, the
    commands the plant integrated in the last step, thrusters/health when it is to be published
    (effort, stuck), the sensors due at t_k (contract SENSOR_FUSION_ORDER); then /clock = t_ns."""

    t_ns: int
    substep_sensors: List[List[Sample]]
    truth: Truth
    applied: np.ndarray
    health: Optional[Tuple[np.ndarray, np.ndarray]]
    sensors: List[Sample]
    events: List[Event] = field(default_factory=list)
    #: with the net (sim parameter dvl_forward): the forward DVL samples taken in this frame
    #: (inner steps included, own stamps; rov_sim.sensors.sensor_dvl_forward) and the truth
    net: List = field(default_factory=list)
    net_truth: Optional[NetTruth] = None


class SimCore:
    """Plant + sensors + faults + the held thruster command, stepped a frame at a time.

    ``cfg``: the sim's parameters (name -> value, sim_params.SPECS; missing names take their
    defaults); ``vehicle_path``: the vehicle file ('' = cfg's vehicle_file, else the packaged
    argus_mini.yaml). Run-time changes go through :meth:`set_param`. The constructor's log lines
    are in :attr:`init_events`."""

    def __init__(self, cfg=None, vehicle_path: str = ''):
        p = default_config()
        p.update(cfg or {})
        self.cfg = p
        self.dt_ns = int(round(p['dt'] * NS))
        self.frame_ns = int(round(p['frame_period_s'] * NS))  # a whole multiple of dt_ns
        self.substeps = self.frame_ns // self.dt_ns
        self._dt_s = self.dt_ns / NS
        self.vehicle_path = vehicle_path or p['vehicle_file'] or DEFAULT_VEHICLE_FILE
        self.vehicle = load_vehicle(self.vehicle_path)
        pose = p['initial_pose']
        eta0 = [pose[0], pose[1], pose[2], math.radians(pose[3])]
        self.plant_name = p['plant']
        self._six = self.plant_name == SIXDOF
        if self._six:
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
        self.faults = None  # FaultInjector; None = no fault configured (the unfaulted code)
        self._thrust_gain = None  # the gain last set on the plant
        self._health_sent = None  # the (effort, stuck) last published on thrusters/health
        self.init_events = self._set_faults(p['faults'])
        # the net and the forward DVL (issue 28): None = not constructed (runs unchanged)
        self.net = None
        self._net_samples = []
        if net_enabled(p, self.vehicle_path):
            self.net = NetSensing(p, self.vehicle_path, self.vehicle, p['noise'] != 'none')

        self.k = 0  # step index; t = k * dt_ns
        self.started = False  # frame 0 is out: commands stamped >= t_k ack the frame
        self.frames = 0
        self.steps = 0
        self.accepted_commands = 0
        self.rejected_commands = 0  # malformed
        self.stale_steps = 0  # steps integrated with zero thrust (stale / no command)
        self.command = None  # the last good command
        self.command_ns = None  # its age reference (stamp, or arrival if in the future)
        self._applied_u = np.zeros(c.N_THRUSTERS)

    @property
    def t_ns(self) -> int:
        """Sim time (ns): the current frame's t_k between frames."""
        return self.k * self.dt_ns

    def current_text(self) -> str:
        """The current as the start-up log line gives it."""
        if self._six:
            vc = self.plant.current_velocity_ned
            return f'current velocity NED [{vc[0]:.3f}, {vc[1]:.3f}, {vc[2]:.3f}] m/s'
        tc = self.plant.tau_c_ned
        return f'current NED [{tc[0]:.1f}, {tc[1]:.1f}, {tc[2]:.1f}, {tc[3]:.1f}]'

    # ------------------------------------------------------------------------------------------
    def on_command(self, stamp_ns: int, u) -> bool:
        """A valid thruster command of the command source: it becomes the held command. -> True
        if it acks the current frame (stamped >= t_k, after frame 0)."""
        self.accepted_commands += 1
        t = self.t_ns
        # the age counts from the stamp, or from the arrival when the stamp lies in the future
        # (a wrong clock must not keep a command fresh forever)
        self.command = np.array(u, dtype=float)
        self.command_ns = min(stamp_ns, t)
        return self.started and stamp_ns >= t

    def reject_command(self, reason) -> Event:
        """A malformed thruster command (the reason from its decoding): counted, not held."""
        self.rejected_commands += 1
        return Event(
            'warning', f'rejected thruster command ({reason}); keeping the last good one', 1.0
        )

    def set_param(self, name: str, value) -> List[Event]:
        """A parameter changed at run time (after validation)."""
        self.cfg[name] = value
        p = self.cfg
        if name == 'faults':
            return self._set_faults(value)
        if name == 'current_force_ned':
            if self._six and not p['current_from_force']:
                return []
            self.plant.set_current(value)
            return [Event('info', f'current force NED set to {list(value)}')]
        if name == 'current_velocity_ned':
            if self._six and not p['current_from_force']:
                self.plant.set_current_velocity(value)
                return [Event('info', f'current velocity NED set to {list(value)} m/s')]
        elif name == 'tether_force_ned' and self._six:
            self.plant.set_tether(value)
        return []

    # ------------------------------------------------------------------------------------------
    def first_frame(self) -> Frame:
        """Frame 0: what is published at t = 0, before any step."""
        self.started = True
        return self._frame([])

    def frame(self) -> Frame:
        """Integrate to the next frame time with the held command; what is published there."""
        subs = []
        last = self.substeps - 1
        for i in range(self.substeps):
            self._step()
            if i < last:
                subs.append(self._sensors(False))  # due inside the frame, own stamps
                if self.net is not None:
                    self._net_sample()
        return self._frame(subs)

    def _frame(self, subs) -> Frame:
        t = self.t_ns
        plant = self.plant
        if self._six:  # full attitude and the roll / pitch rates
            truth = Truth(plant.eta, plant.nu, plant.quaternion, plant.nu6[3:5])
        else:
            truth = Truth(plant.eta, plant.nu, None, None)
        health, events = self._health(t)
        sensors = self._sensors(True)
        self.frames += 1
        f = Frame(t, subs, truth, self._applied_u, health, sensors, events)
        if self.net is not None:
            self._net_sample()
            f.net, self._net_samples = self._net_samples, []
            f.net_truth = self.net.truth(plant, self._six)
        return f

    def _net_sample(self):
        s = self.net.sample(self.t_ns, self.plant, self._six, self.faults)
        if s is not None:
            self._net_samples.append(s)

    def _command_now(self) -> np.ndarray:
        t = self.t_ns
        if self.command is None or t - self.command_ns > self.cfg['command_timeout_s'] * NS:
            self.stale_steps += 1
            return np.zeros(c.N_THRUSTERS)
        return self.command

    def _turn_current(self):
        """current_turn_rate_deg_s: rotate the configured mean current to the sim time's angle."""
        p = self.cfg
        rate = p['current_turn_rate_deg_s']
        if rate == 0.0:
            return
        a = math.radians(rate) * self.t_ns / NS
        if self._six and not p['current_from_force']:
            self.plant.set_current_velocity(rotate_ne(p['current_velocity_ned'], a))
        else:
            self.plant.set_current(rotate_ne(p['current_force_ned'], a))

    def _step(self):
        if self.k % self.substeps == 0:
            self._turn_current()
        u = self._command_now()
        if self.faults is not None and self.faults.has_thruster_faults:
            u = self._apply_thruster_faults(u)
        self._applied_u = u
        self.plant.step(self._dt_s, u)
        self.steps += 1
        self.k += 1

    def _sensors(self, at_frame: bool) -> List[Sample]:
        t_ns = self.t_ns
        f = self.faults
        spoof = at_frame and f is not None and f.spoof_faults
        due = t_ns >= self.sensors.next_event_ns
        if not due and not spoof:
            return []
        eta = self.plant.eta
        ms = self.sensors.sample(t_ns, eta, self.plant.nu) if due else []
        if f is not None:
            ms = f.apply_sensors(ms)
            if spoof:
                ms = ms + f.spoof_fixes(t_ns, eta)
        if len(ms) > 1:  # in the order a filter fuses same-stamp measurements (contract)
            ms = sorted(ms, key=lambda m: _FUSION_RANK[m.name])
        return [sample_of(m) for m in ms]

    # ------------------------------------------------------------------------------------------
    def _set_faults(self, specs) -> List[Event]:
        inj = FaultInjector.from_specs(list(specs), seed=self.cfg['seed'])
        if not inj.has_thruster_faults and self._thrust_gain is not None:
            self.plant.set_thrust_gain(None)  # no thruster fault left: the healthy plant
            self._thrust_gain = None
        if not inj.faults:
            self.faults = None if self.faults is None else inj.carry_state(self.faults)
            return [] if self.faults is None else [Event('info', 'faults: none')]
        self.faults = inj.carry_state(self.faults)
        return [Event('warning', 'faults scheduled: ' + ', '.join(f.spec() for f in inj.faults))]

    def _apply_thruster_faults(self, u):
        """Thrust gain on the plant (when it changes) and the stuck commands."""
        f = self.faults
        t = self.t_ns
        gain = f.thrust_gain(t)
        if self._thrust_gain is None or not np.array_equal(gain, self._thrust_gain):
            self.plant.set_thrust_gain(gain)
            self._thrust_gain = gain
        return f.apply_command(t, u)

    def _health(self, t_ns: int):
        """(effort, stuck) when thrusters/health is to be published (a change), and its log."""
        if self.faults is None or not self.cfg['publish_thruster_health']:
            return None, []
        effort, stuck = self.faults.health(t_ns)
        sent = self._health_sent
        if sent is not None and np.array_equal(effort, sent[0]) and np.array_equal(stuck, sent[1]):
            return None, []
        self._health_sent = (effort, stuck)
        text = f'thrusters/health published: effort {np.round(effort, 3).tolist()}' + (
            f', stuck {np.round(stuck, 3).tolist()}' if np.any(stuck != 0.0) else ''
        )
        return (effort, stuck), [Event('info', text)]
