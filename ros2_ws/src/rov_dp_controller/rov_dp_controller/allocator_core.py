"""The thrust allocator's decisions without ROS (pure): the DP gate, the thruster gate, the
thruster health, the wrench path (allocation.AllocationPipeline) and the idle / watchdog / hold
ack of the output timer. ``allocator_node.AllocatorNode`` turns messages, services and its
timer into these calls and publishes what they return; ``rov_bringup.headless`` makes the
same calls in the lockstep order.

Every call that commands the thrusters returns an :class:`Output` (stamp, commands u, the
achieved wrench B f): the node publishes it as ``thrusters/command`` and
``thrusters/achieved_wrench``. Times are node-clock nanoseconds (``now_ns``) and message
stamps (``stamp_ns``).
"""

from typing import Callable, NamedTuple, Optional

import numpy as np

from rov_dp_controller import allocation
from rov_dp_controller.allocation import AllocationPipeline, make_allocator, make_thrust_curve
from rov_msgs_py.values import ns_to_time
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

#: a pause of the wrench input is logged from this many held frames on: a single held frame is
#: a wrench that crossed the frame boundary on its way between processes (--multiprocess), a
#: real pause (ekf/reset: the controller waits for odometry) lasts many (``holds`` counts all)
HOLD_LOG_FRAMES = 3


class Output(NamedTuple):
    stamp_ns: int
    u: np.ndarray  # normalized commands thruster_1..6
    tau: np.ndarray  # achieved wrench [X, Y, Z, N]


def _log_nothing(level: str, text: str):
    pass


