"""Test setup shared by every test: isolate DDS traffic. The packages are imported as installed
(the bootstrap installs ros2_ws/src/* into .venv in editable mode)."""

import os

import pytest

from rov_bringup import runs

# Each test session gets its own DDS domain on loopback, locked for the session on this host
# (rov_bringup.runs.DomainLock), so that no other session, script or launcher run shares it. A
# pytest-xdist worker (./scripts/test) is a session of its own: it inherits the domain its
# controller claimed, and claims its own.
_CLAIMED = 'ROV_TEST_SESSION_DOMAIN'  # the domain a session claimed, for its workers to see
_worker = os.environ.get('PYTEST_XDIST_WORKER')
if runs.DOMAIN_VAR not in os.environ or (
    _worker and os.environ.get(_CLAIMED) == os.environ[runs.DOMAIN_VAR]
):
    SESSION_DOMAIN = runs.claim_domain()
    os.environ[_CLAIMED] = os.environ[runs.DOMAIN_VAR]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

#: test modules that never run beside each other on two workers: the benches whose pty reconnect
#: could meet a pty of the other worker (pty numbers are reused)
SHARED_WORKER = {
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
