"""Test setup: run the packages straight from the source tree, isolate DDS traffic."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
for pkg in sorted(os.listdir(SRC)):
    p = os.path.join(SRC, pkg)
    if os.path.isdir(p) and p not in sys.path:
        sys.path.insert(0, p)

# Each test session gets its own DDS domain on loopback so parallel runs never cross-talk.
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
