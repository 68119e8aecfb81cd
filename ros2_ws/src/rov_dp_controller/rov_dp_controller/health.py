"""The controller's and the allocator's health on /diagnostics (rov_msgs_py.health). Pure."""

from typing import Optional

from rov_msgs_py.health import ERROR, OK, WARN, Health, kv

#: the health message of a mode (others: 'DP in <mode>')
_MESSAGES = {'dp': 'DP holding', 'off': 'DP off', 'stale': 'stale'}


def controller_health(
    mode: str,
    enabled: bool,
    law: str,
    odom_age_s: Optional[float],
    odom_timeout_s: float,
    position_alarm: bool,
    position_alarm_reason: str,
    adaptation_held: bool,
    thruster_health: str,
    has_setpoint: bool,
) -> Health:
    """mode: a supervisor.MODES name; odom_age_s: node-clock age of the last good odometry (None:
    none yet); thruster_health: 'healthy' or the fault description."""
    h = Health(
        OK,
        _MESSAGES.get(mode, f'DP in {mode}'),
        kv(
            mode=mode,
            enabled=enabled,
            controller=law,
            odometry_age_s=-1.0 if odom_age_s is None else float(odom_age_s),
            position_alarm=position_alarm,
            adaptation_held=adaptation_held,
            thrusters=thruster_health,
        ),
    )
    if mode == 'stale':
        h.worse(ERROR, f'odometry older than {odom_timeout_s:g} s: no wrench (thrust zero)')
    elif enabled and odom_age_s is not None and odom_age_s > odom_timeout_s:
        h.worse(WARN, f'odometry {odom_age_s:.2f} s old')
    if position_alarm:
        h.worse(WARN, f'position alarm: {position_alarm_reason}')
    if adaptation_held:
        h.worse(WARN, 'adaptation held (velocity dead-reckoned)')
    if thruster_health != 'healthy':
        h.worse(WARN, f'thrusters degraded: {thruster_health}')
    if enabled and not has_setpoint:
        h.worse(ERROR, 'DP on without a setpoint')
    return h


def allocator_health(
    thrusters_enabled: bool,
    dp_enabled: bool,
    active: bool,
    wrench_age_s: Optional[float],
    watchdog_timeout_s: float,
    holds: int,
    thruster_health: str,
    max_abs_command: float,
) -> Health:
    """active: wrenches drive the thrusters; wrench_age_s: node-clock age of the last wrench
    (None: none yet); max_abs_command: the largest |u| of the last command."""
    h = Health(
        OK,
        'armed' if thrusters_enabled else 'disarmed (thrusters/enable false: zero thrust)',
        kv(
            thrusters_enabled=thrusters_enabled,
            dp_enabled=dp_enabled,
            wrench_active=active,
            wrench_age_s=-1.0 if wrench_age_s is None else float(wrench_age_s),
            held_frames=holds,
            thrusters=thruster_health,
            max_abs_command=float(max_abs_command),
        ),
    )
    if (
        dp_enabled
        and thrusters_enabled
        and (wrench_age_s is None or wrench_age_s > watchdog_timeout_s)
    ):
        h.worse(WARN, f'no wrench for {watchdog_timeout_s:g} s: watchdog, zero thrust')
    if thruster_health != 'healthy':
        h.worse(WARN, f're-allocating over the thrusters left: {thruster_health}')
    return h
