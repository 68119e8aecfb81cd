"""The suite on a real vehicle: the bridge node in place of the sim (``scripts/run --vehicle
bridge --bridge-config FILE``, and the graph tests).

What differs from the simulated suite, and why:

* **System time.** There is no /clock: every node gets ``use_sim_time: false`` (the generated
  override file), the bridge stamps sensor data on arrival, and the nodes' timers run on the
  wall clock. The sim's frame-ack lockstep does not exist on hardware: the EKF publishes at its
  rate, the controller runs on each estimate, the allocator on each wrench, the bridge writes
  each command as it comes.
* **Thrusters start disarmed.** The allocator starts with ``thrusters_enabled_at_start: false``
  and the bridge arms only on a ``thrusters/enabled`` false -> true edge, i.e. when the operator
  calls ``thrusters/enable`` (``scripts/bridgectl arm``).
* **No scenario, no ground truth.** Nothing is engaged automatically (no DP at t = 5 s, no
  current events: the sea is not a parameter); the launcher prints one status line per second
  from ``dp/state`` and the bridge's diagnostics (clock time HH:MM:SS and seconds since the
  launch, not the epoch seconds of system time); DP is engaged with ``rovctl dp on``.
* **Discovery range SUBNET** unless ``--discovery-range`` or the caller's own
  ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise: a topside machine must see the nodes (the sim
  keeps LOCALHOST).
"""

import json
import os
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

from rov_bringup.bridgectl import RANGE_VAR, clock_label, discovery_range
from rov_bringup.suite import SuiteBase, stop_children
from rov_msgs_py import contract as c

NODE_BRIDGE = 'bridge'
#: (node name, module, class): the suite's nodes with the bridge in place of the sim
NODES = [
    (c.NODE_ALLOCATOR, 'rov_dp_controller.allocator_node', 'AllocatorNode'),
    (c.NODE_CONTROLLER, 'rov_dp_controller.controller_node', 'ControllerNode'),
    (c.NODE_EKF, 'rov_ekf.ekf_node', 'EkfNode'),
    (NODE_BRIDGE, 'rov_bridge.bridge_node', 'BridgeNode'),
]


def apply_discovery_range(a, environ=None) -> tuple:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE for this process and its node processes from the
    launcher's LaunchConfig ``a`` (``discovery_range``, ``vehicle``) -> (value, source)."""
    environ = os.environ if environ is None else environ
    value, source = discovery_range(
        getattr(a, 'discovery_range', None), getattr(a, 'vehicle', 'sim'), environ
    )
    environ[RANGE_VAR] = value
    return value, source


def overrides(extra: Optional[Dict[str, dict]] = None) -> dict:
    """Per-node parameter overrides of a bridge run."""
    per_node = {c.NODE_ALLOCATOR: {'thrusters_enabled_at_start': False}}
    for name, p in (extra or {}).items():
        per_node.setdefault(name, {}).update(p)
    return per_node


def param_files(bridge_config: str, override_file: str, extra=()) -> List[str]:
    from rov_bringup import suite

    return suite.config_files() + [override_file, os.path.abspath(bridge_config)] + list(extra)


class BridgeSuite(SuiteBase):
    """allocator, dp_controller, ekf and bridge on one executor, on system time. Like
    rov_bringup.suite.InProcessSuite, it calls ``rclpy.init`` and ``close()`` shuts it
    down; ``skip_nodes`` leaves nodes out (tests start them elsewhere)."""

    spin_step_s = 0.02

    def __init__(
        self,
        bridge_config: str,
        namespace: str = c.DEFAULT_NAMESPACE,
        per_node: Optional[dict] = None,
        extra_param_files=(),
        skip_nodes=(),
        executor: Optional[str] = None,
    ):
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from rov_bringup import suite

        self._override = suite.write_override_file(
            per_node if per_node is not None else overrides(), use_sim_time=False
        )
        self.param_files = param_files(bridge_config, self._override, extra_param_files)
        self.namespace = namespace
        rclpy.init(
            args=suite.ros_args(namespace, self.param_files),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self._build(NODES, skip_nodes, executor)

    def spin_for(self, seconds: float):
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, t_end - time.monotonic())))

    def destroy(self, name: str):
        """Stop one node abruptly (no on_shutdown): what a crash looks like to the others."""
        n = self.nodes.pop(name)
        self.executor.remove_node(n)
        n.destroy_node()


