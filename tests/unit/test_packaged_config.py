"""Every packaged configuration passes its nodes' own declarations, and the launcher's check
says what is wrong with a bad one in one line.

What a run gives each node, as ``scripts/launch.py`` composes it (``suite.run_overrides``:
the scenario's overrides, the plant-dependent extras, the options), on top of the packages'
YAML files, and with each packaged or tuned parameter file (the packages' config/, the tuned
gains under docs/results/tuned) as ``--params``, is checked against each node's
``param_schema()`` (the lists its ParamSet declares). A new bound that a scenario's value falls
outside (the max_wrench 1e6 of paper-4.2-pe against the bound 1e5) fails here, not silently in
a run on the default."""

import glob
import os

import pytest
import yaml

from rov_bringup import config_check, mission, suite
from rov_bringup.launch_bridge import NODES as BRIDGE_NODES
from rov_dp_controller.laws import law_names
from rov_msgs_py import params as pm
from rov_sim.plants import PLANTS

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
GAIN_FILES = sorted(glob.glob(os.path.join(SRC, 'rov_dp_controller', 'config', 'gains_*.yaml')))
TUNED = sorted(glob.glob(os.path.join(ROOT, 'docs', 'results', 'tuned', '*.yaml')))
EKF_FILES = sorted(glob.glob(os.path.join(SRC, 'rov_ekf', 'config', 'ekf_*.yaml')))
BRIDGE_CONFIGS = sorted(glob.glob(os.path.join(SRC, 'rov_bridge', 'config', '*.yaml')))


def _problems(scenario, user_files=(), **kw):
    per_node = suite.run_overrides(mission.get_scenario(scenario), **kw)
    return suite.check_parameters(per_node, list(user_files), label=scenario)


@pytest.mark.parametrize('plant', PLANTS)
@pytest.mark.parametrize('scenario', sorted(mission.SCENARIOS))
def test_every_scenario_on_every_plant(scenario, plant):
    assert _problems(scenario, plant=plant) == []
    assert _problems(scenario, plant=plant, multiprocess=True, thruster_health=True) == []
    assert _problems(scenario, plant=plant, faults=['thruster_dead:3@60']) == []


@pytest.mark.parametrize('law', law_names())
@pytest.mark.parametrize('scenario', sorted(mission.SCENARIOS))
def test_every_law_in_every_scenario(scenario, law):
    assert _problems(scenario, controller=law) == []


@pytest.mark.parametrize(
    'path', GAIN_FILES + TUNED + EKF_FILES, ids=lambda p: os.path.relpath(p, ROOT)
)
def test_every_packaged_and_tuned_parameter_file(path):
    for scenario in sorted(mission.SCENARIOS):
        assert _problems(scenario, [path]) == []


@pytest.mark.parametrize('path', BRIDGE_CONFIGS, ids=os.path.basename)
def test_every_bridge_config(path):
    names = [n for n, _, _ in BRIDGE_NODES]
    files = suite.config_files() + [path]
    assert config_check.check_run(files, names, user_files=[path]) == []


def test_the_files_found():
    """The globs above are not empty (a moved folder must not make the tests vacuous)."""
    assert GAIN_FILES and TUNED and EKF_FILES and BRIDGE_CONFIGS


def test_the_pe_scenario_keeps_its_unconstrained_actuators():
    """paper-4.2-pe runs unconstrained as in the paper: its clip is the largest the
    controller accepts, not the default 800 N it would saturate at."""
    from rov_dp_controller.controller_params import MAX_WRENCH_MAX

    p = mission.get_scenario('paper-4.2-pe').params
    assert p['dp_controller']['max_wrench'] == [MAX_WRENCH_MAX] * 4
    assert p['thrust_allocator']['max_wrench'] == [MAX_WRENCH_MAX] * 4
    assert p['thrust_allocator']['slew_rate'] >= 1000.0


