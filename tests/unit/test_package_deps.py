"""Every package.xml declares what its code really imports, and nothing it does not.

The imports of each package's Python modules are read with ``ast`` (also the ones inside
functions), and so are modules loaded by name (a string constant such as
``'rov_ekf.ekf_node'`` that names a module of a workspace package, as the launcher's node
table does); the standard library and imports guarded by ``except ImportError`` (optional
accelerators such as numba) are left out. Each imported top-level module maps to its ROS
package or rosdep key, and the set must equal the package's ``<exec_depend>`` entries.
"""

import ast
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
PACKAGES = sorted(d for d in os.listdir(SRC) if os.path.exists(os.path.join(SRC, d, 'package.xml')))

#: top-level Python module -> rosdep key (the ROS message packages and our own map to themselves)
ROSDEP = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'serial': 'python3-serial',
    'pynmea2': 'python3-nmea2',
    'crcmod': 'python3-crcmod',
    'filterpy': 'python3-filterpy',
    'matplotlib': 'python3-matplotlib',
    'aiohttp': 'python3-aiohttp',
    'foxglove': 'foxglove-sdk-pip',
    'mcap': 'python3-mcap',  # pip: mcap (requirements.txt), the MCAP writer of the recorder
    'tqdm': 'python3-tqdm',
    'selenium': 'python3-selenium',
    'optuna': 'optuna-pip',
    'distributed': 'dask-distributed-pip',
    'mcap_ros2': 'mcap-ros2-support-pip',
}


def _optional(node, parents) -> bool:
    """True if the import sits in a ``try`` whose handlers catch ImportError."""
    for p in parents:
        if isinstance(p, ast.Try):
            for h in p.handlers:
                names = []
                if isinstance(h.type, ast.Name):
                    names = [h.type.id]
                elif isinstance(h.type, ast.Tuple):
                    names = [e.id for e in h.type.elts if isinstance(e, ast.Name)]
                if 'ImportError' in names or 'ModuleNotFoundError' in names:
                    return True
    return False


def imported_modules(path: str):
    """Top-level modules imported by one file (absolute imports only)."""
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    found = set()

    def walk(node, parents):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and not _optional(node, parents):
            if isinstance(node, ast.Import):
                found.update(a.name.split('.')[0] for a in node.names)
            elif node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            head, _, rest = node.value.partition('.')
            if (
                head in PACKAGES
                and rest
                and os.path.exists(os.path.join(SRC, head, head, rest.replace('.', os.sep) + '.py'))
            ):
                found.add(head)
        for child in ast.iter_child_nodes(node):
            walk(child, parents + [node])

    walk(tree, [])
    return found


def used_keys(pkg: str):
    keys = set()
    for dirpath, _dirs, files in os.walk(os.path.join(SRC, pkg, pkg)):
        for f in files:
            if f.endswith('.py'):
                keys |= imported_modules(os.path.join(dirpath, f))
    keys = {m for m in keys if m not in sys.stdlib_module_names and m != pkg}
    return {ROSDEP.get(m, m) for m in keys}


def declared_keys(pkg: str):
    root = ET.parse(os.path.join(SRC, pkg, 'package.xml')).getroot()
    return {e.text.strip() for e in root.iter() if e.tag in ('exec_depend', 'depend')}


def test_every_package_is_checked():
    assert {
        'rov_msgs_py',
        'rov_sim',
        'rov_ekf',
        'rov_dp_controller',
        'rov_bridge',
        'rov_bringup',
    } <= set(PACKAGES)


def test_the_import_scan_sees_lazy_and_skips_optional_imports(tmp_path):
    f = tmp_path / 'm.py'
    f.write_text(
        'import os\n'
        'def f():\n    from rov_sim.dynamics import Plant\n'
        'try:\n    import numba\nexcept ImportError:\n    numba = None\n'
        'from . import sibling\n'
        "NODES = [('ekf', 'rov_ekf.ekf_node', 'EkfNode'), 'rov_ekf.not_a_module']\n"
    )
    assert imported_modules(str(f)) == {'os', 'rov_sim', 'rov_ekf'}
    f.write_text("x = 'rov_ekf.not_a_module'\n")
    assert imported_modules(str(f)) == set()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_declares_exactly_what_the_code_imports(pkg):
    used, declared = used_keys(pkg), declared_keys(pkg)
    assert not used - declared, f'{pkg} imports but does not declare: {sorted(used - declared)}'
    assert not declared - used, f'{pkg} declares but never imports: {sorted(declared - used)}'


