"""rovctl: the operator command line (our stand-in for `ros2 service call` / `ros2 param set`).

    rovctl dp on|off              std_srvs/SetBool on dp/enable (on latches the current estimate)
    rovctl hold                   std_srvs/Trigger on dp/hold
    rovctl setpoint N E D YAW_DEG sets the dp_controller `setpoint` parameter (rcl SetParameters);
                                  a rejected one prints the reason and exits 1
    rovctl status                 one line from the latched dp/state
    rovctl watch                  a line per dp/state update (1 Hz), until Ctrl-C
    rovctl mode NAME [--depth-hold] [--heading-hold]
                                  sets the controller's mode (and, for manual / assisted, the
                                  holds) parameters; a refusal prints the reason, exits 1
    rovctl goto N E D YAW_DEG [--speed S]
                                  goto_speed parameter, then a PoseStamped on dp/goto
    rovctl path FILE [--speed S] [--heading path|fixed|point] [--heading-deg H] [--face N E]
                                  the path_* parameters, then a nav_msgs/Path on dp/path (FILE:
                                  YAML list of [N, E, D] or CSV rows N, E, D)
    rovctl survey lawnmower --origin N E --length L --width W --spacing S --depth D
                  [--speed V] [--line-heading H] [--heading fixed|path]
                                  the survey_* parameters and mode survey, all or none
    rovctl jog AXIS VALUE [--for S]
                                  TwistStamped on dp/cmd_vel at 10 Hz for S s (default 1), then
                                  zero: AXIS surge|sway|heave (m/s) or yaw (deg/s), in assisted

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


def set_params(node, executor, values: dict, timeout=5.0):
    """Set controller parameters, all or none (set_parameters_atomically) -> (ok, message);
    a refusal's message is ``refused: <the controller's reason>``."""
    return run_command(node, executor, commands.params(values), timeout)


def set_mode(node, executor, mode, depth_hold=None, heading_hold=None, timeout=5.0):
    try:
        values = commands.mode_params(mode, depth_hold, heading_hold)
    except commands.CommandError as err:
        return False, str(err)
    return set_params(node, executor, values, timeout)


def start_survey(node, executor, pattern='lawnmower', timeout=5.0, **kw):
    """The survey_* parameters (survey_<key> for each keyword) and mode survey, at once."""
    try:
        values = commands.survey_params(pattern, **kw)
    except commands.CommandError as err:
        return False, str(err)
    return set_params(node, executor, values, timeout)


def _publish_and_confirm(node, executor, msg_type, topic, msg, what, accepted, timeout):
    """Publish ``msg`` once a subscriber matched, then wait for dp/state to show
    ``accepted(state)`` or the controller to log '<what> refused: <reason>' -> (ok, message)."""
    from rcl_interfaces.msg import Log

    box = {}

    def on_log(m):
        if m.name.endswith(c.NODE_CONTROLLER) and f'{what} refused: ' in m.msg:
            box.setdefault('refused', m.msg.split(f'{what} refused: ', 1)[1])

    pub = node.create_publisher(msg_type, topic, c.QOS_COMMAND)
    subs = [
        node.create_subscription(Log, '/rosout', on_log, 100),
        node.create_subscription(
            DiagnosticStatus,
            c.TOPIC_DP_STATE,
            lambda m: accepted(cv.dp_state_from_msg(m)) and box.setdefault('ok', True),
            c.QOS_LATCHED,
        ),
    ]
    t_end = time.monotonic() + timeout
    try:
        while pub.get_subscription_count() < 1:
            if time.monotonic() > t_end:
                return False, f'no subscriber on {topic}'
            executor.spin_once(timeout_sec=0.05)
        box.pop('ok', None)  # a latched state from before the message
        pub.publish(msg)
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
            if 'refused' in box:
                return False, f'{what} refused: {box["refused"]}'
            if 'ok' in box:
                return True, f'{what} accepted'
        return False, f'no answer to {what} within {timeout:.1f} s'
    finally:
        for x in subs:
            node.destroy_subscription(x)
        node.destroy_publisher(pub)


def _near(st, goal):
    return all(
        isinstance(st.get(k), float) and abs(st[k] - g) < 1e-3
        for k, g in zip(('setpoint_n', 'setpoint_e', 'setpoint_d'), goal)
    )


def goto(node, executor, n, e, d, yaw_deg, speed=None, timeout=5.0):
    """goto_speed (if given), then the goal on dp/goto -> (ok, message): accepted when
    dp/state shows mode goto with the goal as setpoint."""
    from geometry_msgs.msg import PoseStamped

    try:
        msg = commands.goto_msg(n, e, d, yaw_deg)
    except commands.CommandError as err:
        return False, str(err)
    if speed is not None:
        ok, why = set_params(node, executor, {'goto_speed': float(speed)}, timeout)
        if not ok:
            return ok, why
    return _publish_and_confirm(
        node,
        executor,
        PoseStamped,
        c.TOPIC_GOTO,
        msg,
        'goto',
        lambda st: st.get('mode') == 'goto' and _near(st, (n, e, d)),
        timeout,
    )


def follow_path(node, executor, waypoints, timeout=5.0, **path_kw):
    """The path_* parameters given (speed, heading, heading_deg, face), then the waypoints on
    dp/path -> (ok, message): accepted when dp/state shows mode path to the last waypoint."""
    from nav_msgs.msg import Path

    try:
        msg = commands.path_msg(waypoints)
        values = commands.path_params(**path_kw)
    except commands.CommandError as err:
        return False, str(err)
    if values:
        ok, why = set_params(node, executor, values, timeout)
        if not ok:
            return ok, why
    last = [float(x) for x in waypoints[-1]]
    return _publish_and_confirm(
        node,
        executor,
        Path,
        c.TOPIC_PATH,
        msg,
        'path',
        lambda st: st.get('mode') == 'path' and _near(st, last),
        timeout,
    )


def jog(node, executor, axis, value, duration=1.0, rate_hz=10.0):
    """The body velocity of ``axis`` (m/s; yaw deg/s) on dp/cmd_vel at rate_hz of the node's
    clock for ``duration`` s, then zero (released) -> (ok, message)."""
    from geometry_msgs.msg import TwistStamped

    try:
        vel = commands.jog_velocity(axis, value)
    except commands.CommandError as err:
        return False, str(err)
    pub = node.create_publisher(TwistStamped, c.TOPIC_CMD_VEL, c.QOS_PILOT)
    clock = node.get_clock()
    try:
        t_wait = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < t_wait:
            executor.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1:
            return False, f'no subscriber on {c.TOPIC_CMD_VEL}'
        t0 = clock.now().nanoseconds
        period = int(1e9 / rate_hz)
        k = 0
        while clock.now().nanoseconds - t0 < duration * 1e9:
            if clock.now().nanoseconds >= t0 + k * period:
                pub.publish(cv.cmd_vel_to_msg(clock.now().nanoseconds * 1e-9, vel))
                k += 1
            executor.spin_once(timeout_sec=0.01)
        pub.publish(cv.cmd_vel_to_msg(clock.now().nanoseconds * 1e-9, [0.0] * 4))
        executor.spin_once(timeout_sec=0.05)
    finally:
        node.destroy_publisher(pub)
    return True, f'jog {axis} {float(value):g} for {duration:g} s'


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
    p = sp.add_parser('mode', help='switch mode: ' + ', '.join(c.DP_MODES))
    p.add_argument('name', choices=c.DP_MODES)
    p.add_argument('--depth-hold', action='store_true', help='manual / assisted: hold depth')
    p.add_argument('--heading-hold', action='store_true', help='manual / assisted: hold heading')
    p = sp.add_parser('goto', help='go to N E D (m) YAW (deg) at --speed (m/s)')
    for k in ('n', 'e', 'd', 'yaw_deg'):
        p.add_argument(k, type=float)
    p.add_argument('--speed', type=float, default=None)
    p = sp.add_parser('path', help='follow the waypoints of FILE (YAML or CSV of N, E, D)')
    p.add_argument('file')
    p.add_argument('--speed', type=float, default=None)
    p.add_argument('--heading', choices=('path', 'fixed', 'point'), default=None)
    p.add_argument('--heading-deg', type=float, default=None)
    p.add_argument('--face', type=float, nargs=2, default=None, metavar=('N', 'E'))
    p = sp.add_parser('survey', help='start a survey pattern')
    p.add_argument('pattern', choices=('lawnmower',))
    p.add_argument('--origin', type=float, nargs=2, required=True, metavar=('N', 'E'))
    p.add_argument('--length', type=float, required=True, help='line length (m)')
    p.add_argument('--width', type=float, required=True, help='width to starboard (m)')
    p.add_argument('--spacing', type=float, required=True, help='line spacing (m)')
    p.add_argument('--depth', type=float, required=True, help='depth (m)')
    p.add_argument('--speed', type=float, default=None, help='m/s')
    p.add_argument('--line-heading', type=float, default=None, help='first line (deg)')
    p.add_argument('--heading', choices=('fixed', 'path'), default=None)
    p = sp.add_parser('jog', help='assisted: a body velocity for a while (dp/cmd_vel)')
    p.add_argument('axis', choices=tuple(commands.JOG_AXES))
    p.add_argument('value', type=float, help='m/s (yaw: deg/s)')
    p.add_argument('--for', dest='duration', type=float, default=1.0, help='seconds')
    sp.add_parser('status', help='print the DP state once')
    sp.add_parser('watch', help='print the DP state continuously')
    a = ap.parse_args(argv)
    if a.cmd == 'setpoint':  # garbage is refused before any ROS session
        try:
            commands.check_setpoint(a.n, a.e, a.d, a.yaw_deg)
        except commands.CommandError as err:
            print(err, file=sys.stderr, flush=True)
            return 1
    if a.cmd == 'path':  # a bad file is refused before any ROS session as well
        try:
            waypoints = commands.load_waypoints(a.file)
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
            elif a.cmd == 'mode':
                ok, msg = set_mode(node, ex, a.name, a.depth_hold, a.heading_hold, a.timeout)
            elif a.cmd == 'goto':
                ok, msg = goto(node, ex, a.n, a.e, a.d, a.yaw_deg, a.speed, a.timeout)
            elif a.cmd == 'path':
                ok, msg = follow_path(
                    node,
                    ex,
                    waypoints,
                    a.timeout,
                    speed=a.speed,
                    heading=a.heading,
                    heading_deg=a.heading_deg,
                    face=a.face,
                )
            elif a.cmd == 'survey':
                ok, msg = start_survey(
                    node,
                    ex,
                    a.pattern,
                    a.timeout,
                    origin=a.origin,
                    length_m=a.length,
                    width_m=a.width,
                    spacing_m=a.spacing,
                    depth_m=a.depth,
                    speed=a.speed,
                    line_heading_deg=a.line_heading,
                    heading=a.heading,
                )
            elif a.cmd == 'jog':
                ok, msg = jog(node, ex, a.axis, a.value, a.duration)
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
