"""The interface contract of the ROV DP suite: the one place where names, QoS and frames live.

Every node, the launcher, the operator CLI and the tests import these names; nothing else spells a
topic, a service or a frame id. All topic and service names are *relative*, so they resolve under
the node namespace (default ``/rov``), except ``/clock`` and ``/diagnostics`` which are global
by ROS convention.

Frames (REP-105 names with the REP-156 draft suffixes for marine vehicles):

* ``map_ned``       world-fixed, North-East-Down, origin at the cage reference point (metres).
* ``base_link_frd`` body frame, x forward, y right (starboard), z down; origin at the vehicle's CO.

Units are SI everywhere (m, m/s, rad, rad/s, N, N m, Pa); headings on operator-facing interfaces
(``setpoint`` parameter, rovctl, dp/state) are degrees and are marked ``_deg``.

Topic map (types from common_interfaces only):

===============================  =========================================  ===========  =======
name (relative to namespace)     type                                       frame        QoS
===============================  =========================================  ===========  =======
sensors/dvl                      geometry_msgs/TwistWithCovarianceStamped   base_link_frd SENSOR
sensors/usbl                     geometry_msgs/PoseWithCovarianceStamped    map_ned      SENSOR
sensors/pressure                 sensor_msgs/FluidPressure (absolute, Pa)   base_link_frd SENSOR
sensors/compass                  sensor_msgs/Imu (orientation = heading)    base_link_frd SENSOR
ground_truth/odometry            nav_msgs/Odometry                          map_ned      TRUTH
odometry/filtered                nav_msgs/Odometry (EKF output)             map_ned      ODOM
dp/wrench                        geometry_msgs/WrenchStamped (X,Y,Z,N)      base_link_frd COMMAND
thrusters/command                sensor_msgs/JointState, effort = u in      (sender)     COMMAND
                                 [-1, 1] for thruster_1..thruster_6
thrusters/achieved_wrench        geometry_msgs/WrenchStamped                base_link_frd COMMAND
thrusters/applied                sensor_msgs/JointState, effort = u the     (sender)     COMMAND
                                 plant integrated (sim, optional)
thrusters/health                 sensor_msgs/JointState, effort = available -            LATCHED
                                 fraction in [0, 1] of thruster_1..6
dp/setpoint                      geometry_msgs/PoseStamped (input)          map_ned      COMMAND
dp/goto                          geometry_msgs/PoseStamped (input: go-to)   map_ned      COMMAND
dp/path                          nav_msgs/Path (input: waypoints)           map_ned      COMMAND
dp/cmd_vel                       geometry_msgs/TwistStamped (input:         base_link_frd PILOT
                                 assisted body velocity u, v, w, r)
joy                              sensor_msgs/Joy (input: the stock joy      -            PILOT
                                 node; mapping rov_msgs_py/config/joy.yaml)
dp/enabled                       std_msgs/Bool                              -            LATCHED
dp/state                         diagnostic_msgs/DiagnosticStatus           -            LATCHED
dp/estimates                     std_msgs/Float64MultiArray (15, labelled)  -            LATCHED
/clock                           rosgraph_msgs/Clock (sim only)             -            CLOCK
sensors/dvl_forward/range_<i>    sensor_msgs/Range, i = 0..3 (the forward   dvl_forward_ SENSOR
                                 DVL's beams; +inf = no return, nan =       beam_<i>
                                 invalid; issue 28)
sensors/dvl_forward/twist        geometry_msgs/TwistWithCovarianceStamped   dvl_forward  SENSOR
                                 (velocity relative to the net)
net/relative                     geometry_msgs/PoseWithCovarianceStamped    base_link_frd ODOM
                                 (the foot of the perpendicular on the
                                 fitted net plane; yaw = relative heading;
                                 only while locked)
net/locked                       std_msgs/Bool (on every lock change)       -            LATCHED
ground_truth/net                 std_msgs/Float64MultiArray (sim truth:     -            TRUTH
                                 NET_TRUTH_LABELS)
net/coverage                     nav_msgs/OccupancyGrid (camera coverage:   net_cylinder LATCHED
                                 x = arc along the net, y = depth;
                                 100 seen, 0 not yet)
net/coverage_fraction            std_msgs/Float64 (covered share, 0..1)     -            LATCHED
===============================  =========================================  ===========  =======

The net topics (issue 28, docs/net.md) exist only when the sim's ``dvl_forward`` parameter (or
the vehicle file's ``dvl_forward.enabled``) is on; the EKF node's net-relative estimator
(rov_ekf/net_relative.py) turns the beams into ``net/relative`` and ``net/locked``. On
``net/relative`` with d the distance and r the relative heading: position = (d cos r, d sin r,
0), orientation = yaw r, the x-y covariance block = J cov(d, r) J^T with J = d(x, y)/d(d, r),
the yaw variance = var r (rov_msgs_py.net_convert decodes it back).

``thrusters/health`` (input of the allocator; the sim publishes the truth when its
``publish_thruster_health`` is true, a health monitor or the operator on a real vehicle): names
``thruster_1..thruster_6`` (all six, any order), ``effort`` = the available thrust fraction in
[0, 1] (1 healthy, 0.5 half efficiency, 0 dead), ``position`` empty or six known stuck commands
in [-1, 1] (nonzero only where effort is 0: a thruster stuck at that command, whose force the
allocator subtracts from the demand), ``velocity`` unused. Latched: a late allocator gets the
last health. A malformed message (wrong names or length, NaN, out of range) is rejected with a
logged reason and the previous health stays.

``thrusters/command`` names its sender: ``header.frame_id`` is the publishing node's fully
qualified name (``/rov/thrust_allocator``); the sim and the bridge obey only their
``command_source`` (default COMMAND_SOURCE_DEFAULT) and ignore, count and log everything else.

Flying (the modes of rov_dp_controller/supervisor.py, docs/architecture.md "Modes"): the
controller's ``mode`` parameter (off, manual, assisted, dp / station, survey; goto and path
show while a goal or a path runs) with ``depth_hold`` / ``heading_hold``; a pose on
``dp/goto`` goes there at the ``goto_speed`` parameter (a separate topic, not a mode of
``dp/setpoint``: a setpoint keeps meaning "station on it through eq. 43", and PoseStamped has
no speed field); a ``dp/path`` is followed at ``path_speed`` with ``path_heading``; ``mode``
:= survey starts the pattern of the ``survey_*`` parameters. ``joy`` and ``dp/cmd_vel`` are
the stick of manual and assisted: a stream, released (zero) when it stops for
supervisor.STICK_TIMEOUT_S, when the Joy deadman button is let go, or when a message is
malformed (dropped). The cage of the ``site_file`` parameter refuses goals, paths and survey
legs outside it with the reason (logged; the parameter set returns it).

Services: ``dp/enable`` (std_srvs/SetBool), ``dp/hold`` (std_srvs/Trigger),
``ekf/reset`` (std_srvs/Trigger), ``thrusters/enable`` (std_srvs/SetBool), all with QOS_SERVICE
on both ends (server and client): a queue of 100 requests, so a burst of up to 100 unawaited
calls is answered in full (rclpy's services default, depth 10, answered only 10 of a burst of
50); beyond 100 outstanding calls the oldest are dropped. Diagnostics: ``/diagnostics``
(diagnostic_msgs/DiagnosticArray, QOS_DIAGNOSTICS).
"""

