"""Launcher of the ROV DP suite (our stand-in for `ros2 launch`, which has no wheel).

Starts sim, ekf, dp_controller and thrust_allocator with their YAML parameter files, plus the
operator node that runs the scenario (DP engaged at t = 5 s at the current estimate), prints one
status line per sim second and writes the report. By default every node lives in this process on
one SingleThreadedExecutor; ``--multiprocess`` starts each node in its own process talking DDS over
loopback (``--domain-id`` isolates the run). Ctrl-C and SIGTERM shut everything down cleanly.

Everything runs on simulated time published by the sim in lockstep with the graph (see
docs/architecture.md), so ``--speed 0`` (as fast as possible) and ``--speed 1`` give the same run.
"""

import argparse
import dataclasses
import importlib.util
import json
import os
import signal
import sys
import time
from typing import List, Optional, Tuple

from rov_bringup import cli, config_check, live, mission, runs, suite, supervisor
from rov_msgs_py import contract as c

#: the node processes the launcher restarts (the sim is the vehicle: its death ends the run)
RESPAWNED = (c.NODE_EKF, c.NODE_CONTROLLER, c.NODE_ALLOCATOR)


def _kills(specs) -> Tuple[list, Optional[str]]:
    """--kill NODE@T specs -> ([(node, t)] in time order, None) or ([], the reason)."""
    out = []
    for spec in specs:
        if not isinstance(spec, str):  # already (node, t)
            out.append(tuple(spec))
            continue
        name, _, t = spec.partition('@')
        try:
            t = float(t)
        except ValueError:
            t = float('nan')
        if name not in RESPAWNED or not t >= 0.0:
            return [], f'--kill {spec}: NODE@T with NODE one of {", ".join(RESPAWNED)}, T >= 0'
        out.append((name, t))
    return sorted(out, key=lambda k: k[1]), None


@dataclasses.dataclass
class LaunchConfig:
    """Everything the launcher's command line sets, under its option names (``--thruster-health``
    -> ``thruster_health``); the defaults are the command line's. ``kill``: [(node, sim time)]
    (or NODE@T strings, which :func:`problem` parses); ``engine``: graph (the ROS 2 suite) or
    headless (rov_bringup.headless: the same cores without rclpy)."""

    duration: Optional[float] = None
    speed: float = 1.0
    multiprocess: bool = False
    respawn: bool = True
    on_node_loss: str = 'off'
    kill: List[Tuple[str, float]] = dataclasses.field(default_factory=list)
    domain_id: Optional[int] = None
    controller: Optional[str] = None
    scenario: str = 'station-keeping'
    plant: Optional[str] = None
    noise: Optional[str] = None
    seed: int = 1
    report: Optional[str] = None
    trace: Optional[str] = None
    record: Optional[str] = None
    params: List[str] = dataclasses.field(default_factory=list)
    vehicle: str = 'sim'
    bridge_config: Optional[str] = None
    faults: List[str] = dataclasses.field(default_factory=list)
    thruster_health: bool = False
    discovery_range: Optional[str] = None
    namespace: str = c.DEFAULT_NAMESPACE
    quiet: bool = False
    foxglove: Optional[int] = None
    console: Optional[int] = None
    console_bind: str = '127.0.0.1'
    console_token: Optional[str] = None
    engine: str = 'graph'


