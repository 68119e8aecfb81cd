"""Build and run the whole DP suite in one process (used by scripts/launch.py and the graph tests).

The parameter files are the packages' own YAML files (found in the install share directory or in
the source tree) plus one generated override file per run, exactly what `ros2 run ... --ros-args
--params-file` would receive on a full install.
"""

import importlib
import os
import signal
import subprocess
import tempfile
import time
from typing import Dict, List, Optional

import yaml

from rov_bringup import mission
from rov_msgs_py import contract as c
from rov_msgs_py.paths import find_config

#: (node name, module, class); the order is the start order in --multiprocess
NODES = [
    (c.NODE_ALLOCATOR, 'rov_dp_controller.allocator_node', 'AllocatorNode'),
    (c.NODE_CONTROLLER, 'rov_dp_controller.controller_node', 'ControllerNode'),
    (c.NODE_EKF, 'rov_ekf.ekf_node', 'EkfNode'),
    (c.NODE_SIM, 'rov_sim.sim_node', 'SimNode'),
]


def config_files() -> List[str]:
    return [
        find_config('rov_sim', 'sim.yaml'),
        find_config('rov_ekf', 'ekf.yaml'),
        find_config('rov_dp_controller', 'controller.yaml'),
        find_config('rov_dp_controller', 'allocator.yaml'),
    ]


def scenario_overrides(
    scenario: mission.Scenario,
    noise: Optional[str] = None,
    seed: int = 1,
    speed: float = 1.0,
    controller: Optional[str] = None,
    extra: Optional[Dict[str, dict]] = None,
) -> dict:
    """Per-node parameter overrides of a run (node name -> {param: value})."""
    per_node = {name: dict(p) for name, p in scenario.params.items()}
    sim = per_node.setdefault(c.NODE_SIM, {})
    sim.update(noise=noise or scenario.noise, seed=int(seed), speed=float(speed))
    ctl = per_node.setdefault(c.NODE_CONTROLLER, {})
    if controller:
        ctl['controller'] = controller
    ctl['odometry_topic'] = (
        c.TOPIC_GROUND_TRUTH if scenario.feedback == 'truth' else c.TOPIC_ODOM_FILTERED
    )
    for name, p in (extra or {}).items():
        per_node.setdefault(name, {}).update(p)
    return per_node


def run_overrides(
    scenario: mission.Scenario,
    noise: Optional[str] = None,
    seed: int = 1,
    speed: float = 1.0,
    controller: Optional[str] = None,
    plant: Optional[str] = None,
    multiprocess: bool = False,
    faults=(),
    thruster_health: bool = False,
) -> dict:
    """Per-node parameter overrides of a ``scripts/run`` of ``scenario`` (scenario_overrides
    plus what the launcher's options add). The sim starts paused: the launcher releases it once
    the operator has discovered the services it needs, so that the scenario's actions happen at
    their sim times in one process or many."""
    sim = {'paused': True}
    if plant:
        sim['plant'] = plant
    if multiprocess:
        sim['publish_applied_thrust'] = True
    if faults:
        sim['faults'] = list(faults)
    if thruster_health:
        sim['publish_thruster_health'] = True
    # the 6-DOF plant has thruster lag, deadband and a thrust curve: so has the allocator's model
    alloc = (
        {'thruster_lag_model': True, 'thrust_curve': 'vehicle'}
        if plant == '6dof'
        else {'thruster_lag_model': False}
    )
    return scenario_overrides(
        scenario,
        noise=noise,
        seed=seed,
        speed=speed,
        controller=controller,
        extra={c.NODE_SIM: sim, c.NODE_ALLOCATOR: alloc},
    )


def run_node_names(record: bool = False, coverage: bool = False) -> List[str]:
    """The nodes of a simulated run: the operator and NODES (and the recorder, the coverage
    node when the forward DVL is on)."""
    return (
        [c.NODE_OPERATOR]
        + [n for n, _, _ in NODES]
        + ([c.NODE_RECORDER] if record else [])
        + ([c.NODE_COVERAGE] if coverage else [])
    )


def forward_dvl_on(per_node: dict, user_files=(), namespace: str = c.DEFAULT_NAMESPACE) -> bool:
    """Would the run's sim have the forward DVL on (its ``dvl_forward`` parameter or the
    vehicle file's ``dvl_forward.enabled``), from the packaged files, ``per_node`` and the
    operator's files: then the launcher adds the coverage node."""
    from rov_bringup.coverage_live import forward_dvl_on as on

    override = write_override_file(per_node)
    try:
        return on(config_files() + [override] + list(user_files), namespace)
    finally:
        os.unlink(override)


def check_parameters(
    per_node: dict,
    user_files=(),
    names=None,
    namespace: str = c.DEFAULT_NAMESPACE,
    label: str = 'run',
) -> List[str]:
    """Every problem of what a run's parameter files would give its nodes: the packages' YAML
    files, ``per_node`` (the generated overrides, named "<label> overrides" in the lines) and
    the operator's ``user_files`` (rov_bringup.config_check). [] = all good."""
    from rov_bringup import config_check

    override = write_override_file(per_node)
    try:
        lines = config_check.check_run(
            config_files() + [override] + list(user_files),
            names or run_node_names(),
            namespace,
            user_files=user_files,
        )
    finally:
        os.unlink(override)
    return [ln.replace(override, f'{label} overrides') for ln in lines]