# --------------------------------------------------------------------------------------------
# Namespace, node names
# --------------------------------------------------------------------------------------------
DEFAULT_NAMESPACE = '/rov'

NODE_SIM = 'sim'
NODE_EKF = 'ekf'
NODE_CONTROLLER = 'dp_controller'
NODE_ALLOCATOR = 'thrust_allocator'
NODE_OPERATOR = 'operator'
#: ``--record FILE``: every topic into an MCAP file (rov_bringup/recorder_node.py); its
#: DiagnosticStatus on /diagnostics is named ``<namespace>/recorder`` (dropped messages)
NODE_RECORDER = 'recorder'
#: the camera coverage of the net (rov_bringup/coverage_node.py): started by the launcher when
#: the forward DVL is on (the sim's ``dvl_forward``)
NODE_COVERAGE = 'coverage'
#: the only node whose ``thrusters/command`` the sim and the bridge obey (their
#: ``command_source`` parameter; relative: in the node's namespace; '' = any publisher)
COMMAND_SOURCE_DEFAULT = NODE_ALLOCATOR

# --------------------------------------------------------------------------------------------
# Frames
# --------------------------------------------------------------------------------------------
WORLD_FRAME = 'map_ned'
BODY_FRAME = 'base_link_frd'

# --------------------------------------------------------------------------------------------
# Topics (relative: they resolve under the node namespace)
# --------------------------------------------------------------------------------------------
TOPIC_DVL = 'sensors/dvl'
TOPIC_USBL = 'sensors/usbl'
TOPIC_PRESSURE = 'sensors/pressure'
TOPIC_COMPASS = 'sensors/compass'
TOPIC_GROUND_TRUTH = 'ground_truth/odometry'
TOPIC_ODOM_FILTERED = 'odometry/filtered'
TOPIC_WRENCH = 'dp/wrench'
TOPIC_THRUSTER_CMD = 'thrusters/command'
TOPIC_ACHIEVED_WRENCH = 'thrusters/achieved_wrench'
#: the sim's `publish_applied_thrust`: per frame, the commands its plant integrated (zero after
#: the command timeout); the fault drills measure "thrust zero" on it
TOPIC_THRUSTERS_APPLIED = 'thrusters/applied'
TOPIC_SETPOINT = 'dp/setpoint'
#: geometry_msgs/PoseStamped, map_ned: go to this pose at the controller's goto_speed
TOPIC_GOTO = 'dp/goto'
#: nav_msgs/Path, map_ned: follow the poses' positions leg by leg (path_speed, path_heading)
TOPIC_PATH = 'dp/path'
#: geometry_msgs/TwistStamped, base_link_frd: assisted flying, [u, v, w] linear, r angular.z
TOPIC_CMD_VEL = 'dp/cmd_vel'
#: sensor_msgs/Joy from the stock `joy` node (relative: under the namespace)
TOPIC_JOY = 'joy'
TOPIC_DP_ENABLED = 'dp/enabled'
TOPIC_DP_STATE = 'dp/state'
TOPIC_DP_ESTIMATES = 'dp/estimates'
TOPIC_THRUSTERS_ENABLED = 'thrusters/enabled'  # std_msgs/Bool, LATCHED: the allocator's gate
#: sensor_msgs/JointState, LATCHED: per-thruster available fraction (effort) and stuck command
#: (position) -> the allocator re-allocates over what is left
TOPIC_THRUSTER_HEALTH = 'thrusters/health'
TOPIC_CLOCK = '/clock'
#: the forward DVL (issue 28): one sensor_msgs/Range per beam, frame DVL_FORWARD_BEAM_FRAME
N_DVL_FORWARD_BEAMS = 4
TOPIC_DVL_FORWARD_RANGE_0 = 'sensors/dvl_forward/range_0'
TOPIC_DVL_FORWARD_RANGE_1 = 'sensors/dvl_forward/range_1'
TOPIC_DVL_FORWARD_RANGE_2 = 'sensors/dvl_forward/range_2'
TOPIC_DVL_FORWARD_RANGE_3 = 'sensors/dvl_forward/range_3'
#: the four beams' topics, by beam index
DVL_FORWARD_RANGE_TOPICS = (
    TOPIC_DVL_FORWARD_RANGE_0,
    TOPIC_DVL_FORWARD_RANGE_1,
    TOPIC_DVL_FORWARD_RANGE_2,
    TOPIC_DVL_FORWARD_RANGE_3,
)
TOPIC_DVL_FORWARD_TWIST = 'sensors/dvl_forward/twist'
DVL_FORWARD_FRAME = 'dvl_forward'
DVL_FORWARD_BEAM_FRAMES = tuple(f'dvl_forward_beam_{i}' for i in range(4))
#: geometry_msgs/PoseWithCovarianceStamped in BODY_FRAME, published only while locked
TOPIC_NET_RELATIVE = 'net/relative'
#: std_msgs/Bool, LATCHED: the net-relative lock, on every change
TOPIC_NET_LOCKED = 'net/locked'
#: std_msgs/Float64MultiArray, the sim's truth per frame (NET_TRUTH_LABELS)
TOPIC_GROUND_TRUTH_NET = 'ground_truth/net'
#: nav_msgs/OccupancyGrid, LATCHED, frame NET_COVERAGE_FRAME: the azimuth x depth camera
#: coverage of the net (rov_bringup/coverage_live.py: x = arc length along the net, y = depth,
#: 100 = seen, 0 = not yet)
TOPIC_NET_COVERAGE = 'net/coverage'
#: std_msgs/Float64, LATCHED: the covered fraction of the map's cells, in [0, 1]
TOPIC_NET_COVERAGE_FRACTION = 'net/coverage_fraction'
#: the net unrolled: x = R * azimuth (m, azimuth from North, clockwise, R the site's cage
#: radius), y = depth (m, down), z = 0
NET_COVERAGE_FRAME = 'net_cylinder'
NET_TRUTH_LABELS = ('t', 'distance_m', 'azimuth_rad', 'depth_m', 'contacts', 'in_contact')
TOPIC_DIAGNOSTICS = '/diagnostics'

