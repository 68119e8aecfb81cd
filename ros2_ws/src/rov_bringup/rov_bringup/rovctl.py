"""rovctl: the operator command line (our stand-in for `ros2 service call` / `ros2 param set`).

    rovctl dp on|off              std_srvs/SetBool on dp/enable (on latches the current estimate)
    rovctl hold                   std_srvs/Trigger on dp/hold
    rovctl setpoint N E D YAW_DEG sets the dp_controller `setpoint` parameter (rcl SetParameters);
                                  a rejected one prints the reason and exits 1
    rovctl status                 one line from the latched dp/state
    rovctl watch                  a line per dp/state update (1 Hz), until Ctrl-C

Only standard interfaces are used, so the same actions work from a full ROS 2 install with the
`ros2` tools (see the README). The functions below take a node and an executor so tests can call
them in-process.
"""

import argparse
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus

from rov_bringup import commands
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv


def call_service(node, executor, client, request, timeout):
    """Call ``client`` (of ``node``) with ``request``, spinning ``executor`` until the answer or
    ``timeout`` s (wall) -> (response, None) or (None, the reason)."""
    t_end = time.monotonic() + timeout
    while not client.service_is_ready():
        if time.monotonic() > t_end:
            return None, f'service {client.srv_name} not available'
        executor.spin_once(timeout_sec=0.05)
    fut = client.call_async(request)
    while not fut.done():
        if time.monotonic() > t_end:
            return None, f'no answer from {client.srv_name} within {timeout:.1f} s'
        executor.spin_once(timeout_sec=0.05)
    return fut.result(), None


def run_command(node, executor, cmd, timeout=5.0):
    """Send a :class:`rov_bringup.commands.Command` (validated when it was made) through its
    service and wait for the answer -> (ok, message). The console node sends the same requests
    asynchronously (``commands.request`` / ``commands.outcome``)."""
    cli = node.create_client(cmd.srv_type, cmd.service, qos_profile=c.QOS_SERVICE)
    try:
        res, err = call_service(node, executor, cli, commands.request(cmd), timeout)
    finally:
        node.destroy_client(cli)
    return (False, err) if err else commands.outcome(cmd, res)


def dp_enable(node, executor, on: bool, timeout=5.0):
    return run_command(node, executor, commands.dp(on), timeout)


def dp_hold(node, executor, timeout=5.0):
    return run_command(node, executor, commands.hold(), timeout)


def set_setpoint(node, executor, n, e, d, yaw_deg, timeout=5.0):
    """Set the controller's ``setpoint`` parameter -> (ok, message). The value is checked here
    first with the controller's own check (``commands.check_setpoint``:
    ``convert.setpoint_from_param``: finite, |yaw_deg| <= 360, the hard position limit), so
    garbage never leaves the CLI; the controller then checks it against its workspace. A
    rejection's message is ``setpoint rejected: <reason>``."""
    try:
        cmd = commands.setpoint(n, e, d, yaw_deg)
    except commands.CommandError as err:
        return False, str(err)
    return run_command(node, executor, cmd, timeout)


def read_state(node, executor, timeout=5.0):
    box = {}
    sub = node.create_subscription(
        DiagnosticStatus,
        c.TOPIC_DP_STATE,
        lambda m: box.setdefault('s', cv.dp_state_from_msg(m)),
        c.QOS_LATCHED,
    )
    t_end = time.monotonic() + timeout
    try:
        while 's' not in box and time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_subscription(sub)
    return box.get('s')


def main(argv=None):
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from rov_bringup.operator_node import status_line
    from rov_bringup.runs import use_domain
    from rov_msgs_py.cli_session import cli_session

    ap = argparse.ArgumentParser(prog='rovctl', description=__doc__.split('\n\n')[0])
    ap.add_argument('--ns', default=c.DEFAULT_NAMESPACE, help='namespace (default /rov)')
    ap.add_argument('--domain-id', type=int, default=None)
    ap.add_argument('--timeout', type=float, default=5.0)
    sp = ap.add_subparsers(dest='cmd', required=True)
    p = sp.add_parser('dp', help='engage or disengage DP')
    p.add_argument('state', choices=['on', 'off'])
    sp.add_parser('hold', help='hold the current position and heading')
    p = sp.add_parser('setpoint', help='new setpoint N E D (m) YAW (deg)')
    for k in ('n', 'e', 'd', 'yaw_deg'):
        p.add_argument(k, type=float)
    sp.add_parser('status', help='print the DP state once')
    sp.add_parser('watch', help='print the DP state continuously')
    a = ap.parse_args(argv)
    if a.cmd == 'setpoint':  # garbage is refused before any ROS session
        try:
            commands.check_setpoint(a.n, a.e, a.d, a.yaw_deg)
        except commands.CommandError as err:
            print(err, file=sys.stderr, flush=True)
            return 1
    code = 0
    use_domain(a.domain_id)
    with cli_session('rovctl', a.ns) as (node, ex):
        try:
            if a.cmd == 'dp':
                ok, msg = dp_enable(node, ex, a.state == 'on', a.timeout)
            elif a.cmd == 'hold':
                ok, msg = dp_hold(node, ex, a.timeout)
            elif a.cmd == 'setpoint':
                ok, msg = set_setpoint(node, ex, a.n, a.e, a.d, a.yaw_deg, a.timeout)
            elif a.cmd == 'status':
                st = read_state(node, ex, a.timeout)
                ok, msg = (
                    (st is not None),
                    (status_line(st) if st else f'no dp/state within {a.timeout:.1f} s'),
                )
            else:
                last = [0.0]

                def show(m):
                    if time.monotonic() - last[0] >= 1.0:
                        last[0] = time.monotonic()
                        print(status_line(cv.dp_state_from_msg(m)), flush=True)

                node.create_subscription(DiagnosticStatus, c.TOPIC_DP_STATE, show, c.QOS_LATCHED)
                while rclpy.ok():
                    ex.spin_once(timeout_sec=0.1)
                ok, msg = True, ''
            if msg:
                print(msg, file=sys.stdout if ok else sys.stderr, flush=True)
            code = 0 if ok else 1
        except (KeyboardInterrupt, ExternalShutdownException):
            code = 0
    return code


if __name__ == '__main__':
    sys.exit(main())
