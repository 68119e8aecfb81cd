"""The modes through the controller node's interfaces, closed loop on simulated time.

The one-process suite (sim, EKF, dp_controller, allocator, the operator engaging DP at t = 5 s,
field noise, the 50 / 50 N current) driven only through the standard interfaces a full ROS 2
install uses: the ``mode`` / ``goto_speed`` / ``path_*`` / ``survey_*`` parameters (rovctl's
calls), geometry_msgs/PoseStamped on dp/goto, nav_msgs/Path on dp/path, sensor_msgs/Joy on joy
and geometry_msgs/TwistStamped on dp/cmd_vel. Measured on ground truth.
"""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Joy

from rov_bringup import rovctl
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.joy import load_joy_mapping
from rov_msgs_py.kinematics import wrap_angle_array

MAP = load_joy_mapping()  # the packaged gamepad mapping
N_AXES, N_BUTTONS = 6, 21  # the game_controller_node's


class Probe:
    """Test-side node on sim time: truth, dp/state, /rosout; publishers of the flying inputs."""

    def __init__(self, s):
        self.node = n = Node('probe', parameter_overrides=[Parameter('use_sim_time', value=True)])
        self.truth, self.states, self.logs = [], [], []
        n.create_subscription(
            Odometry,
            c.TOPIC_GROUND_TRUTH,
            lambda m: self.truth.append(cv.odometry_from_msg(m)),
            c.QOS_ODOM,
        )
        n.create_subscription(
            DiagnosticStatus,
            c.TOPIC_DP_STATE,
            lambda m: self.states.append(cv.dp_state_from_msg(m)),
            c.QOS_LATCHED,
        )
        n.create_subscription(
            Log,
            '/rosout',
            lambda m: self.logs.append(m.msg),
            QoSProfile(
                depth=1000,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            ),
        )
        self.pub_joy = n.create_publisher(Joy, c.TOPIC_JOY, c.QOS_PILOT)
        self.pub_vel = n.create_publisher(TwistStamped, c.TOPIC_CMD_VEL, c.QOS_PILOT)
        self.pub_goto = n.create_publisher(PoseStamped, c.TOPIC_GOTO, c.QOS_COMMAND)
        self.pub_path = n.create_publisher(Path, c.TOPIC_PATH, c.QOS_COMMAND)
        self.pub_sp = n.create_publisher(PoseStamped, c.TOPIC_SETPOINT, c.QOS_COMMAND)
        s.executor.add_node(n)
        self.s = s

    @property
    def ctrl(self):
        return self.s.nodes[c.NODE_CONTROLLER]

    def pos(self):
        return np.array(self.truth[-1][1])

    def param(self, name):
        return self.ctrl.get_parameter(name).value

    def stream(self, make, pub, seconds, rate_hz=10.0):
        """Publish make() every 1 / rate_hz of sim time for ``seconds``."""
        t0 = self.s.sim_time()
        for k in range(int(round(seconds * rate_hz))):
            assert self.s.spin_until_sim_time(t0 + k / rate_hz, wall_timeout_s=60)
            pub.publish(make())

    def ran(self, n0, mode):
        """dp/state since index n0 showed ``mode`` and then dp (the plan's end)."""
        seen = [st['mode'] for st in self.states[n0:]]
        return mode in seen and seen[-1] == 'dp' and 'dp' in seen[seen.index(mode) :]

    def logs_with(self, text):
        return [x for x in self.logs if text in x]


def joy(surge=0.0, deadman=True, **buttons):
    m = Joy()
    m.axes = [0.0] * N_AXES
    m.buttons = [0] * N_BUTTONS
    i, k = MAP.axes[0]
    m.axes[i] = surge / k
    if MAP.deadman >= 0:
        m.buttons[MAP.deadman] = int(deadman)
    for act, on in buttons.items():
        m.buttons[MAP.buttons[act]] = int(on)
    return m


@pytest.fixture
def fly(station_keeping):
    s, p = station_keeping(Probe)
    assert s.spin_until_sim_time(25.0, wall_timeout_s=120)  # engaged at 5 s, settled
    assert s.operator.dp_state.get('mode') == 'dp', s.operator.dp_state
    return s, p


def _seg_dist(q, a, b):
    d = b - a
    u = np.clip((q - a) @ d / (d @ d), 0.0, 1.0)
    return float(np.linalg.norm(q - a - u * d))


