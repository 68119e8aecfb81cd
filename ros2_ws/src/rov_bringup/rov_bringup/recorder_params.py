"""The recorder node's parameters (recorder_node.py), declared with their ranges; pure."""

from rov_msgs_py.params import Param

SPECS = [
    Param('output', '', "MCAP file ('' = rov_<date>_<time>.mcap)", read_only=True),
    Param(
        'compression',
        'zstd',
        'chunk compression',
        choices=('zstd', 'lz4', 'none'),
        read_only=True,
    ),
    Param(
        'queue_size',
        20000,
        'messages waiting for the writer thread; beyond: dropped, counted',
        lo=1,
        hi=10_000_000,
        read_only=True,
    ),
    Param(
        'chunk_size',
        1 << 20,
        'MCAP chunk size (bytes)',
        lo=1024,
        hi=1 << 30,
        read_only=True,
    ),
    Param(
        'include_rosout',
        True,
        "record /rosout (rcl_interfaces/msg/Log: every node's log records)",
        read_only=True,
    ),
    Param(
        'log_time',
        'auto',
        'log time: clock (the /clock at receipt: sim time), receive (system '
        'receive time, as rosbag2), auto (clock with use_sim_time, else receive)',
        choices=('auto', 'clock', 'receive'),
        read_only=True,
    ),
    Param(
        'poll_period_s',
        0.25,
        'wall s between two takes of the subscriptions by the taker thread',
        lo=0.001,
        hi=1.0,
        read_only=True,
    ),
    Param(
        'discovery_period_s',
        1.0,
        'wall s between topic discoveries',
        lo=0.05,
        hi=60.0,
        read_only=True,
    ),
    Param(
        'diagnostics_period_s',
        1.0,
        'wall s between the recorder diagnostics',
        lo=0.1,
        hi=60.0,
        read_only=True,
    ),
]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, []