# ---------------------------------------------------------------------------------------------
# what the launcher says of a bad file
# ---------------------------------------------------------------------------------------------
def _user_file(tmp_path, text):
    p = tmp_path / 'mine.yaml'
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    'text, expected',
    [
        (
            '/**/dp_controller:\n  ros__parameters:\n    max_wrench: [1.0e6, 1e6, 1.0e6, 1.0e6]\n',
            r'mine.yaml: /rov/dp_controller: max_wrench = \[1000000.0.*above the maximum 100000',
        ),
        ('/**/dp_controller:\n  ros__parameters:\n    K1: [0.5, 0.5\n', r'mine.yaml: YAML syntax'),
        (
            '/**/dp_controller:\n  ros__parameters:\n    K1: "fast"\n',
            r"K1 must be a list, got 'fast'",
        ),
        (
            '/**/dp_controller:\n  ros__parameters:\n    K11: [1.0, 1.0, 1.0, 1.0]\n',
            r'/\*\*/dp_controller: unknown parameter K11',
        ),
        (
            '/**/dp_controler:\n  ros__parameters:\n    K1: [1.0, 1.0, 1.0, 1.0]\n',
            r'/\*\*/dp_controler: names no node of this run',
        ),
        ('dp_controller:\n  ros__parameters:\n    K1: [1.0, 1.0, 1.0, 1.0]\n', r'names no node'),
        (
            '/**:\n  ros__parameters:\n    noise: loud\n',
            r'/rov/sim: noise = .loud.: noise must be one of',
        ),
        ('/**/sim:\n  ros__parameters:\n    dt: 0.015\n', r'frame_period_s 0.02 is not a whole'),
    ],
)
def test_one_line_per_problem(tmp_path, text, expected):
    import re

    path = _user_file(tmp_path, text)
    lines = _problems('station-keeping', [path])
    assert len(lines) == 1, lines
    assert re.search(expected, lines[0]), lines[0]
    assert '\n' not in lines[0]


def test_integer_lists_are_accepted_as_doubles(tmp_path):
    """K1: [1, 1, 1, 10] and the mixed [0.5, 0.5, 1, 10] (which rcl itself refuses to parse)
    pass the check, and the copy the launcher hands to rcl holds the doubles."""
    text = (
        '/**/dp_controller:\n  ros__parameters:\n    K1: [1, 1, 1, 10]\n'
        '    K2: [30, 30, 90.0, 1]\n    engage_brake_s: 3\n'
        '/**/sim:\n  ros__parameters:\n    seed: 7\n'
    )
    path = _user_file(tmp_path, text)
    assert _problems('station-keeping', [path]) == []
    names = suite.run_node_names()
    (copy,) = config_check.normalized_copies([path], names)
    try:
        with open(copy) as f:
            doc = yaml.safe_load(f)
        ctl = doc['/**/dp_controller']['ros__parameters']
        assert ctl['K1'] == [1.0, 1.0, 1.0, 10.0] and all(type(v) is float for v in ctl['K1'])
        assert type(ctl['K2'][0]) is float and type(ctl['engage_brake_s']) is float
        assert type(doc['/**/sim']['ros__parameters']['seed']) is int  # an integer stays one
    finally:
        config_check.remove([copy])


def test_params_file_reading_as_rcl():
    """Nested namespaces, nested parameter names, relative node names made absolute."""
    import tempfile

    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write('rov:\n  ekf:\n    ros__parameters:\n      usbl:\n        gate: 20.0\n')
        f.write('/**:\n  ros__parameters:\n    use_sim_time: true\n')
    try:
        entries = pm.read_params_file(f.name)
    finally:
        os.unlink(f.name)
    assert entries == [('/rov/ekf', {'usbl.gate': 20.0}), ('/**', {'use_sim_time': True})]
    assert pm.matches('/**/sim', '/rov/sim') and pm.matches('/**', '/rov/sim')
    assert pm.matches('/rov/*', '/rov/sim') and not pm.matches('/*', '/rov/sim')
    assert not pm.matches('/sim', '/rov/sim') and pm.matches('/**/s*m', '/a/b/sim')
