"""The simulator's health on /diagnostics (rov_msgs_py.health). Pure."""

from rov_msgs_py.health import OK, WARN, Health, kv


def sim_health(
    started: bool,
    paused: bool,
    sim_time_s: float,
    frames: int,
    lockstep_timeouts: int,
    rejected_commands: int,
    foreign_commands: int,
    stale_steps: int,
    faults: int,
    plant: str,
) -> Health:
    h = Health(
        OK,
        'paused' if paused else ('running' if started else 'waiting for the graph'),
        kv(
            plant=plant,
            sim_time_s=float(sim_time_s),
            frames=frames,
            lockstep_timeouts=lockstep_timeouts,
            rejected_commands=rejected_commands,
            foreign_commands=foreign_commands,
            stale_command_steps=stale_steps,
            faults_configured=faults,
        ),
    )
    if faults:
        h.worse(WARN, f'{faults} fault(s) injected')
    return h