#: the values of the controller's ``mode`` parameter (rov_dp_controller.supervisor.PARAM_MODES):
#: off, manual, assisted, dp (alias station), and the plan modes goto, path, survey
DP_MODES = (
    'off',
    'manual',
    'assisted',
    'dp',
    'net_follow',
    'net_survey',
    'station',
    'goto',
    'path',
    'survey',
)

# --------------------------------------------------------------------------------------------
# Services
# --------------------------------------------------------------------------------------------
SRV_DP_ENABLE = 'dp/enable'  # std_srvs/SetBool: true latches the current estimate as setpoint
SRV_DP_HOLD = 'dp/hold'  # std_srvs/Trigger: hold the current estimate
SRV_EKF_RESET = 'ekf/reset'  # std_srvs/Trigger: re-initialise the EKF from the next fixes
SRV_THRUSTERS_ENABLE = 'thrusters/enable'  # std_srvs/SetBool: allocator gate; false -> zero thrust

#: the order in which a filter fuses measurements of the same stamp (absolute position first,
#: then depth, heading, velocity: rov_ekf's tie-break), and so the order in which the simulator
#: publishes one frame's measurements: none of them then arrives behind a later-ranked one of
#: its stamp, which would make the filter roll back and fuse both again (same result, twice the
#: work)
SENSOR_FUSION_ORDER = ('usbl', 'depth', 'compass', 'dvl')