class Monitor:
    """Operator-side view of a bridge run: dp/state and the bridge's diagnostics."""

    def __init__(self, executor, t0: Optional[float] = None):
        self.t0 = time.monotonic() if t0 is None else t0  # launch time (monotonic)
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.node import Node

        from rov_msgs_py import convert as cv

        self.node = Node('bridge_monitor', start_parameter_services=False)
        self.dp_state = {}
        self.bridge = {}
        self.node.create_subscription(
            DiagnosticStatus,
            c.TOPIC_DP_STATE,
            lambda m: setattr(self, 'dp_state', cv.dp_state_from_msg(m)),
            c.QOS_LATCHED,
        )
        self.node.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diag, c.QOS_DIAGNOSTICS
        )
        executor.add_node(self.node)

    def _on_diag(self, arr):
        for s in arr.status:
            if s.name.startswith('bridge/'):
                self.bridge[s.name[len('bridge/') :]] = dict(
                    level=int.from_bytes(s.level, 'little')
                    if isinstance(s.level, bytes)
                    else int(s.level),
                    message=s.message,
                    values={kv.key: kv.value for kv in s.values},
                )

    def line(self) -> str:
        from rov_bringup.operator_node import status_line

        st = dict(self.dp_state)
        t = st.get('time')
        clock = clock_label(t if isinstance(t, float) else None, time.monotonic() - self.t0)
        if st:  # status_line's 't=<seconds>s' is epoch seconds on system time: the clock instead
            line = status_line(st)
            head = clock + ' ' + line[line.index('mode=') :]
        else:
            head = clock + ' dp/state: none yet'
        parts = []
        for k in ('dvl', 'usbl', 'compass', 'depth', 'thrusters'):
            b = self.bridge.get(k)
            parts.append(f'{k}={b["message"] if b else "?"}')
        return head + ' | ' + ' '.join(parts)


def run(a) -> int:
    """The launcher's run of ``--vehicle bridge`` (``a``: its rov_bringup.launcher.LaunchConfig,
    ``duration`` in wall seconds, 0 = until Ctrl-C) -> the exit code."""
    cfg = a.bridge_config
    if not cfg or not os.path.exists(cfg):
        print(f'bridge config not found: {cfg}', file=sys.stderr)
        return 2
    extra = [os.path.abspath(p) for p in a.params]
    for f in extra:
        if not os.path.exists(f):
            print(f'parameter file not found: {f}', file=sys.stderr)
            return 2
    from rov_bringup import config_check, suite

    names = [n for n, _, _ in NODES] + ([c.NODE_RECORDER] if getattr(a, 'record', None) else [])
    override = suite.write_override_file(overrides(), use_sim_time=False)
    try:
        user = [os.path.abspath(cfg)] + extra
        problems = config_check.check_run(
            param_files(cfg, override, extra), names, a.namespace, user_files=user
        )
    finally:
        os.unlink(override)
    if problems:  # no node runs on a value that was asked for and refused
        for line in problems:
            print(f'[launch] {line.replace(override, "bridge run overrides")}', file=sys.stderr)
        return 2
    cfg_copy, *extra = config_check.normalized_copies([cfg] + extra, names, a.namespace)
    from rov_bringup.runs import use_domain

    use_domain(a.domain_id)
    discovery, discovery_from = apply_discovery_range(a)
    import rclpy
    from rclpy.executors import ExternalShutdownException

    stop = {'signal': None}

    def _on_signal(signum, _frame):
        stop['signal'] = signum

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    s = BridgeSuite(
        cfg_copy,
        namespace=a.namespace,
        extra_param_files=extra,
        skip_nodes=[n for n, _, _ in NODES] if a.multiprocess else (),
    )
    mon = Monitor(s.executor)
    rec = None
    if getattr(a, 'record', None):  # every topic into an MCAP file, on system time
        from rov_bringup import recorder_node

        rec = recorder_node.attach(
            s, a.record, run=dict(vehicle='bridge', bridge_config=os.path.abspath(cfg))
        )
    children = []
    code = 0
    t0 = time.monotonic()
    try:
        if a.multiprocess:
            for name, module, _cls in NODES:
                cmd = [sys.executable, '-c', f'from {module} import main; main()'] + suite.ros_args(
                    a.namespace, s.param_files
                )
                children.append((name, subprocess.Popen(cmd)))
        print(
            f'[launch] vehicle bridge ({os.path.abspath(cfg)}), '
            f'{"multi" if a.multiprocess else "one"}-process, system time, thrusters '
            f'DISARMED until thrusters/enable, ROS_DOMAIN_ID='
            f'{os.environ.get("ROS_DOMAIN_ID", "0")}, ROS_AUTOMATIC_DISCOVERY_RANGE='
            f'{discovery} ({discovery_from}), ns {a.namespace}',
            flush=True,
        )
        next_line = t0 + 1.0
        while rclpy.ok() and stop['signal'] is None:
            s.executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now >= next_line:
                next_line += 1.0
                if not a.quiet:
                    print(mon.line(), flush=True)
            if a.duration > 0 and now - t0 >= a.duration:
                break
            for name, p in children:
                if p.poll() is not None:
                    print(f'[launch] node {name} exited with code {p.returncode}', flush=True)
                    stop['signal'] = 'child'
        if stop['signal'] == 'child':
            code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if a.report:
            with open(a.report, 'w') as f:
                json.dump(
                    dict(
                        vehicle='bridge',
                        bridge_config=os.path.abspath(cfg),
                        wall_time_s=time.monotonic() - t0,
                        dp_state=mon.dp_state,
                        bridge=mon.bridge,
                    ),
                    f,
                    indent=2,
                )
        if rec is not None:
            rec.finish()
        stop_children(children)
        mon.node.destroy_node()
        s.close()
        config_check.remove([cfg_copy] + extra)
    return code
