"""Test setup shared by every test: isolate DDS traffic. The packages are imported as installed
(the bootstrap installs ros2_ws/src/* into .venv in editable mode)."""

import os

# Each test session gets its own DDS domain on loopback so parallel runs never cross-talk.
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