def problem(cfg: LaunchConfig) -> Optional[str]:
    """Why ``cfg`` cannot run (the command line's usage error), else None; parses cfg.kill and
    takes the console token from the environment."""
    reason = live.check(cfg)
    if reason:
        return reason
    for opt, names in (('scenario', cli.scenarios()), ('controller', cli.controllers()),
                       ('noise', cli.noise_profiles()), ('plant', cli.plants())):  # fmt: skip
        value = getattr(cfg, opt)
        if value is not None and value not in names:  # argparse's choices, for a config of code
            return f'--{opt} {value}: not one of {", ".join(names)}'
    if cfg.speed < 0:
        return '--speed must be >= 0'
    if cfg.duration is not None and cfg.duration < 0:
        return '--duration must be >= 0'
    if cfg.domain_id is not None and not 0 <= cfg.domain_id <= 232:
        return '--domain-id must be in 0..232'
    if (cfg.vehicle == 'bridge') != (cfg.bridge_config is not None):
        return '--vehicle bridge and --bridge-config FILE go together'
    cfg.kill, reason = _kills(cfg.kill)
    if reason:
        return reason
    if cfg.kill and not cfg.multiprocess:
        return '--kill needs --multiprocess'
    if cfg.faults:
        from rov_sim.faults import check_faults

        reason = check_faults(cfg.faults)
        if reason:
            return reason
    if cfg.engine not in runs.ENGINES:
        return f'--engine must be one of {", ".join(runs.ENGINES)}'
    if cfg.engine == 'headless' and cfg.vehicle != 'sim':
        return '--engine headless runs the simulated suite (not --vehicle bridge)'
    return None


def _length(scenario) -> str:
    d = mission.run_duration(scenario)
    return f'{d:g} s' if d > 0 else 'until Ctrl-C'


def parser() -> argparse.ArgumentParser:
    ap = cli.parser(
        __doc__,
        prog='scripts/run',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='scenarios: '
        + ', '.join(f'{k} [{_length(v)}] ({v.description})' for k, v in mission.SCENARIOS.items()),
    )
    cli.add_duration(
        ap,
        None,
        help="stop after S sim-seconds (default: the scenario's length, "
        'in [] below; station-keeping runs until Ctrl-C; 0 = until Ctrl-C)',
    )
    ap.add_argument(
        '--speed',
        metavar='X',
        type=float,
        default=1.0,
        help='sim time X times real time; 0 = as fast as possible (default 1)',
    )
    ap.add_argument('--multiprocess', action='store_true', help='one process per node (DDS)')
    ap.add_argument(
        '--no-respawn',
        dest='respawn',
        action='store_false',
        help='--multiprocess: stop the suite when a node process dies (default: respawn the '
        'ekf, the controller and the allocator with backoff; docs/architecture.md)',
    )
    ap.add_argument(
        '--on-node-loss',
        choices=['off', 'hold'],
        default='off',
        help='--multiprocess: after a lost node is back, DP stays off until the operator '
        're-engages it (off, default) or holds the current position (hold)',
    )
    ap.add_argument(
        '--kill',
        metavar='NODE@T',
        action='append',
        default=[],
        help='--multiprocess fault drill: SIGKILL that node process at sim time T '
        f'(NODE one of {", ".join(RESPAWNED)}); the report gets the time to zero thrust',
    )
    ap.add_argument(
        '--domain-id',
        metavar='N',
        type=int,
        default=None,
        help='ROS_DOMAIN_ID for this run (default: from the environment, else 0)',
    )
    cli.add_controller(
        ap, help='controller law (dp_controller parameter; default its config/controller.yaml)'
    )
    ap.add_argument('--scenario', default='station-keeping', choices=cli.scenarios())
    cli.add_plant(ap, help="simulator plant (default: the sim's, paper4dof)")
    cli.add_noise(ap, None, help="sensor noise profile (default: the scenario's)")
    cli.add_seed(ap, 1, help='noise seed')
    ap.add_argument('--report', metavar='FILE', default=None, help='write the JSON report here')
    ap.add_argument(
        '--trace', metavar='FILE', default=None, help='write a 10 Hz CSV trace (truth, setpoint)'
    )
    ap.add_argument(
        '--record',
        metavar='FILE.mcap',
        default=None,
        help='record every topic into an MCAP file (rosbag2 format; scripts/plot FILE.mcap)',
    )
    ap.add_argument(
        '--params',
        metavar='FILE',
        action='append',
        default=[],
        help='extra ROS 2 parameter YAML file(s), applied last',
    )
    ap.add_argument(
        '--vehicle',
        default='sim',
        choices=['sim', 'bridge'],
        help='sim (default) or bridge: a physical ROV through rov_bridge in place of '
        'the sim node, on system time (README "Connecting a real ROV")',
    )
    ap.add_argument(
        '--bridge-config',
        metavar='FILE',
        default=None,
        help='bridge parameter YAML (with --vehicle bridge), e.g. '
        'ros2_ws/src/rov_bridge/config/bridge.yaml',
    )
    ap.add_argument(
        '--faults',
        metavar='SPEC',
        nargs='+',
        action='extend',
        default=[],
        help='fault injection in the sim (its faults parameter, rov_sim/faults.py): '
        'KIND[:TARGET][=VALUE]@START[+DURATION], e.g. thruster_dead:3@20 '
        'thruster_stuck:2=0.5@20 thruster_efficiency:1=0.5@20 usbl_lost@60+20 '
        'usbl_multipath=5@60+10 dvl_lost@60+10 compass_step=10@60 depth_stuck@60 '
        'clock_offset:usbl=0.5@60 transport_loss=20@0',
    )
    ap.add_argument(
        '--thruster-health',
        action='store_true',
        help='the sim flags its thruster faults on thrusters/health (publish_thruster_health): '
        'the allocator re-allocates over the thrusters left',
    )
    ap.add_argument(
        '--discovery-range',
        choices=['localhost', 'subnet'],
        default=None,
        help="ROS_AUTOMATIC_DISCOVERY_RANGE of the run (default: the environment's, else "
        'localhost for the sim, subnet for --vehicle bridge: a topside machine sees the nodes)',
    )
    ap.add_argument('--namespace', default=c.DEFAULT_NAMESPACE)
    ap.add_argument('--quiet', action='store_true', help='no status lines')
    ap.add_argument(
        '--engine',
        choices=runs.ENGINES,
        default='graph',
        help='graph (default): the ROS 2 nodes; headless: the same cores in the same lockstep '
        'order without rclpy, same report and trace',
    )
    live.add_arguments(ap)  # --foxglove [PORT], --console [PORT] (rov_bringup/live.py)
    return ap


