"""The thrust allocator's parameters (declared by allocator_node's ParamSet, checked by the
launcher before a run: rov_bringup.config_check). Pure."""

from rov_dp_controller.allocation import ALLOCATORS
from rov_msgs_py.params import Param


def allocator_specs():
    """The Param list, in declaration order."""
    # fmt: off
    return [
        Param('vehicle_file', '', "vehicle description YAML ('' = rov_msgs_py default)",
              read_only=True),
        Param('allocator', 'bounded-lsq', 'allocation strategy: bounded-lsq = exact prioritized '
              'bounded least squares within each thruster\'s limits; pseudo-inverse = min-norm '
              'with one common scale on saturation', choices=tuple(ALLOCATORS), read_only=True),
        Param('dof_priority', [2, 2, 1, 1], 'bounded-lsq priority level of [X, Y, Z, N] '
              '(1 = met first; the next level only within what keeps the previous ones)',
              length=4, lo=1, hi=4, read_only=True),
        Param('degraded_dof_priority', [1, 1, 1, 1], 'priority level of [X, Y, Z, N] while '
              'thrusters/health reports a fault. Default one level: a demand the thrusters left '
              'cannot meet is met in the least-squares sense over position and heading, so the '
              "controller's fault heading (dp_controller fault_heading) steers the turn into a "
              'heading the thrusters left can hold (without it the vehicle weathervanes to the '
              'edge of such a sector). [1, 1, 1, 2] = position before heading: the yaw gives way '
              'entirely, the vehicle overshoots the sector and keeps swinging',
              length=4, lo=1, hi=4, read_only=True),
        Param('dof_weights', [1.0, 1.0, 1.0, 1.0], 'bounded-lsq error weights of [X, Y, Z, N] '
              'inside a priority level', length=4, lo=1e-6, hi=1e6, read_only=True),
        Param('thrust_curve', 'linear', "normalized command <-> thrust: linear through each "
              "thruster's forward / reverse limit, or vehicle (the vehicle file's thrust curve "
              "tables, else its 6-DOF thruster model)", choices=('linear', 'vehicle'),
              read_only=True),
        Param('thrusters_enabled_at_start', True, 'state of the thrusters/enable gate at start '
              '(false: zero thrust until thrusters/enable true)', read_only=True),
        Param('thruster_lag_model', False, 'model the first-order thruster lag of the vehicle '
              "file's six_dof section in the achieved wrench (true on the 6-DOF plant)",
              read_only=True),
        Param('slew_rate', 1.5, 'slew limit on the normalized command (1/s), Appendix A',
              lo=0.01, hi=1000.0),
        Param('watchdog_timeout_s', 0.4, 'no wrench for this long -> zero thrust (0.4 s: zero '
              'within 0.42 s of the last wrench at the 50 Hz tick, as the bridge watchdog)',
              lo=0.01, hi=10.0),
        Param('max_wrench', [2000.0, 2000.0, 2000.0, 1000.0],
              'a wrench with any |component| above this is absurd -> zero', length=4, lo=0.0),
        Param('output_rate', 100.0, 'idle / watchdog timer rate (Hz)', lo=1.0, hi=1000.0,
              read_only=True),
    ]
    # fmt: on
