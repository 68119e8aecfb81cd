"""The packages are real ament_python packages: `colcon build` installs them, and the installed
entry points run like `ros2 run rov_sim sim_node` and `ros2 run rov_bringup launch` would,
finding their config via the ament index."""

import glob
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from rov_bringup import runs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COLCON = os.path.join(os.path.dirname(sys.executable), 'colcon')
ENTRY_POINTS = {
    'rov_sim': ['sim_node'],
    'rov_ekf': ['ekf_node'],
    'rov_dp_controller': ['controller_node', 'allocator_node'],
    'rov_bridge': ['bridge_node', 'bridge_replay'],
    'rov_bringup': ['operator_node', 'rovctl', 'bridgectl', 'fake_rov', 'launch', 'coverage_node'],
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
        assert glob.glob(str(install / pkg / 'share' / pkg / 'config' / '*.yaml')), pkg
        for ep in ENTRY_POINTS.get(pkg, []):
            assert (install / pkg / 'lib' / pkg / ep).exists(), (pkg, ep)


def _installed_env(install, packages) -> dict:
    """The variables of a sourced install: its packages first on the ament index and on the
    Python path (ahead of the source tree's editable install)."""
    prefixes = [str(install / p) for p in packages]
    return dict(
        AMENT_PREFIX_PATH=os.pathsep.join(prefixes + [os.environ.get('AMENT_PREFIX_PATH', '')]),
        PYTHONPATH=os.pathsep.join(
            glob.glob(str(install / '*' / 'lib' / 'python3*' / 'site-packages'))
        ),
    )


def test_installed_sim_node_runs_like_ros2_run(install, tmp_path):
    exe = str(install / 'rov_sim' / 'lib' / 'rov_sim' / 'sim_node')
    cmd = [sys.executable, exe, '--ros-args', '-p', "wait_for_nodes:=['']",
           '-p', 'wait_for_graph_s:=0.5', '-p', 'lockstep:=false']  # fmt: skip
    pkgs = ('rov_msgs_py', 'rov_sim', 'rov_ekf', 'rov_dp_controller')
    with runs.DomainLock() as lock:
        env = runs.domain_env(lock.domain, **_installed_env(install, pkgs))
        p = subprocess.Popen(
            cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        time.sleep(4.0)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=20)
    assert p.returncode == 0, err[-3000:]
    # the vehicle file came from the installed share directory, found through the ament index
    assert os.path.join('share', 'rov_msgs_py', 'config', 'argus_mini.yaml') in err
    assert str(install) in err
    assert 'stopped at t =' in err


def test_installed_launcher_runs_the_suite(install, tmp_path):
    """lib/rov_bringup/launch of the install (what `ros2 run rov_bringup launch` starts), from a
    directory outside the repository: a short run with its report, every package and config
    file from the install."""
    env = _installed_env(install, list(ENTRY_POINTS) + ['rov_msgs_py'])
    rep = tmp_path / 'r.json'
    exe = str(install / 'rov_bringup' / 'lib' / 'rov_bringup' / 'launch')
    probe = (
        'import rov_bringup.launcher as m, rov_bringup.suite as s; print(m.__file__); '
        'print(*s.config_files())'
    )
    where = subprocess.run(
        [sys.executable, '-c', probe], env=dict(os.environ, **env), capture_output=True, text=True
    )
    assert where.returncode == 0, where.stderr[-2000:]
    assert all(str(install) in line for line in where.stdout.split()), where.stdout
    spec = runs.RunSpec(['--duration', '3', '--speed', '0', '--quiet'], report=str(rep),
                        launcher=exe, env=env, cwd=str(tmp_path), timeout_s=180)  # fmt: skip
    p = runs.run(spec, capture=True)
    assert p.rc == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert p.report['scenario'] == 'station-keeping'
    assert p.report['sim_time_s'] == pytest.approx(3.0, abs=0.05)