# --------------------------------------------------------------------------------------------
# Thrusters
# --------------------------------------------------------------------------------------------
N_THRUSTERS = 6
THRUSTER_NAMES = tuple(f'thruster_{i + 1}' for i in range(N_THRUSTERS))

# --------------------------------------------------------------------------------------------
# The adaptive parameter vector Psi (paper eq. 28 / Appendix B), in order
# --------------------------------------------------------------------------------------------
PSI_LABELS = (
    'm11',
    'm22',
    'm33',
    'm44',
    'X_u',
    'Y_v',
    'Z_w',
    'N_r',
    'X_uu',
    'Y_vv',
    'Z_ww',
    'N_rr',
    'g_z',
    'tau_cN',
    'tau_cE',
)
N_PSI = len(PSI_LABELS)

# Controlled DOFs: the 4-DOF model [N, E, D, psi] / [u, v, w, r] / [X, Y, Z, N]
DOF_LABELS = ('N', 'E', 'D', 'psi')

# --------------------------------------------------------------------------------------------
# Physical constants used by conversions (pressure <-> depth)
# --------------------------------------------------------------------------------------------
ATMOSPHERIC_PRESSURE_PA = 101325.0
SEAWATER_DENSITY = 1025.0  # kg/m^3; fresh water 997
GRAVITY = 9.80665

