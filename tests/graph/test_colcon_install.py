"""The packages are real ament_python packages: `colcon build` installs them, and the installed
entry point runs like `ros2 run rov_sim sim_node` would, finding its config via the ament index."""

import glob
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COLCON = os.path.join(os.path.dirname(sys.executable), 'colcon')
ENTRY_POINTS = {
    'rov_sim': ['sim_node'],
    'rov_ekf': ['ekf_node'],
    'rov_dp_controller': ['controller_node', 'allocator_node'],
    'rov_bridge': ['bridge_node', 'bridge_replay'],
    'rov_bringup': ['operator_node', 'rovctl', 'bridgectl', 'fake_rov'],
}


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    if not os.path.exists(COLCON):
        pytest.fail('colcon is not installed in this environment (requirements.txt pins it)')
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(
        os.path.join(ROOT, 'ros2_ws', 'src'),
        ws / 'src',
        ignore=shutil.ignore_patterns('__pycache__', '*.egg-info', 'build'),
    )
    p = subprocess.run(
        [COLCON, 'build', '--base-paths', 'src'],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return ws / 'install'


def test_packages_install_entry_points_and_config(install):
    for pkg in ('rov_msgs_py', *ENTRY_POINTS):  # rov_msgs_py: the one without entry points
        assert (
            install / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg
        ).exists()
        assert (install / pkg / 'share' / pkg / 'package.xml').exists()
        if pkg != 'rov_bringup':  # the one package without a config/
            assert glob.glob(str(install / pkg / 'share' / pkg / 'config' / '*.yaml')), pkg
        for ep in ENTRY_POINTS.get(pkg, []):
            assert (install / pkg / 'lib' / pkg / ep).exists(), (pkg, ep)


def test_installed_sim_node_runs_like_ros2_run(install, tmp_path):
    env = dict(os.environ)
    prefixes = [
        str(install / p) for p in ('rov_msgs_py', 'rov_sim', 'rov_ekf', 'rov_dp_controller')
    ]
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(prefixes + [env.get('AMENT_PREFIX_PATH', '')])
    env['PYTHONPATH'] = os.pathsep.join(
        glob.glob(str(install / '*' / 'lib' / 'python3*' / 'site-packages'))
    )
    env['ROS_DOMAIN_ID'] = str(230 + os.getpid() % 2)
    exe = str(install / 'rov_sim' / 'lib' / 'rov_sim' / 'sim_node')
    p = subprocess.Popen(
        [
            sys.executable,
            exe,
            '--ros-args',
            '-p',
            "wait_for_nodes:=['']",
            '-p',
            'wait_for_graph_s:=0.5',
            '-p',
            'lockstep:=false',
        ],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=20)
    assert p.returncode == 0, err[-3000:]
    # the vehicle file came from the installed share directory, found through the ament index
    assert os.path.join('share', 'rov_msgs_py', 'config', 'argus_mini.yaml') in err
    assert str(install) in err
    assert 'stopped at t =' in err
