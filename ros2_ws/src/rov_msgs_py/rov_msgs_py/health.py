"""A node's health as it goes out on /diagnostics. Pure (no ROS types).

Every node of the suite publishes one ``diagnostic_msgs/DiagnosticStatus`` named
``<namespace>/<node>`` (hardware_id ``rov``) on ``/diagnostics`` once a second of its clock
(``lean_node.HealthPublisher``; ``convert.health_to_status`` makes the message), so that a
standard aggregator or rqt_robot_monitor sees the whole vehicle. The per-node functions that
decide level and message from the node's state are pure too (``rov_dp_controller.health``,
``rov_sim.health``); the EKF's status is built by its core (``rov_ekf.core.EkfCore.diagnostics``).
"""

from dataclasses import dataclass, field
from typing import Dict

#: diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR, STALE = 0, 1, 2, 3
#: seconds of the node's clock between two statuses
PERIOD_S = 1.0


@dataclass
class Health:
    level: int = OK
    message: str = 'ok'
    values: Dict[str, str] = field(default_factory=dict)

    def worse(self, level: int, message: str) -> 'Health':
        """Raise the level to ``level`` with ``message`` if it is worse than the current one;
        a second problem of the same level is appended to the message."""
        if level > self.level:
            self.level, self.message = level, message
        elif level == self.level and level > OK:
            self.message += f'; {message}'
        return self


def kv(**values) -> Dict[str, str]:
    """Key/values as diagnostics carry them: strings; floats with 4 significant digits."""
    out = {}
    for k, v in values.items():
        if isinstance(v, bool):
            out[k] = str(v)
        elif isinstance(v, float):
            out[k] = f'{v:.4g}'
        else:
            out[k] = str(v)
    return out