# --------------------------------------------------------------------------------------------
# QoS profiles
# --------------------------------------------------------------------------------------------
#: The profiles as (history depth, reliability, durability). The QoSProfile objects
#: (``QOS_SENSOR`` ...) are built from rclpy on first use (module ``__getattr__``), so the pure
#: modules that only need the names and sizes here (the laws' N_PSI) do not import rclpy.
QOS_SPECS = {
    #: Sensor streams: best effort, small queue (accepts reliable and best-effort publishers,
    #: like rclpy's qos_profile_sensor_data but a queue deep enough for bursts of stamped data).
    'QOS_SENSOR': (20, 'BEST_EFFORT', 'VOLATILE'),
    #: Odometry (estimate; the controller's input): reliable, volatile.
    'QOS_ODOM': (20, 'RELIABLE', 'VOLATILE'),
    #: Ground truth (the sim's publisher, the operator's recorder): as QOS_ODOM but 4 s deep at
    #: 50 Hz, so that a recorder in another process that falls behind under CPU load loses no
    #: sample (the lockstep does not wait for it). Matches QOS_ODOM subscribers.
    'QOS_TRUTH': (200, 'RELIABLE', 'VOLATILE'),
    #: Commands (wrench, thruster commands, setpoints): reliable, volatile, so that
    #: `ros2 topic pub` with its defaults can drive them.
    'QOS_COMMAND': (20, 'RELIABLE', 'VOLATILE'),
    #: Latched state (DP mode, state, estimates): reliable, transient local, depth 1; a late
    #: subscriber gets the last value at once.
    'QOS_LATCHED': (1, 'RELIABLE', 'TRANSIENT_LOCAL'),
    #: Pilot streams (joy, dp/cmd_vel): best effort, so that reliable and best-effort
    #: publishers (the joy node, teleop tools, `ros2 topic pub`) all match; a lost sample is
    #: replaced by the next one and the stick timeout releases a stream that stops.
    'QOS_PILOT': (10, 'BEST_EFFORT', 'VOLATILE'),
    #: /clock as rclpy's time source subscribes to it.
    'QOS_CLOCK': (1, 'BEST_EFFORT', 'VOLATILE'),
    #: /diagnostics: reliable, volatile (as diagnostic_updater publishes).
    'QOS_DIAGNOSTICS': (10, 'RELIABLE', 'VOLATILE'),
    #: Services (every create_service and create_client of the suite, also the clients of the
    #: parameter services): reliable, volatile, like rclpy's services default, but a queue of
    #: 100 requests (server) and responses (client) instead of 10: a burst of up to 100
    #: unawaited calls is answered in full (rclpy's depth 10 answered 10 of 50 and left the
    #: rest waiting forever). More than 100 outstanding calls on one service (or one client)
    #: drop the oldest beyond that.
    'QOS_SERVICE': (100, 'RELIABLE', 'VOLATILE'),
    #: The recorder's raw subscriptions: this depth; reliability and durability are the ones
    #: the topic's publishers offer (reliable / transient local only if every publisher is,
    #: as rosbag2 adapts), so that it matches every publisher.
    'QOS_RECORD': (1000, 'RELIABLE', 'VOLATILE'),
}


def __getattr__(name):
    """``QOS_*``: the rclpy QoSProfile of QOS_SPECS, built once."""
    if name not in QOS_SPECS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    depth, rel, dur = QOS_SPECS[name]
    q = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=getattr(ReliabilityPolicy, rel),
        durability=getattr(DurabilityPolicy, dur),
    )
    globals()[name] = q
    return q
