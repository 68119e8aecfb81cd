"""The bridge's parameters (declared by bridge_node's ParamSet, listed in docs/bridge.md,
checked by the launcher before a run: rov_bringup.config_check). Pure."""

from rov_bridge.frames import XY_AXES
from rov_bridge.inputs import ALL_INPUTS, DEPTH_FORMATS, DVL_FORMATS, SURFACE_BAND_M
from rov_bridge.output import PROTOCOLS
from rov_bridge.transport import parse_transport
from rov_msgs_py import contract as c
from rov_msgs_py.command_source import node_name_check
from rov_msgs_py.params import CrossCheck, Param

STAMP_SOURCES = ('arrival', 'device')


def _transport_check(v):
    try:
        parse_transport(v)
    except ValueError as e:
        return str(e)
    return None


def param_specs():
    """The bridge's parameters (docs/bridge.md lists them; the packaged configs use them)."""
    P = Param
    # fmt: off
    out = [
        P('watchdog_timeout_s', 0.4, 'commands older than this (steady clock) -> zero thrust; zero '
          'reaches the link within watchdog_timeout_s + 1/poll_rate_hz (< 0.5 s)',
          lo=0.05, hi=0.45, read_only=True),
        P('poll_rate_hz', 100.0, 'rate of the timer that drains the links, checks the watchdog '
          'and writes the thrusters (steady clock)', lo=20.0, hi=1000.0, read_only=True),
        P('keepalive_rate_hz', 10.0, 'the current thruster output (zeros while disarmed) is '
          'written at least this often (ESCs disarm without a signal)', lo=1.0, hi=100.0,
          read_only=True),
        P('max_output_rate_hz', 50.0, 'non-zero commands are written at most this often (link '
          'bandwidth: 6 IMC frames are 162 bytes); zeros are written at once', lo=1.0,
          hi=1000.0, read_only=True),
        P('arm_requires_edge', True, 'arm only on a thrusters/enabled false -> true seen by the '
          'bridge (a latched true at start-up does not arm)', read_only=True),
        P('disarm_on_link_loss', False, 'a thruster link loss also disarms (re-arm through '
          'thrusters/enable); false: zeros first after the link is back, then fresh commands',
          read_only=True),
        P('reconnect_min_s', 0.1, 'first reconnect delay of a lost link (s; doubles)', lo=0.01,
          hi=10.0, read_only=True),
        P('reconnect_max_s', 2.0, 'longest reconnect delay (s)', lo=0.05, hi=60.0,
          read_only=True),
        P('tcp_idle_timeout_s', 3.0, 'a TCP link with no data for this long is reconnected '
          '(0 = never)', lo=0.0, hi=600.0, read_only=True),
        P('max_clock_skew_s', 2.0, "stamp_source 'device': a device time further than this "
          'from the arrival time is not trusted (arrival time used, counted)', lo=0.01,
          hi=3600.0, read_only=True),
        P('water_density', c.SEAWATER_DENSITY, 'kg/m^3, depth <-> pressure; must equal the '
          "EKF's water_density (997 fresh, 1025-1029 salt)", lo=900.0, hi=1100.0,
          read_only=True),
        P('surface_pressure_pa', 101300.0, 'absolute pressure the depth sensor reads at the '
          'surface (bench calibration); readings are shifted to the contract atmosphere',
          lo=50000.0, hi=150000.0, read_only=True),
        P('record_file', '', 'append every received raw line to this log (rov_bridge.logfile '
          "format, for rov_bridge.replay); '' = off", read_only=True),
        P('command_source', c.COMMAND_SOURCE_DEFAULT, 'the only node whose thrusters/command '
          "reaches the thrusters (name in this namespace, or /ns/name); other publishers' "
          "commands are ignored, counted (diagnostics) and logged; '' = any publisher",
          read_only=True, validator=node_name_check),
        P('diagnostics_rate_hz', 1.0, '/diagnostics rate (steady clock)', lo=0.1, hi=10.0,
          read_only=True),
    ]
    stale = {'dvl': 1.0, 'usbl': 3.0, 'compass': 1.0, 'depth': 1.0, 'dvl_forward': 1.0}
    for name in ALL_INPUTS:
        out += [
            P(f'{name}.transport', '', f'{name} link: tcp://HOST:PORT, udp://HOST:PORT, a serial '
              "device path or pyserial URL; '' = not connected", read_only=True,
              validator=_transport_check),
            P(f'{name}.baud', 115200, f'{name} serial baud rate (8N1)', lo=300, hi=4000000,
              read_only=True),
            P(f'{name}.stale_s', stale[name], f'no {name} message for this long -> diagnostics '
              'WARN (stale)', lo=0.05, hi=600.0),
            P(f'{name}.latency_s', 0.0, f'{name}: known delay from measurement to arrival (s), '
              'subtracted from the arrival stamp', lo=0.0, hi=10.0, read_only=True),
        ]
    out += [
        P('dvl.format', 'json', 'json (TCP reports) | serial (wrz/wrp lines)',
          choices=DVL_FORMATS, read_only=True),
        P('dvl.stamp_source', 'arrival', "arrival | device (the report's time_of_validity)",
          choices=STAMP_SOURCES, read_only=True),
        P('dvl.mount_rpy_deg', [0.0, 0.0, 0.0], 'DVL frame -> body rotation roll, pitch, yaw '
          '(deg, ZYX)', length=3, lo=-360.0, hi=360.0, read_only=True),
        P('dvl.mount_xyz_m', [0.0, 0.0, 0.0], 'DVL position in the body frame (m, FRD from the '
          'CO), for the lever-arm correction', length=3, lo=-5.0, hi=5.0, read_only=True),
        P('dvl.lever_arm_correction', True, 'v_body = R v_dvl - omega x r with the yaw rate '
          'from the heading', read_only=True),
        P('dvl.min_sigma', 0.005, 'floor of the DVL velocity sigma (m/s)', lo=1e-4, hi=1.0,
          read_only=True),
        P('dvl.max_sigma', 0.5, 'a report with a larger sigma is rejected (m/s)', lo=1e-3,
          hi=10.0, read_only=True),
        P('dvl_forward.stamp_source', 'arrival', "forward DVL: arrival | device (the "
          "report's time_of_validity)", choices=STAMP_SOURCES, read_only=True),
        P('dvl_forward.min_range_m', 0.05, 'forward DVL: sensor_msgs/Range min_range (m)',
          lo=0.0, hi=10.0, read_only=True),
        P('dvl_forward.max_range_m', 50.0, 'forward DVL: max_range (m); a longer distance is '
          '+inf (REP 117)', lo=0.1, hi=1000.0, read_only=True),
        P('dvl_forward.field_of_view_deg', 2.2, 'forward DVL: Range field_of_view (deg)',
          lo=0.0, hi=90.0, read_only=True),
        P('usbl.stamp_source', 'arrival', 'arrival | device (the sentence time, UTC of day)',
          choices=STAMP_SOURCES, read_only=True),
        P('usbl.transponder', '', "accept fixes of this transponder code only ('' = any)",
          read_only=True),
        P('usbl.accept_filters', 'MF', 'fix types accepted: M measured, F filtered, P predicted',
          read_only=True),
        P('usbl.transceiver_ned', [0.0, 0.0, 0.0], 'transceiver position in map_ned (m)',
          length=3, lo=-10000.0, hi=10000.0, read_only=True),
        P('usbl.transceiver_yaw_deg', 0.0, 'heading of the transceiver frame x axis (deg from '
          'north; 0 for north-up fixes)', lo=-360.0, hi=360.0, read_only=True),
        P('usbl.xy_axes', 'north_east', 'how the fix X, Y map to the transceiver frame',
          choices=XY_AXES, read_only=True),
        P('usbl.depth_relative', False, 'the fix depth is relative to the transceiver (else '
          'below the surface)', read_only=True),
        P('usbl.transponder_xyz_m', [0.0, 0.0, 0.0], 'transponder position on the vehicle '
          '(m, body FRD from the CO)', length=3, lo=-5.0, hi=5.0, read_only=True),
        P('usbl.sigma_h', 0.15, 'horizontal sigma when the fix has no expected accuracy (m)',
          lo=0.001, hi=100.0, read_only=True),
        P('usbl.min_sigma_h', 0.05, 'floor of the horizontal sigma (m)', lo=0.001, hi=100.0,
          read_only=True),
        P('usbl.sigma_v', 0.3, 'vertical sigma (m)', lo=0.001, hi=100.0, read_only=True),
        P('usbl.require_checksum', True, "reject $PSIMSSB without '*hh' (the checksum is "
          'optional in the Kongsberg format)', read_only=True),
        P('compass.declination_deg', 0.0, 'magnetic declination (deg, east positive) for HDG',
          lo=-180.0, hi=180.0, read_only=True),
        P('compass.use_sentence_variation', True, "HDG: use the sentence's variation field when "
          'present (else always declination_deg)', read_only=True),
        P('compass.mount_yaw_deg', 0.0, 'compass forward axis yaw from the body x axis (deg)',
          lo=-360.0, hi=360.0, read_only=True),
        P('compass.sigma_deg', 0.5, 'heading sigma (deg)', lo=0.01, hi=45.0, read_only=True),
        P('depth.format', 'dpt', 'dpt (NMEA depth) | xdr (NMEA pressure) | bar30 ($PBAR30 raw)',
          choices=DEPTH_FORMATS, read_only=True),
        P('depth.xdr_name', '', "XDR transducer name of the pressure ('' = the first P)",
          read_only=True),
        P('depth.sensor_z_m', 0.0, 'depth sensor z in the body frame (m below the CO)',
          lo=-5.0, hi=5.0, read_only=True),
        P('depth.sigma_m', 0.02, 'depth sigma (m)', lo=0.0001, hi=10.0, read_only=True),
        P('depth.surface_band_m', SURFACE_BAND_M, 'a depth reading up to this far above the '
          'surface (m; sensor offset, waves) is published with its value, not clamped; '
          'higher is rejected (counted, last_error)', lo=0.0, hi=5.0, read_only=True),
        P('depth.bar30_prom', [34982, 36352, 20328, 22354, 26646, 26146],
          'Bar30 PROM C1..C6 (or C0..C6 with the CRC-4) of the sensor; default: the datasheet '
          'example', lo=0, hi=65535, read_only=True),
        P('thrusters.transport', '', "thruster link (serial device, pyserial URL or tcp://); "
          "'' = no output", read_only=True, validator=_transport_check),
        P('thrusters.baud', 115200, 'thruster link baud rate (8N1)', lo=300, hi=4000000,
          read_only=True),
        P('thrusters.reconnect_max_s', 0.25, 'longest reconnect delay of the thruster link (s): '
          'zeros reach the thrusters at most this long after the link is back', lo=0.01,
          hi=10.0, read_only=True),
        P('thrusters.protocol', 'imc', 'imc (SetThrusterActuation frames) | pwm ($PROVPWM '
          'microseconds lines)', choices=PROTOCOLS, read_only=True),
        P('thrusters.ids', list(range(c.N_THRUSTERS)), 'IMC thruster id of thruster_1..6',
          length=c.N_THRUSTERS, lo=0, hi=255, read_only=True),
        P('thrusters.direction', [1.0] * c.N_THRUSTERS, '+1 / -1 per thruster (reversed '
          'propeller)', length=c.N_THRUSTERS, lo=-1.0, hi=1.0, read_only=True),
        P('thrusters.imc_src', 0x4001, 'IMC source system id of the topside', lo=0, hi=0xFFFF,
          read_only=True),
        P('thrusters.imc_src_ent', 0xFF, 'IMC source entity', lo=0, hi=0xFF, read_only=True),
        P('thrusters.imc_dst', 0xFFFF, 'IMC destination system id (0xFFFF = broadcast)', lo=0,
          hi=0xFFFF, read_only=True),
        P('thrusters.imc_dst_ent', 0xFF, 'IMC destination entity', lo=0, hi=0xFF,
          read_only=True),
    ]
    # fmt: on
    return out


def _dvl_sigma_check(v):
    if v['dvl.min_sigma'] >= v['dvl.max_sigma']:
        return (
            f'dvl.min_sigma {v["dvl.min_sigma"]} must be below dvl.max_sigma '
            f'{v["dvl.max_sigma"]} (every report would be rejected)'
        )
    return None


#: checks over several parameters (all read-only: applied to the configured values at start-up)
CROSS_CHECKS = [CrossCheck(('dvl.min_sigma', 'dvl.max_sigma'), _dvl_sigma_check)]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return param_specs(), CROSS_CHECKS