def _speeds(truth, t0):
    return np.array([np.linalg.norm(nu[:3]) for t, _eta, nu, _P in truth if t >= t0])


def test_goto_with_a_speed_limit_reaches_the_goal(fly):
    s, p = fly
    start = p.pos()
    goal = start[:3] + np.array([3.0, 1.5, 0.5])
    t0 = s.sim_time()
    n0 = len(p.states)
    ok, msg = rovctl.goto(p.node, s.executor, *goal, 30.0, speed=0.2)
    assert ok, msg
    assert p.param('goto_speed') == 0.2 and p.param('mode') == 'goto'
    assert s.spin_until(lambda: p.ran(n0, 'goto'), wall_timeout_s=240)
    t_end = s.sim_time()
    assert s.spin_until_sim_time(t_end + 10.0, wall_timeout_s=60)
    assert p.param('mode') == 'dp'  # mirrored when the goal was reached
    # the reference the law tracks keeps the speed limit (dp/state at 10 Hz); the vehicle
    # follows it with the lag of a law that is still learning the vehicle (zero prior)
    ref = np.array(
        [
            [st['time'], st['reference_n'], st['reference_e'], st['reference_d']]
            for st in p.states[n0:]
            if st['mode'] == 'goto' and 'reference_n' in st
        ]
    )
    ref_speed = np.linalg.norm(np.diff(ref[:, 1:], axis=0), axis=1) / np.diff(ref[:, 0])
    assert 0.18 < ref_speed.max() <= 0.2 * 1.02, ref_speed.max()
    peak = _speeds(p.truth, t0).max()
    assert peak <= 0.2 * 1.5, f'peak speed {peak:.3f} m/s'
    eta = p.pos()
    assert math.dist(eta[:3], goal) < 0.15, (eta, goal)
    assert abs(math.degrees(wrap_angle_array(eta[3] - math.radians(30.0)))) < 2.0
    assert 15.0 < t_end - t0 < 40.0  # 3.4 m at 0.2 m/s with the acceleration ramps


def test_joy_in_assisted_moves_the_vehicle_and_releasing_it_holds(fly):
    s, p = fly
    ok, msg = rovctl.set_mode(p.node, s.executor, 'assisted', depth_hold=True, heading_hold=True)
    assert ok, msg
    assert p.param('mode') == 'assisted' and p.param('depth_hold') is True
    start = p.pos()
    psi = start[3]
    p.stream(lambda: joy(surge=0.6), p.pub_joy, 6.0)  # 0.6 stick: ~0.29 m/s forward
    moved = p.pos()[:2] - start[:2]
    along = moved @ [math.cos(psi), math.sin(psi)]
    assert along > 0.8, moved
    # the deadman let go, the stream goes on: the stick is zero, the reference brakes to the
    # stop point ahead and holds it (no bounce-back), the vehicle comes to it (the law, still
    # learning the vehicle from its zero prior, overshoots the stop while it does)
    n0 = len(p.states)
    release = p.pos()
    p.stream(lambda: joy(surge=0.6, deadman=False), p.pub_joy, 24.0)
    ref = np.array([[st['time'], st['reference_n'], st['reference_e']] for st in p.states[n0:]])
    late = ref[ref[:, 0] > ref[-1, 0] - 16.0, 1:]
    assert np.ptp(late, axis=0).max() < 1e-6  # held
    stop = late[-1]
    assert (stop - release[:2]) @ [math.cos(psi), math.sin(psi)] > 0.0  # ahead: no bounce-back
    held = p.pos()
    assert math.dist(held[:2], stop) < 0.25, (held, stop)
    assert abs(held[2] - start[2]) < 0.10  # depth held throughout
    # a button press switches mode (the rising edge, once)
    p.stream(lambda: joy(deadman=False, station=True), p.pub_joy, 0.5)
    assert s.spin_until_sim_time(s.sim_time() + 0.2)
    assert p.param('mode') == 'dp' and p.states[-1]['mode'] == 'dp'