def write_override_file(per_node: dict, use_sim_time: bool = True) -> str:
    doc = {'/**': {'ros__parameters': {'use_sim_time': bool(use_sim_time)}}}
    for name, p in per_node.items():
        doc[f'/**/{name}'] = {'ros__parameters': p}
    f = tempfile.NamedTemporaryFile('w', prefix='rov_dp_', suffix='.yaml', delete=False)
    yaml.safe_dump(doc, f)
    f.close()
    return f.name


def ros_args(namespace: str, param_files: List[str]) -> List[str]:
    args = ['--ros-args', '-r', f'__ns:={namespace}']
    for f in param_files:
        args += ['--params-file', f]
    return args


def share_time_source(nodes) -> int:
    """One /clock subscription for the nodes of one process: every node on simulated time
    gets its clock set by the first one's TimeSource (rclpy's own mechanism: a TimeSource sets
    every clock attached to it), and drops its own /clock subscription. The nodes' clocks then
    move together, once per /clock message, instead of each taking its own copy of every
    /clock message (four per frame in the suite). -> the number of subscriptions dropped (0 if
    this rclpy lacks Node._time_source)."""
    sim = [n for n in nodes if n.get_parameter('use_sim_time').value]
    if len(sim) < 2 or not all(hasattr(n, '_time_source') for n in sim):
        return 0
    ts = sim[0]._time_source
    for n in sim[1:]:
        n._time_source.detach_node()
        ts.attach_clock(n.get_clock())
    return len(sim) - 1


def make_node(module: str, cls: str, **kwargs):
    return getattr(importlib.import_module(module), cls)(**kwargs)


class SuiteBase:
    """What every in-process suite shares (this module's InProcessSuite, launch_bridge's
    BridgeSuite): ``nodes`` on one ``executor``, spinning until a condition, and the shutdown
    that removes the generated override file."""

    spin_step_s = 0.05
    _override = None

    def _build(self, specs, skip_nodes=(), executor: Optional[str] = None, first=()):
        """Create the nodes (``first``: (name, factory) pairs, then the (name, module, class)
        specs not in skip_nodes) and one executor for all; on a failure close what exists."""
        self.nodes = {}
        try:
            for name, factory in first:
                self.nodes[name] = factory()
            for name, module, cls in specs:
                if name not in skip_nodes:
                    self.nodes[name] = make_node(module, cls)
        except Exception:
            self.close()
            raise
        from rov_msgs_py.executor import make_executor

        self.executor = make_executor(executor)
        for n in self.nodes.values():
            self.executor.add_node(n)
        share_time_source(list(self.nodes.values()))

    def add_node(self, node):
        self.executor.add_node(node)

    def spin_until(self, pred, wall_timeout_s: float = 60.0) -> bool:
        t_end = time.monotonic() + wall_timeout_s
        while time.monotonic() < t_end:
            if pred():
                return True
            self.executor.spin_once(timeout_sec=self.spin_step_s)
        return pred()

    def close(self):
        import rclpy

        from rov_msgs_py.node_utils import shutdown_nodes

        if rclpy.ok():
            shutdown_nodes(list(self.nodes.values()))
        self.nodes = {}
        if rclpy.ok():
            rclpy.shutdown()
        if self._override and os.path.exists(self._override):
            os.unlink(self._override)


def stop_children(children, grace_s: float = 5.0):
    """SIGINT every (name, Popen) still running, wait up to grace_s in all, then kill."""
    for _name, p in children:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace_s
    for _name, p in children:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()


class InProcessSuite(SuiteBase):
    """All nodes (plus optionally the operator) on one single-threaded executor
    (``executor``: a `rov_msgs_py.executor.EXECUTORS` name; None = the default, events).

    ``rclpy`` must not be initialised by the caller for the default context: the suite calls
    ``rclpy.init`` with the run's --ros-args (namespace remap and parameter files) and
    ``close()`` shuts it down.
    """

    def __init__(
        self,
        scenario: mission.Scenario,
        per_node: dict,
        namespace: str = c.DEFAULT_NAMESPACE,
        duration_s: float = 0.0,
        with_operator: bool = True,
        print_status: bool = False,
        extra_param_files: Optional[List[str]] = None,
        skip_nodes=(),
        executor: Optional[str] = None,
    ):
        import rclpy

        from rov_bringup.operator_node import OperatorNode

        self._override = write_override_file(per_node)
        self.param_files = config_files() + [self._override] + list(extra_param_files or [])
        from rclpy.signals import SignalHandlerOptions

        # signals are the caller's business (launch.py sets flags and stops cleanly)
        rclpy.init(
            args=ros_args(namespace, self.param_files),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        first = [
            (
                c.NODE_OPERATOR,
                lambda: OperatorNode(scenario, duration_s=duration_s, print_status=print_status),
            )
        ]
        self._build(NODES, skip_nodes, executor, first=first if with_operator else ())
        self.operator = self.nodes.get(c.NODE_OPERATOR)

    def sim_time(self) -> float:
        return self.sim_time_ns() * 1e-9

    def sim_time_ns(self) -> int:
        """The ROS time of the sim node's clock (its last /clock), in integer nanoseconds."""
        n = self.nodes.get(c.NODE_SIM) or next(iter(self.nodes.values()))
        clock = n.get_clock()
        handle = getattr(clock, 'handle', None)  # rclpy's Clock.now() without its Time object
        if handle is None:  # pragma: no cover (another rclpy)
            return clock.now().nanoseconds
        with handle:
            return handle.get_now().nanoseconds

    def spin_until_sim_time(self, t: float, wall_timeout_s: float = 120.0) -> bool:
        t_ns = int(round(t * 1e9)) - 1  # (t - 1 ns: a float t within rounding of a frame)
        return self.spin_until(lambda: self.sim_time_ns() >= t_ns, wall_timeout_s)
