"""rov_msgs_py's node helpers after the split of node_utils: every name is still importable from
node_utils (the nodes import them there), and the benchmark instrumentation works without ROS."""

import json
import subprocess
import sys
from types import SimpleNamespace

from rov_msgs_py.instrumentation import CALLBACK_TIMES_ENV, CallbackTimes

NAMES = (
    'CALLBACK_TIMES_ENV STAMP_LOG_ENV UNRESOLVED_NODE_NAME CallbackTimes CommandSource CrossCheck '
    'HealthPublisher LeanNode Param ParamConfigError ParamSet StampLog Throttle cli_session '
    'coerce create_sensor_publishers descriptor find_config install_stop_handlers '
    'node_name_check plain resolve_node_name shutdown_nodes source_verdict spin_node'
).split()


def test_node_utils_reexports_every_name():
    from rov_msgs_py import node_utils

    assert sorted(node_utils.__all__) == sorted(NAMES)
    missing = [n for n in NAMES if not hasattr(node_utils, n)]
    assert not missing, missing


def test_the_pure_helpers_import_no_ros():
    code = (
        'import sys\n'
        'import rov_msgs_py.command_source, rov_msgs_py.instrumentation\n'
        'import rov_msgs_py.throttle, rov_msgs_py.paths\n'
        "sys.exit(any(m.split('.')[0] in ('rclpy', 'rcl_interfaces') for m in sys.modules))\n"
    )
    assert subprocess.run([sys.executable, '-c', code], timeout=120).returncode == 0


def test_callback_times_are_off_without_the_variable(monkeypatch):
    monkeypatch.delenv(CALLBACK_TIMES_ENV, raising=False)
    assert CallbackTimes.from_env() is None
    monkeypatch.setenv(CALLBACK_TIMES_ENV, '/tmp/x')
    assert CallbackTimes.from_env().directory == '/tmp/x'


def test_callback_times_record_each_call_and_stop_with_the_node(tmp_path):
    node = SimpleNamespace(_destroyed=False)
    timing = CallbackTimes(str(tmp_path))

    def _on_cmd(x):
        return x + 1

    a = timing.wrap(_on_cmd, 'thrusters/command', node)
    b = timing.wrap(_on_cmd, 'thrusters/command', node)  # a second one of the same name
    assert a(1) == 2 and a(2) == 3 and b(0) == 1
    node._destroyed = True
    assert a(5) is None  # a destroyed node's callback does not run
    timing.dump('sim')
    got = json.loads((tmp_path / 'sim.json').read_text())
    assert list(got) == ['thrusters/command _on_cmd', "thrusters/command _on_cmd'"]
    assert (
        len(got['thrusters/command _on_cmd']) == 2 and len(got["thrusters/command _on_cmd'"]) == 1
    )
    assert all(isinstance(t, int) and t >= 0 for t in got['thrusters/command _on_cmd'])
    CallbackTimes(str(tmp_path)).dump('empty')
    assert not (tmp_path / 'empty.json').exists()
