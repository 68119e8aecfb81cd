"""Test setup shared by every test: isolate DDS traffic. The packages are imported as installed
(the bootstrap installs ros2_ws/src/* into .venv in editable mode)."""

import os

import pytest

# Each test session gets its own DDS domain on loopback so parallel runs never cross-talk. A
# pytest-xdist worker (./scripts/test) inherits the controller's environment: the workers of one
# session take consecutive domains in 1-39, where no test's own launch domain lies.
_worker = os.environ.get('PYTEST_XDIST_WORKER')  # gw0, gw1, ...
if _worker and os.environ.get('ROV_TEST_DOMAIN_FROM_PID'):
    _n = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
    os.environ['ROS_DOMAIN_ID'] = str(1 + (os.getppid() * _n + int(_worker[2:])) % 39)
elif 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
    os.environ['ROV_TEST_DOMAIN_FROM_PID'] = '1'
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

#: test modules that never run beside each other on two workers: launcher runs whose DDS domains
#: come from overlapping pid schemes, and benches whose pty reconnect could meet a pty of the other
#: worker (pty numbers are reused)
SHARED_WORKER = {
    'launch-domains': ('test_launcher.py', 'test_node_loss.py', 'test_sros2_support.py'),
    'pty': (
        'test_bridge_e2e.py',
        'test_bridge_first_dive.py',
        'test_bridge_replay.py',
        'test_bridge_watchdog.py',
        'test_recording.py',
        'test_bridge_transport.py',
    ),
}


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """``--dist loadfile`` (./scripts/test): a module's tests on one worker, in collection order,
    and the modules of a SHARED_WORKER group as one unit (xdist's own loadgroup reads markers
    through a node attribute pytest 9 no longer has)."""
    if config.getvalue('dist') != 'loadfile':
        return None
    from xdist.scheduler import LoadScopeScheduling

    group = {m: g for g, mods in SHARED_WORKER.items() for m in mods}

    class Scheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid):
            module = nodeid.split('::', 1)[0]
            return group.get(os.path.basename(module), module)

    return Scheduling(config, log)
