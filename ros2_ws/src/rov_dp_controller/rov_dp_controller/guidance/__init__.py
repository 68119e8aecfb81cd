"""Guidance (pure): the references the DP law tracks in the pilot and mission modes of
supervisor.DpSupervisor.

- plan.py: go-to and path references (along-path, leg by leg, speed and acceleration limits),
  with the path progress (leg, along-track, cross-track, time to go);
- survey.py: survey patterns (lawnmower, transects) -> the waypoints of a path; the net
  sector (azimuth x depth rows) for net following;
- net_follow.py: the net_follow mode's reference from the net-relative estimate, the keep-out;
- assisted.py: assisted flying, a body-frame velocity reference per axis from a stick, a
  released axis captured at its braking stop point;
- profile.py: the smooth speed profiles they use.
"""

from rov_dp_controller.guidance.assisted import AssistedReference
from rov_dp_controller.guidance.net_follow import (
    KeepOut,
    NetFollowConfig,
    NetFollower,
    NetPlane,
)
from rov_dp_controller.guidance.net_follow import config_from_params as net_config_from_params
from rov_dp_controller.guidance.net_follow import usable as net_usable
from rov_dp_controller.guidance.plan import HEADINGS, Limits, Plan, goto_plan, path_plan
from rov_dp_controller.guidance.survey import (
    PATTERNS,
    NetRow,
    NetSector,
    Survey,
    lawnmower,
    net_sector,
    transects,
)

__all__ = [
    'AssistedReference',
    'HEADINGS',
    'KeepOut',
    'NetFollowConfig',
    'NetFollower',
    'NetPlane',
    'Limits',
    'NetRow',
    'NetSector',
    'PATTERNS',
    'Plan',
    'Survey',
    'goto_plan',
    'lawnmower',
    'net_config_from_params',
    'net_sector',
    'net_usable',
    'path_plan',
    'transects',
]