def test_a_stream_that_stops_is_released_after_its_timeout(fly):
    s, p = fly
    assert rovctl.set_mode(p.node, s.executor, 'assisted')[0]
    start = p.pos()
    # 0.25 m/s surge on dp/cmd_vel for 6 s; then the stream just stops (no zero sent)
    vel = cv.cmd_vel_to_msg(0.0, [0.25, 0.0, 0.0, 0.0])
    p.stream(lambda: vel, p.pub_vel, 6.0)
    t_stop = s.sim_time()
    moved = math.dist(p.pos()[:2], start[:2])
    assert moved > 0.5, moved
    n0 = len(p.states)
    assert s.spin_until_sim_time(t_stop + 16.0, wall_timeout_s=60)
    ref = np.array([[st['time'], st['reference_n'], st['reference_e']] for st in p.states[n0:]])
    # released STICK_TIMEOUT_S (0.5 s) after the last message, then braked: the reference
    # covers 0.5 s at 0.25 m/s and its braking distance (a cosine brake of at least
    # MIN_BRAKE_S: 0.19 m from 0.25 m/s), and then holds
    travel = np.linalg.norm(ref[-1, 1:] - ref[0, 1:])
    assert 0.05 < travel < 0.40, travel
    late = ref[ref[:, 0] > t_stop + 3.0, 1:]
    assert np.ptp(late, axis=0).max() < 1e-6
    assert math.dist(p.pos()[:2], ref[-1, 1:]) < 0.25
    # rovctl jog itself (the node's clock: sim time here) moves and releases the same way
    c0 = p.pos()
    ok, msg = rovctl.jog(p.node, s.executor, 'sway', 0.2, duration=3.0)
    assert ok, msg
    assert s.spin_until_sim_time(s.sim_time() + 6.0, wall_timeout_s=60)
    right = (p.pos()[:2] - c0[:2]) @ [-math.sin(c0[3]), math.cos(c0[3])]
    assert right > 0.3, right


def test_a_path_is_followed(fly):
    s, p = fly
    o = p.pos()
    n0 = len(p.states)
    wp = [o[:3] + d for d in ([2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.5])]
    ok, msg = rovctl.follow_path(
        p.node, s.executor, wp, speed=0.25, heading='fixed', heading_deg=math.degrees(o[3])
    )
    assert ok, msg
    assert s.spin_until(lambda: p.ran(n0, 'path'), wall_timeout_s=300)
    legs = {st['leg'] for st in p.states[n0:] if 'leg' in st}
    assert legs == {0, 1, 2}
    # the reference runs on the polyline (start, waypoints), corners included
    st0 = p.states[n0 - 1]  # the reference the path starts from
    poly = [np.array([st0['reference_n'], st0['reference_e'], st0['reference_d']])] + wp
    ref = [
        np.array([st['reference_n'], st['reference_e'], st['reference_d']])
        for st in p.states[n0:]
        if st['mode'] == 'path'
    ]
    off = max(min(_seg_dist(r, a, b) for a, b in zip(poly[:-1], poly[1:])) for r in ref)
    assert off < 0.05, off
    # the vehicle follows it with the lag of a law still learning the vehicle (zero prior):
    # it overshoots each corner's stop by up to ~0.6 m (the rest-to-rest legs of a 4 x 10 m
    # survey with a settled law: tests/unit/test_dp_supervisor_modes.py)
    cross = [abs(st['cross_track_m']) for st in p.states[n0:] if 'cross_track_m' in st]
    assert max(cross) < 0.9, max(cross)
    assert s.spin_until_sim_time(s.sim_time() + 10.0, wall_timeout_s=60)
    assert math.dist(p.pos()[:3], wp[-1]) < 0.5  # settling on the last stop (see above)


