"""bridgectl: arm / disarm the thrusters and read the bridge's state (standard interfaces only).

    ./scripts/bridgectl arm       thrusters/enable false, then true (the edge arms)
    ./scripts/bridgectl disarm    thrusters/enable false: zero thrust
    ./scripts/bridgectl status    the bridge's /diagnostics once (inputs, thrusters)

(``python -m rov_bringup.bridgectl`` in the environment; ``bridgectl`` after a colcon
install.) On another machine than the suite's (a topside laptop), use ``--discovery-range
subnet`` (or ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET) and the run's ROS_DOMAIN_ID. With a full
ROS 2 install the same is ``ros2 service call /rov/thrusters/enable std_srvs/srv/SetBool
"{data: true}"`` and ``ros2 topic echo /diagnostics``.
"""

import argparse
import os
import sys
import time
from typing import Optional, Tuple

from rov_msgs_py import contract as c

# ---------------------------------------------------------------------------------------------
# pure helpers, shared with the launcher (rov_bringup.launch_bridge, scripts/launch.py)
# ---------------------------------------------------------------------------------------------
#: choices of ``scripts/run --discovery-range`` (ROS_AUTOMATIC_DISCOVERY_RANGE, upper case)
DISCOVERY_RANGES = ('localhost', 'subnet')
#: the caller's own ROS_AUTOMATIC_DISCOVERY_RANGE ('' = none), saved by scripts/_bootstrap.sh
#: before it sets its LOCALHOST default for the tools
USER_RANGE_VAR = 'ROV_USER_DISCOVERY_RANGE'
RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


def discovery_range(option: Optional[str], vehicle: str, environ) -> Tuple[str, str]:
    """-> (ROS_AUTOMATIC_DISCOVERY_RANGE for this run, where it comes from). ``--discovery-range``
    when given; else the caller's own environment variable (the one scripts/_bootstrap.sh found,
    or the process's without the bootstrap); else LOCALHOST for the sim (one machine: nothing
    of another run on the network can join it) and SUBNET for ``--vehicle bridge`` (the
    topside laptop, rovctl / the console / Foxglove on another machine, must see the nodes)."""
    if option:
        return option.upper(), '--discovery-range'
    user = environ.get(USER_RANGE_VAR) if USER_RANGE_VAR in environ else environ.get(RANGE_VAR)
    if user:
        return user, 'environment'
    return ('SUBNET' if vehicle == 'bridge' else 'LOCALHOST'), f'default of --vehicle {vehicle}'


def clock_label(t_unix: Optional[float], elapsed_s: float) -> str:
    """The time part of a bridge status line: the local clock time HH:MM:SS of ``t_unix`` (the
    dp/state stamp: system time in a bridge run) and the seconds since the launch, e.g.
    ``14:02:31 +  125s``; ``--:--:--`` before the first dp/state."""
    hms = '--:--:--' if t_unix is None else time.strftime('%H:%M:%S', time.localtime(t_unix))
    return f'{hms} +{elapsed_s:5.0f}s'


def set_gate(node, executor, on: bool, timeout: float = 5.0):
    from std_srvs.srv import SetBool

    cli = node.create_client(SetBool, c.SRV_THRUSTERS_ENABLE, qos_profile=c.QOS_SERVICE)
    try:
        t_end = time.monotonic() + timeout
        while not cli.service_is_ready():
            if time.monotonic() > t_end:
                return False, f'service {c.SRV_THRUSTERS_ENABLE} not available'
            executor.spin_once(timeout_sec=0.05)
        fut = cli.call_async(SetBool.Request(data=bool(on)))
        while not fut.done():
            if time.monotonic() > t_end:
                return False, f'no answer from {c.SRV_THRUSTERS_ENABLE}'
            executor.spin_once(timeout_sec=0.05)
        r = fut.result()
        return r.success, r.message
    finally:
        node.destroy_client(cli)


def arm(node, executor, timeout: float = 5.0):
    ok, msg = set_gate(node, executor, False, timeout)
    if not ok:
        return ok, msg
    executor.spin_once(timeout_sec=0.1)
    return set_gate(node, executor, True, timeout)


def read_status(node, executor, timeout: float = 5.0):
    from diagnostic_msgs.msg import DiagnosticArray

    box = {}

    def cb(arr):
        for s in arr.status:
            if s.name.startswith('bridge/'):
                box[s.name] = s

    sub = node.create_subscription(DiagnosticArray, c.TOPIC_DIAGNOSTICS, cb, c.QOS_DIAGNOSTICS)
    t_end = time.monotonic() + timeout
    try:
        while time.monotonic() < t_end and 'bridge/thrusters' not in box:
            executor.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_subscription(sub)
    return box


def main(argv=None):
    from rov_bringup.runs import use_domain
    from rov_msgs_py.cli_session import cli_session

    ap = argparse.ArgumentParser(prog='bridgectl', description=__doc__.split('\n\n')[0])
    ap.add_argument('--ns', default=c.DEFAULT_NAMESPACE)
    ap.add_argument('--domain-id', type=int, default=None)
    ap.add_argument('--timeout', type=float, default=5.0)
    ap.add_argument(
        '--discovery-range',
        choices=list(DISCOVERY_RANGES),
        default=None,
        help='ROS_AUTOMATIC_DISCOVERY_RANGE (default: the environment, else localhost); subnet '
        'to reach a suite on another machine',
    )
    ap.add_argument('cmd', choices=['arm', 'disarm', 'status'])
    a = ap.parse_args(argv)
    if a.discovery_range:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = a.discovery_range.upper()
    use_domain(a.domain_id)
    with cli_session('bridgectl', a.ns) as (node, ex):
        if a.cmd == 'status':
            box = read_status(node, ex, a.timeout)
            for name in sorted(box):
                s = box[name]
                vals = ' '.join(f'{kv.key}={kv.value}' for kv in s.values if kv.value != '')
                print(f'{name}: {s.message} ({vals})')
            ok = bool(box)
            if not ok:
                print(f'no bridge diagnostics within {a.timeout:.1f} s')
        else:
            ok, msg = (arm if a.cmd == 'arm' else lambda n, e, t: set_gate(n, e, False, t))(
                node, ex, a.timeout
            )
            print(msg)
        return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