def parse_args(argv=None) -> LaunchConfig:
    ap = parser()
    cfg = LaunchConfig(**vars(ap.parse_args(argv)))
    reason = problem(cfg)
    if reason:
        ap.error(reason)
    return cfg


RELEASE_RESEND_S = 2.0  # wall seconds without an answer before the release is sent again


def _release(s, operator, stop, timeout_s=60.0, recorder=None) -> bool:
    """Spin until the operator sees dp/enable and the sim's parameters (and the recorder has
    subscribed to the suite's topics), then un-pause the sim."""
    t_end = time.monotonic() + timeout_s
    while not (operator.connected() and (recorder is None or recorder.ready())):
        if time.monotonic() > t_end or stop['signal'] is not None:
            return False
        s.executor.spin_once(timeout_sec=0.05)
    t0 = operator.sim_time
    fut = operator.set_sim_parameter('paused', False)
    resend_at = time.monotonic() + RELEASE_RESEND_S
    while not fut.done():
        if operator.sim_time > t0:
            # the sim runs: the response was lost on the way back (Fast DDS can drop a service
            # response whose reply reader it has not matched yet: "failed to send response")
            return True
        if time.monotonic() > t_end or stop['signal'] is not None:
            return False
        if time.monotonic() > resend_at:  # neither an answer nor a moving clock: ask again
            fut = operator.set_sim_parameter('paused', False)
            resend_at = time.monotonic() + RELEASE_RESEND_S
        s.executor.spin_once(timeout_sec=0.05)
    return all(r.successful for r in fut.result().results)


def main(argv=None) -> int:
    return run(parse_args(argv))