class AllocatorCore:
    """The allocator of one node's parameters ``p`` (the allocator_params names).

    ``hold_acks``: on simulated time, a paused wrench input is acked by repeating the last
    command (the sim's lockstep); on system time (a real vehicle) never. ValueError when a
    parameter cannot be used (``thruster_lag_model`` on a vehicle file without six_dof)."""

    def __init__(self, p: dict, hold_acks: bool = True, log: Callable = _log_nothing):
        allocation.warm_up()  # the compiled steps now, not in the first frame
        self.p = p
        self.log = log
        self.vehicle_path = p['vehicle_file'] or DEFAULT_VEHICLE_FILE
        self.vehicle = load_vehicle(self.vehicle_path)
        v = self.vehicle
        curve = make_thrust_curve(p['thrust_curve'], v, self.vehicle_path)
        self.alloc = make_allocator(
            p['allocator'],
            v.B,
            v.f_min,
            v.f_max,
            priority=p['dof_priority'],
            weights=p['dof_weights'],
            curve=curve,
        )
        lag = 0.0
        if p['thruster_lag_model']:
            if v.six_dof is None:
                raise ValueError(
                    f'the vehicle file {self.vehicle_path} has no six_dof section (no thruster '
                    'lag to model)'
                )
            lag = v.six_dof.thruster_time_constant_s
        self.pipe = AllocationPipeline(
            self.alloc,
            p['slew_rate'],
            p['max_wrench'],
            lag_time_constant_s=lag,
            degraded_priority=p['degraded_dof_priority'],
        )
        self.pipe.thrusters_enabled = bool(p['thrusters_enabled_at_start'])
        self.hold_acks = hold_acks
        self.watchdog_s = p['watchdog_timeout_s']
        self.dp_enabled = False
        self.last_wrench_rx_ns = None
        self.active = False  # True while wrenches drive the thrusters
        self._bad_logged = False
        self.last_wrench_stamp_ns = None  # header stamp of the last wrench
        self.last_u = None  # the last command output
        self.last_out_ns = None  # and its stamp
        self._prev_tick_ns = None  # node time of the previous timer tick
        self.holds = 0  # commands repeated while the wrench input paused
        self._holding = 0  # frames held in the current pause
        self.health = 'healthy'
        self.rejected_health = 0

    @property
    def thrusters_enabled(self) -> bool:
        return self.pipe.thrusters_enabled

    def set_param(self, name: str, value):
        if name == 'slew_rate':
            self.pipe.slew.rate = float(value)
        elif name == 'max_wrench':
            self.pipe.max_wrench = np.asarray(value, dtype=float)

    # ------------------------------------------------------------------ outputs
    def output(self, stamp_ns: int, u) -> Output:
        """The command u stamped stamp_ns and its achieved wrench."""
        u = np.asarray(u, dtype=float)
        self.last_u, self.last_out_ns = u, stamp_ns
        return Output(stamp_ns, u, self.pipe.achieved(u, ns_to_time(stamp_ns)))

    def zero(self, stamp_ns: int) -> Output:
        """Zero thrust (the slew state reset), stamped stamp_ns."""
        u, _ = self.pipe.zero()
        return self.output(stamp_ns, u)

    # ------------------------------------------------------------------ inputs
    def set_thrusters_enabled(self, on: bool, now_ns: int) -> Optional[Output]:
        """thrusters/enable: the gate; closing it outputs zero at once."""
        if on != self.pipe.thrusters_enabled:
            self.log(
                'warn',
                f'thrusters {"enabled" if on else "DISABLED: zero thrust"} (thrusters/enable)',
            )
        self.pipe.thrusters_enabled = on
        return None if on else self.zero(now_ns)

    def on_dp_enabled(self, on: bool, now_ns: int) -> Optional[Output]:
        """dp/enabled: DP off outputs zero at once (and resets the slew state)."""
        was = self.dp_enabled
        self.dp_enabled = on
        if on:
            return None
        if was:
            self.log('info', 'DP disabled: zero thrust, slew reset')
        self.active = False
        return self.zero(now_ns)

    def on_health(self, effort, stuck):
        """thrusters/health (decoded): re-allocate over the thrusters left. ValueError (the
        previous health stays, logged) for a bad one."""
        try:
            desc = self.pipe.set_health(effort, stuck)
        except ValueError as e:
            self.on_health_error(e)
            return
        if desc != self.health:
            level = 'info' if desc == 'healthy' else 'warn'
            self.log(level, f'thruster health: {desc}; allocating over the thrusters left')
        self.health = desc

    def on_health_error(self, reason):
        self.rejected_health += 1
        self.log('error', f'rejected thruster health ({reason}); keeping: {self.health}')

    def on_wrench(self, now_ns: int, stamp_ns: int, t=None, tau=None, error=None) -> Output:
        """dp/wrench stamped stamp_ns: (t, tau) decoded, or ``error`` (undecodable: zero)."""
        self.last_wrench_rx_ns = now_ns
        self.last_wrench_stamp_ns = stamp_ns
        if self._holding >= HOLD_LOG_FRAMES:
            self.log('info', f'wrench input back after {self._holding} frames held')
        self._holding = 0
        if not self.dp_enabled:
            return self.zero(stamp_ns)  # ack, but no thrust while DP is off
        if error is not None:
            reason = str(error)
        else:  # the achieved wrench once, in output() (at the same stamp: the same value)
            u, _, reason = self.pipe.step(t, tau, achieved=t != ns_to_time(stamp_ns))
        if reason is not None and self.pipe.thrusters_enabled:
            if not self._bad_logged:
                self.log('error', f'bad wrench -> zero thrust: {reason}')
                self._bad_logged = True
            return self.zero(stamp_ns)
        if reason is not None:  # gate closed: zero ack, no thrust
            return self.zero(stamp_ns)
        self._bad_logged = False
        if not self.active:
            self.log('info', 'wrench commands active')
            self.active = True
        return self.output(stamp_ns, u)

    def on_timer(self, now_ns: int) -> Optional[Output]:
        """The output timer: zero when idle (no wrench, DP off without the controller's zero
        wrenches, watchdog), the last command again while the wrench input pauses (the
        lockstep ack), else nothing."""
        prev, self._prev_tick_ns = self._prev_tick_ns, now_ns
        fresh = (
            self.last_wrench_rx_ns is not None
            and (now_ns - self.last_wrench_rx_ns) * 1e-9 <= self.watchdog_s
        )
        if self.dp_enabled and fresh:
            if self._wrench_late(prev, now_ns):
                return self._hold(now_ns)
            return None
        if fresh and self.hold_acks and not self._input_paused(prev):
            return None  # DP off on sim time: the controller's zero wrench acks this frame
        if self.active:
            self.log('warn', 'no wrench for watchdog_timeout_s: zero thrust')
            self.active = False
        return self.zero(now_ns)

    def _wrench_late(self, prev_tick_ns, now_ns) -> bool:
        """No wrench stamped at or after the previous tick: the input paused. (In a normal
        frame the wrench of the previous frame, stamped at the previous tick, is already here,
        so a tick that runs before this frame's wrench does not pre-empt it.)"""
        return (
            self.hold_acks
            and self._input_paused(prev_tick_ns)
            and self.last_u is not None
            and now_ns > self.last_out_ns
        )

    def _input_paused(self, prev_tick_ns) -> bool:
        """No wrench stamped at or after the previous tick."""
        return (
            prev_tick_ns is not None
            and self.last_wrench_stamp_ns is not None
            and self.last_wrench_stamp_ns < prev_tick_ns
        )

    def _hold(self, now_ns: int) -> Output:
        """The last command again stamped now (the lockstep ack) until a wrench comes or the
        watchdog zeroes the thrust."""
        self._holding += 1
        if self._holding == HOLD_LOG_FRAMES:
            self.log(
                'info',
                f'wrench input paused for {self._holding} frames: holding the last command '
                'until a wrench comes or watchdog_timeout_s',
            )
        self.holds += 1
        return self.output(now_ns, self.last_u)

    def wrench_age_s(self, now_ns: int) -> Optional[float]:
        return None if self.last_wrench_rx_ns is None else (now_ns - self.last_wrench_rx_ns) * 1e-9
