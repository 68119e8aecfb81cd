"""bridgectl: arm / disarm the thrusters and read the bridge's state (standard interfaces only).

    python -m rov_bringup.bridgectl arm       thrusters/enable false, then true (the edge arms)
    python -m rov_bringup.bridgectl disarm    thrusters/enable false: zero thrust
    python -m rov_bringup.bridgectl status    the bridge's /diagnostics once (inputs, thrusters)

With a full ROS 2 install the same is ``ros2 service call /rov/thrusters/enable
std_srvs/srv/SetBool "{data: true}"`` and ``ros2 topic echo /diagnostics``.
"""

import argparse
import sys
import time

from rov_msgs_py import contract as c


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
    from rov_msgs_py.node_utils import cli_session

    ap = argparse.ArgumentParser(prog='bridgectl', description=__doc__.split('\n\n')[0])
    ap.add_argument('--ns', default=c.DEFAULT_NAMESPACE)
    ap.add_argument('--domain-id', type=int, default=None)
    ap.add_argument('--timeout', type=float, default=5.0)
    ap.add_argument('cmd', choices=['arm', 'disarm', 'status'])
    a = ap.parse_args(argv)
    with cli_session('bridgectl', a.ns, a.domain_id) as (node, ex):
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