def run(cfg: LaunchConfig) -> int:
    """One run of ``cfg`` in this process -> its exit code (0; 1: the graph did not come up or a
    node gave up; 2: a value that cannot be used, said in one line on stderr). The report goes
    to cfg.report."""
    reason = problem(cfg)
    if reason:
        print(f'[launch] {reason}', file=sys.stderr, flush=True)
        return 2
    if cfg.engine == 'headless':  # the same cores without rclpy (rov_bringup/headless.py)
        if importlib.util.find_spec('rov_bringup.headless') is None:
            msg = '[launch] --engine headless: rov_bringup.headless is not in this tree'
            print(msg, file=sys.stderr)
            return 2
        from rov_bringup import headless

        return headless.run(cfg)
    if cfg.vehicle == 'bridge':  # the real vehicle: no sim, no scenario, system time
        from rov_bringup import launch_bridge

        return launch_bridge.run(dataclasses.replace(cfg, duration=cfg.duration or 0.0))
    return _run_sim(cfg)


def _run_sim(a: LaunchConfig) -> int:
    scenario = mission.get_scenario(a.scenario)
    duration = mission.run_duration(scenario, a.duration)  # 0 = until Ctrl-C
    runs.use_domain(a.domain_id)
    from rov_bringup.launch_bridge import apply_discovery_range

    apply_discovery_range(a)  # --discovery-range, else the environment's, else LOCALHOST
    if a.multiprocess:
        # same-host processes: Fast DDS shared-memory transport only. Measured on 2 cores, a
        # 60 s run took 9.1 s wall with SHM against 11.3-12.5 s with the default (UDP + SHM);
        # tools on the default transports (rovctl, ros2 CLI on this host) still connect.
        os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'SHM')
    extra = [os.path.abspath(p) for p in a.params]
    for f in extra:
        if not os.path.exists(f):
            print(f'parameter file not found: {f}', file=sys.stderr)
            return 2
    per_node = suite.run_overrides(
        scenario,
        noise=a.noise,
        seed=a.seed,
        speed=a.speed,
        controller=a.controller,
        plant=a.plant,
        multiprocess=a.multiprocess,
        faults=a.faults,
        thruster_health=a.thruster_health,
    )
    # the forward DVL on: the coverage node too (net/coverage, rov_bringup/coverage_node.py)
    coverage = suite.forward_dvl_on(per_node, extra, a.namespace)
    names = suite.run_node_names(record=bool(a.record), coverage=coverage)
    problems = suite.check_parameters(per_node, extra, names, a.namespace, scenario.name)
    if problems:  # no node runs on a value that was asked for and refused
        for line in problems:
            print(f'[launch] {line}', file=sys.stderr, flush=True)
        return 2
    extra = config_check.normalized_copies(extra, names, a.namespace)

    import rclpy
    from rclpy.executors import ExternalShutdownException

    stop = {'signal': None}

    def _on_signal(signum, _frame):
        stop['signal'] = signum

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)

    s = suite.InProcessSuite(
        scenario,
        per_node,
        namespace=a.namespace,
        duration_s=duration,
        print_status=not a.quiet,
        extra_param_files=extra,
        skip_nodes=[n for n, _, _ in suite.NODES] if a.multiprocess else (),
    )
    operator = s.operator
    if coverage:  # in this process, also with --multiprocess (as the recorder)
        from rov_bringup.coverage_node import make_coverage

        try:
            s.nodes[c.NODE_COVERAGE] = make_coverage(s.param_files, a.namespace)
        except ValueError as err:  # ParamConfigError, a bad site file: with the reason
            print(f'[launch] coverage: {err}', file=sys.stderr, flush=True)
            s.close()
            return 2
        s.add_node(s.nodes[c.NODE_COVERAGE])
    try:
        live.start(a, s)  # --console, --foxglove: closed with the suite
    except (OSError, RuntimeError) as err:
        print(f'[launch] live view: {err}', file=sys.stderr, flush=True)
        s.close()
        return 2
    rec = None
    if a.record:  # every topic into an MCAP file (rov_bringup/recorder_node.py)
        from rov_bringup import recorder_node

        rec = recorder_node.attach(
            s,
            a.record,
            run=dict(
                vehicle='sim',
                scenario=scenario.name,
                metrics_from_s=scenario.metrics_from_s,
                checkpoints_s=list(scenario.checkpoints_s),
                multiprocess=bool(a.multiprocess),
            ),
        )
    if a.trace:  # written as the run goes: a long run keeps only the newest rows in memory
        operator.open_trace(a.trace)
    sup = None
    kills = list(a.kill)
    exit_code = 0
    try:
        if a.multiprocess:
            sup = supervisor.Supervisor(
                [
                    (
                        name,
                        [sys.executable, '-c', f'from {module} import main; main()']
                        + suite.ros_args(a.namespace, s.param_files),
                    )
                    for name, module, _cls in suite.NODES
                ],
                supervisor.RespawnPolicy(respawn=a.respawn),
                respawned=RESPAWNED,
            )
            sup.start()
            loss = operator.enable_node_loss_response(a.on_node_loss)
        if not _release(s, operator, stop, recorder=rec):
            if stop['signal'] is None:
                print('[launch] the graph did not come up within 60 s', file=sys.stderr, flush=True)
                exit_code = 1
                stop['signal'] = 'startup'
            else:
                print('[launch] stopped before the graph came up', flush=True)
        print(
            f'[launch] scenario {scenario.name} '
            f'({f"{duration:g} sim-s" if duration > 0 else "until Ctrl-C"}), '
            f'{"multi" if a.multiprocess else "one"}-process,'
            f' speed {a.speed:g}, noise {a.noise or scenario.noise}, '
            f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}, ns {a.namespace}',
            flush=True,
        )
        while rclpy.ok() and not operator.done and stop['signal'] is None:
            s.executor.spin_once(timeout_sec=0.05)
            if sup is None:
                continue
            while kills and operator.sim_time >= kills[0][1]:
                name, _t = kills.pop(0)
                pid = sup.pid(name)
                if pid is not None:
                    print(f'[launch] drill: kill -9 {name} (pid {pid})', flush=True)
                    loss.mark_kill(name)
                    os.kill(pid, signal.SIGKILL)
            for kind, name, detail in sup.poll():
                if kind == 'died':
                    print(f'[launch] node {name} exited with code {detail}', flush=True)
                    loss.node_died(name)
                elif kind == 'respawned':
                    print(f'[launch] node {name} respawned (pid {detail})', flush=True)
                    loss.node_back(name)
                elif kind == 'gave_up':
                    print(
                        f'[launch] node {name}: {detail} deaths, no more restarts; stopping',
                        flush=True,
                    )
                    stop['signal'] = 'child'
        if stop['signal'] in ('child', 'startup'):
            exit_code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if a.report:
            ctl = operator.dp_state.get('controller') or a.controller or 'unknown'
            rep = operator.report(
                ctl,
                extra=dict(
                    noise=a.noise or scenario.noise,
                    seed=a.seed,
                    speed=a.speed,
                    multiprocess=bool(a.multiprocess),
                    duration_requested_s=duration,
                    **({'node_loss': operator.node_loss.summary()} if sup is not None else {}),
                    **({'faults': list(a.faults)} if a.faults else {}),
                    **({'thruster_health': True} if a.thruster_health else {}),
                ),
            )
            with open(a.report, 'w') as f:
                json.dump(rep, f, indent=2)
            print(
                f'[launch] report written to {a.report}: ne_mean_m={rep["ne_mean_m"]} '
                f'heading_rms_deg={rep["heading_rms_deg"]} sim {rep["sim_time_s"]:.1f} s in '
                f'{rep["wall_time_s"]:.1f} s wall',
                flush=True,
            )
        if a.trace:
            operator.write_trace(a.trace)
        if rec is not None:
            rec.finish(end=dict(sim_end_s=operator.sim_time))
        if sup is not None:
            suite.stop_children(sup.procs())
        s.close()
        config_check.remove(extra)
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