def test_the_bridge_depends_on_neither_the_simulator_nor_the_controller():
    assert not {'rov_sim', 'rov_dp_controller', 'rov_bringup'} & declared_keys('rov_bridge')
    assert not {'rov_sim', 'rov_dp_controller', 'rov_bringup'} & used_keys('rov_bridge')
    # and at run time: loading the bridge node and every bridge module pulls in neither
    mods = [
        f'rov_bridge.{f[:-3]}'
        for f in os.listdir(os.path.join(SRC, 'rov_bridge', 'rov_bridge'))
        if f.endswith('.py') and f != '__init__.py'
    ]
    code = (
        'import importlib, sys\n'
        f'for m in {mods!r}: importlib.import_module(m)\n'
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rov_sim', 'rov_dp_controller', 'rov_bringup', 'rov_ekf'))\n"
        'print(bad); sys.exit(1 if bad else 0)\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


#: the pure algorithm and protocol modules: numpy / scipy / filterpy (and the stdlib) only
PURE_MODULES = [
    'rov_msgs_py.kinematics',
    'rov_msgs_py.vehicle',
    'rov_msgs_py.contract',
    'rov_msgs_py.command_source',
    'rov_msgs_py.instrumentation',
    'rov_msgs_py.throttle',
    'rov_msgs_py.paths',
    'rov_msgs_py.setpoint',
    'rov_msgs_py.values',
    'rov_msgs_py.site',
    'rov_msgs_py.joy',
    'rov_sim.dynamics',
    'rov_sim.plant6dof',
    'rov_sim.sensors',
    'rov_sim.faults',
    'rov_sim.core',
    'rov_sim.sim_params',
    'rov_ekf.ekf',
    'rov_ekf.core',
    'rov_ekf.ekf_params',
    'rov_ekf.layout',
    'rov_ekf.process',
    'rov_ekf.checks',
    'rov_ekf.history',
    'rov_ekf.lockout',
    'rov_ekf.stats',
    'rov_ekf.initial',
    'rov_ekf.rejections',
    'rov_dp_controller.laws',
    'rov_dp_controller.allocation',
    'rov_dp_controller.fault_heading',
    'rov_dp_controller.slew',
    'rov_dp_controller.projection',
    'rov_dp_controller.reference_model',
    'rov_dp_controller.controller_params',
    'rov_dp_controller.supervisor',
    'rov_dp_controller.allocator_core',
    'rov_dp_controller.guidance',
    'rov_dp_controller.guidance.profile',
    'rov_dp_controller.guidance.plan',
    'rov_dp_controller.guidance.survey',
    'rov_dp_controller.guidance.assisted',
    'rov_bridge.nmea',
    'rov_bridge.waterlinked',
    'rov_bridge.imc',
    'rov_bridge.pwm',
    'rov_bridge.bar30',
    'rov_bridge.frames',
    'rov_bridge.inputs',
    'rov_bridge.output',
    'rov_bridge.logfile',
    'rov_bridge.safety',
    'rov_bridge.transport',
    'rov_bridge.endpoints',
    'rov_bridge.core',
    'rov_bridge.bridge_params',
    'rov_bringup.mcap_record',
    'rov_bringup.mission',
    'rov_bringup.operator_core',
    'rov_bringup.headless',
]


def test_pure_modules_import_no_ros():
    code = (
        'import importlib, sys\n'
        f'for m in {PURE_MODULES!r}: importlib.import_module(m)\n'
        "ros = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'sensor_msgs', 'rcl_interfaces'))\n"
        'print(ros); sys.exit(1 if ros else 0)\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, 'a pure module pulls in ROS: ' + r.stdout + r.stderr
