"""Test setup shared by every test: isolate DDS traffic. The packages are imported as installed
(the bootstrap installs ros2_ws/src/* into .venv in editable mode)."""

import os

from rov_bringup import runs

# Each test session gets its own DDS domain on loopback, locked for the session on this host
# (rov_bringup.runs.DomainLock), so that no other session, script or launcher run shares it
if runs.DOMAIN_VAR not in os.environ:
    SESSION_DOMAIN = runs.claim_domain()
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