def test_out_of_cage_inputs_are_refused_with_a_reason(fly):
    s, p = fly
    sp0 = list(p.param('setpoint'))
    # parameter: refused with the cage's reason, returned to the caller
    ok, why = rovctl.set_setpoint(p.node, s.executor, 30.0, 0.0, 5.0, 0.0)
    assert not ok and 'cage' in why, why
    # topics: refused with the reason in the log, nothing changes
    p.pub_sp.publish(cv.setpoint_to_msg(0.0, [0.0, 24.0, 5.0, 0.0]))
    ok, why = rovctl.goto(p.node, s.executor, 0.0, 0.0, 19.5, 0.0)
    assert not ok and why.startswith('goto refused: ') and 'cage depth' in why, why
    ok, why = rovctl.follow_path(p.node, s.executor, [[1.0, 0.0, 5.0], [0.0, -40.0, 5.0]])
    assert not ok and why.startswith('path refused: ') and 'waypoint 1' in why, why
    ok, why = rovctl.start_survey(
        p.node,
        s.executor,
        'lawnmower',
        origin=[20.0, 0.0],
        length_m=10.0,
        width_m=2.0,
        spacing_m=1.0,
        depth_m=5.0,
    )
    assert not ok and why.startswith('refused: ') and 'cage' in why, why
    assert p.param('survey_origin') == pytest.approx([0.0, 0.0])  # all or none
    assert s.spin_until_sim_time(s.sim_time() + 2.0)
    assert p.logs_with('setpoint rejected') and 'cage' in p.logs_with('setpoint rejected')[-1]
    assert p.param('mode') == 'dp' and p.states[-1]['mode'] == 'dp'
    assert list(p.param('setpoint')) == pytest.approx(sp0)
    # the mode parameter: an unknown mode and a plan mode are refused, the mode stays
    r = p.ctrl.set_parameters([Parameter('mode', value='warp')])[0]
    assert not r.successful and 'one of' in r.reason
    ok, why = rovctl.set_params(p.node, s.executor, {'mode': 'goto'})
    assert not ok and 'dp/goto' in why, why
    assert p.param('mode') == 'dp'
    # a survey inside the cage starts (its parameters and the mode in one set) ...
    o = p.pos()
    ok, why = rovctl.start_survey(
        p.node,
        s.executor,
        'lawnmower',
        origin=[o[0], o[1]],
        length_m=2.0,
        width_m=1.0,
        spacing_m=1.0,
        depth_m=o[2],
        speed=0.2,
    )
    assert ok, why
    assert s.spin_until_sim_time(s.sim_time() + 1.0)
    assert p.param('mode') == 'survey' and p.states[-1]['mode'] == 'survey'
    assert p.states[-1]['legs'] == 4
    # ... and an alias is taken and shows as the mode it names
    assert rovctl.set_mode(p.node, s.executor, 'station')[0]
    assert s.spin_until_sim_time(s.sim_time() + 0.5)
    assert p.param('mode') == 'dp' and p.states[-1]['mode'] == 'dp'


def test_malformed_inputs_are_dropped_without_moving_the_vehicle(fly):
    s, p = fly
    assert rovctl.set_mode(p.node, s.executor, 'assisted')[0]
    assert s.spin_until_sim_time(s.sim_time() + 3.0)
    start = p.pos()
    bad_joys = []
    m = joy(surge=1.0)
    m.axes[MAP.axes[0][0]] = float('nan')
    bad_joys.append(m)
    m = joy(surge=1.0)
    m.axes = m.axes[:1]  # too short for the mapping
    bad_joys.append(m)
    m = joy()
    m.axes[MAP.axes[0][0]] = 7.0  # no joystick gives that
    bad_joys.append(m)
    bad_vel = []
    for v in ([float('inf'), 0, 0, 0], [0.2, 0, 0, 0]):
        bad_vel.append(cv.cmd_vel_to_msg(0.0, v))
    bad_vel[1].twist.angular.x = 0.3  # a roll rate: not a 4-DOF command
    m = cv.cmd_vel_to_msg(0.0, [0.3, 0, 0, 0])
    m.header.frame_id = 'map_ned'
    bad_vel.append(m)
    bad_paths = [Path(), cv.path_to_msg(0.0, [[1.0, 1.0, float('nan')]])]
    m = cv.path_to_msg(0.0, [[1.0, 1.0, 5.0]])
    m.header.frame_id = 'odom'
    bad_paths.append(m)
    k = [0]

    def cycle(msgs):
        def make():
            k[0] += 1
            return msgs[k[0] % len(msgs)]

        return make

    p.stream(cycle(bad_joys), p.pub_joy, 2.0)
    p.stream(cycle(bad_vel), p.pub_vel, 2.0)
    for m in bad_paths:
        p.pub_path.publish(m)
    assert s.spin_until_sim_time(s.sim_time() + 4.0)
    assert math.dist(p.pos()[:3], start[:3]) < 0.10
    assert p.param('mode') == 'assisted' and p.states[-1]['mode'] == 'assisted'
    assert len(p.logs_with('stick input dropped')) >= 1
    assert len(p.logs_with('path refused')) == len(bad_paths)
    # and the node still flies on good input
    p.stream(lambda: cv.cmd_vel_to_msg(0.0, [0.25, 0.0, 0.0, 0.0]), p.pub_vel, 5.0)
    assert math.dist(p.pos()[:2], start[:2]) > 0.25
