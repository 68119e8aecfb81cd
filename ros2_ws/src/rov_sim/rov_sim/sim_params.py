"""The simulator's parameters (declared by sim_node's ParamSet, checked by the launcher before
a run: rov_bringup.config_check, read by SimCore). Pure."""

from rov_msgs_py import contract as c
from rov_msgs_py.params import CrossCheck, Param, node_name_check
from rov_msgs_py.paths import find_config
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE
from rov_sim.faults import FORMAT as FAULT_FORMAT
from rov_sim.faults import check_faults
from rov_sim.plants import PLANTS
from rov_sim.sensors import PROFILES

NS = 1_000_000_000


def _dt_check(v):
    ns = int(round(float(v) * NS))
    if abs(ns - float(v) * NS) > 1.0:
        return f'dt {v} s is not a whole number of nanoseconds'
    return None


# fmt: off
SPECS = [
    Param('dt', 0.01, 'RK4 integration step (s, sim time)', lo=0.001, hi=0.05,
          read_only=True, validator=_dt_check),
    Param('frame_period_s', 0.02,
          'lockstep frame: /clock step and ack period (s, a whole multiple of dt); the other '
          'nodes run their timers at this period', lo=0.001, hi=0.1, read_only=True,
          validator=_dt_check),
    Param('lockstep', True, 'advance only after a thruster command stamped >= the frame time'),
    Param('lockstep_timeout_s', 0.25, 'wall seconds to wait for the ack before stepping anyway',
          lo=0.001, hi=60.0),
    Param('lockstep_first_timeout_s', 5.0, 'wall seconds to wait for the first ack of the run '
          "(the graph's first callbacks, each node's first publish, take longer than a frame "
          'on a loaded machine: waiting for them is start-up, not a lockstep failure)',
          lo=0.001, hi=60.0),
    Param('speed', 1.0, 'sim seconds per wall second (0 = as fast as the graph allows)',
          lo=0.0, hi=1000.0),
    Param('plant', 'paper4dof', 'plant model: paper4dof (paper eqs. 1-2) | 6dof (Fossen, '
          'thruster dynamics, current velocity)', choices=PLANTS, read_only=True),
    Param('noise', 'field', 'sensor noise profile', choices=PROFILES, read_only=True),
    Param('seed', 1, 'random seed of the sensor noise', lo=0, hi=2**31 - 1, read_only=True),
    Param('initial_pose', [0.0, 0.0, 5.0, 0.0], 'initial pose [N, E, D (m), yaw_deg]',
          length=4, read_only=True),
    Param('current_force_ned', [50.0, 50.0, 0.0, 0.0],
          'constant current force in NED [X_N, X_E, Z, N] (N, N m); settable at run time',
          length=4, lo=-1000.0, hi=1000.0),
    Param('current_from_force', True,
          '6dof: current velocity = the one that loads the vehicle like current_force_ned '
          '(so force events work on both plants); false = current_velocity_ned', read_only=True),
    Param('current_velocity_ned', [0.15, 0.15, 0.0],
          '6dof: mean NED current velocity (m/s) when current_from_force is false',
          length=3, lo=-5.0, hi=5.0),
    Param('current_turn_rate_deg_s', 0.0,
          'slowly turning current: the mean current (the force on paper4dof, the velocity on '
          '6dof) turns about the down axis at this rate (deg/s, positive = clockwise seen from '
          'above), from its configured direction at t = 0; 0 = constant direction',
          lo=-10.0, hi=10.0),
    Param('current_gm_sigma', 0.02, '6dof: std of the Gauss-Markov current variation (m/s, '
          'horizontal)', lo=0.0, hi=2.0, read_only=True),
    Param('current_gm_tau_s', 300.0, '6dof: correlation time of the current variation (s)',
          lo=1.0, hi=1.0e6, read_only=True),
    Param('tether_force_ned', [0.0, 0.0, 0.0], '6dof: mean tether force in NED (N) at the '
          "vehicle file's tether point", length=3, lo=-1000.0, hi=1000.0),
    Param('tether_gm_sigma_n', 0.0, '6dof: std of the Gauss-Markov tether force variation (N, '
          'horizontal)', lo=0.0, hi=500.0, read_only=True),
    Param('tether_gm_tau_s', 120.0, '6dof: correlation time of the tether force variation (s)',
          lo=1.0, hi=1.0e6, read_only=True),
    Param('thruster_dynamics', True, '6dof: thruster lag, deadband and thrust curve of the '
          'vehicle file (false = ideal linear thrusters)', read_only=True),
    Param('usbl_transceiver_ned', [0.0, 0.0, 0.0], 'topside USBL transceiver position (m, NED); '
          'the USBL noise grows with the slant range to it', length=3, read_only=True),
    Param('vehicle_file', '', 'vehicle description YAML ("" = rov_msgs_py argus_mini.yaml)',
          read_only=True),
    Param('command_timeout_s', 0.4, 'sim seconds after which a thruster command is stale (zero); '
          'as the bridge watchdog: a dead allocator leaves zero thrust within 0.42 s',
          lo=0.0, hi=60.0),
    Param('publish_applied_thrust', False, 'publish thrusters/applied: the commands the plant '
          'integrated in each frame (after timeouts and faults), for fault drills and plots'),
    Param('wait_for_graph_s', 10.0,
          'wall seconds to wait for a thrusters/command publisher before the first frame',
          lo=0.0, hi=600.0, read_only=True),
    Param('wait_for_nodes', ['ekf', 'dp_controller', 'thrust_allocator'],
          'nodes (in this namespace) that must be up before frame 0; [""] = none'),
    Param('paused', False, 'hold the simulation (sim time stops; the launcher starts the run '
          'paused and releases it once the operator is connected)'),
    Param('publish_clock', True, 'publish /clock (the sim owns time)', read_only=True),
    Param('faults', [''], f'fault injection (rov_sim/faults.py): spec strings {FAULT_FORMAT}, '
          'e.g. thruster_dead:3@20, thruster_stuck:2=0.5@20, thruster_efficiency:1=0.5@20, '
          'usbl_lost@30+20, usbl_multipath=5@30+10, dvl_lost@30+10, compass_step=10@30, '
          'depth_stuck@30, clock_offset:usbl=0.5@30, transport_loss:dvl=20@0 (sim seconds; no '
          "+DURATION = to the end); [''] = none", validator=check_faults),
    Param('publish_thruster_health', False, 'publish the truth thrusters/health (latched) '
          'whenever a thruster fault starts or ends: the fault is flagged to the allocator'),
    Param('dvl_forward', False, 'simulate the net cage and the forward DVL of the vehicle '
          "file's dvl_forward section (issue 28; also on when that section says enabled: true): "
          'sensors/dvl_forward/range_0..3 and twist, ground_truth/net; false = none of it runs',
          read_only=True),
    Param('site_file', '', "the site's cage the net is built on ('' = rov_msgs_py "
          'config/site.yaml)', read_only=True),
    Param('net_file', '', "the net's sim-only shape and deformation ('' = rov_sim "
          'config/net.yaml; rov_sim/net.py)', read_only=True),
    Param('net_contact_clearance_m', 0.5, 'a net contact: the body origin comes nearer the net '
          'than this (m; counted once per entry)', lo=0.0, hi=5.0, read_only=True),
    Param('command_source', c.COMMAND_SOURCE_DEFAULT,
          'the only node whose thrusters/command the plant applies (name in this namespace, or '
          "/ns/name); other publishers are ignored, counted and logged; '' = any publisher",
          read_only=True, validator=node_name_check),
]
# fmt: on


def _frame_check(v):
    dt_ns, frame_ns = int(round(v['dt'] * NS)), int(round(v['frame_period_s'] * NS))
    if frame_ns < dt_ns or frame_ns % dt_ns:
        return f'frame_period_s {v["frame_period_s"]} is not a whole multiple of dt {v["dt"]}'
    return None


CROSS_CHECKS = [CrossCheck(('dt', 'frame_period_s'), _frame_check)]


def default_config() -> dict:
    """name -> default value of every parameter (what SimCore takes when nothing is set)."""
    return {
        s.name: list(s.default) if isinstance(s.default, (list, tuple)) else s.default
        for s in SPECS
    }


def vehicle_path(p: str) -> str:
    """The vehicle file of the ``vehicle_file`` parameter ('' = the packaged argus_mini.yaml,
    from the source tree or the install)."""
    if p:
        return p
    try:
        return find_config('rov_msgs_py', 'argus_mini.yaml')
    except FileNotFoundError:
        return DEFAULT_VEHICLE_FILE
