"""What every node imports, under one name: each piece lives in the module of its job.

=======================  ============================================================  =======
module                   names                                                         rclpy
=======================  ============================================================  =======
``params``               Param, CrossCheck, coerce, plain (the declarations)           no
``param_node``           ParamSet, ParamConfigError, descriptor (the rclpy glue)       yes
``command_source``       CommandSource, source_verdict, node_name_check,               no
                         resolve_node_name, UNRESOLVED_NODE_NAME
``lean_node``            LeanNode, HealthPublisher, create_sensor_publishers           yes
``lifecycle``            spin_node, shutdown_nodes, install_stop_handlers              yes
``instrumentation``      StampLog, CallbackTimes, STAMP_LOG_ENV, CALLBACK_TIMES_ENV    no
                         (benchmarks only, off unless their variable is set)
``throttle``             Throttle                                                      no
``paths``                find_config                                                   no
``cli_session``          cli_session (rovctl, bridgectl)                               yes
=======================  ============================================================  =======

New code may import from the module itself; these names stay importable from here.
"""

from rov_msgs_py.cli_session import cli_session
from rov_msgs_py.command_source import (
    UNRESOLVED_NODE_NAME,
    CommandSource,
    node_name_check,
    resolve_node_name,
    source_verdict,
)
from rov_msgs_py.instrumentation import (
    CALLBACK_TIMES_ENV,
    STAMP_LOG_ENV,
    CallbackTimes,
    StampLog,
)
from rov_msgs_py.lean_node import HealthPublisher, LeanNode, create_sensor_publishers
from rov_msgs_py.lifecycle import install_stop_handlers, shutdown_nodes, spin_node
from rov_msgs_py.param_node import ParamConfigError, ParamSet, descriptor
from rov_msgs_py.params import CrossCheck, Param, coerce, plain
from rov_msgs_py.paths import find_config
from rov_msgs_py.throttle import Throttle

__all__ = [
    'CALLBACK_TIMES_ENV',
    'STAMP_LOG_ENV',
    'UNRESOLVED_NODE_NAME',
    'CallbackTimes',
    'CommandSource',
    'CrossCheck',
    'HealthPublisher',
    'LeanNode',
    'Param',
    'ParamConfigError',
    'ParamSet',
    'StampLog',
    'Throttle',
    'cli_session',
    'coerce',
    'create_sensor_publishers',
    'descriptor',
    'find_config',
    'install_stop_handlers',
    'node_name_check',
    'plain',
    'resolve_node_name',
    'shutdown_nodes',
    'source_verdict',
    'spin_node',
]
