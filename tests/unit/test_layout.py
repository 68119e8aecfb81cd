"""The structure issue 25 must show, read from the tree: thin node modules (at most 350 lines
each), at most 4000 lines of Python in scripts/, one module that starts the launcher and one that
assigns ROS_DOMAIN_ID (rov_bringup.runs; the must-show allows two)."""

import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
NODE_MODULES = (
    'controller_node.py',
    'ekf_node.py',
    'sim_node.py',
    'allocator_node.py',
    'bridge_node.py',
    'operator_node.py',
)
NODE_MAX_LINES = 350
SCRIPTS_MAX_PYTHON_LINES = 4000
RUNS = 'ros2_ws/src/rov_bringup/rov_bringup/runs.py'
#: compares runs.command's command line with the launcher's, starts nothing
RUNS_TEST = 'tests/unit/test_runs.py'


def _lines(path) -> int:
    with open(path, 'rb') as f:
        return f.read().count(b'\n')


def _walk(top):
    for d, dirs, files in os.walk(top):
        dirs[:] = [x for x in dirs if x not in ('build', 'install', '__pycache__', '.venv')]
        for f in files:
            yield os.path.join(d, f)


def _is_python(path) -> bool:
    """A .py file, or an executable script without an extension whose #! line names python."""
    if path.endswith('.py'):
        return True
    if os.path.splitext(path)[1]:
        return False
    with open(path, 'rb') as f:
        first = f.readline()
    return first.startswith(b'#!') and b'python' in first


def scripts_python_lines() -> dict:
    return {
        os.path.relpath(p, ROOT): _lines(p)
        for p in _walk(os.path.join(ROOT, 'scripts'))
        if _is_python(p)
    }


def test_every_node_module_is_thin():
    found = {}
    for p in _walk(SRC):
        name = os.path.basename(p)
        if name in NODE_MODULES:
            found.setdefault(name, []).append(os.path.relpath(p, ROOT))
    assert sorted(found) == sorted(NODE_MODULES), found  # each module exists ...
    assert all(len(v) == 1 for v in found.values()), found  # ... once
    sizes = {v[0]: _lines(os.path.join(ROOT, v[0])) for v in found.values()}
    big = {k: n for k, n in sizes.items() if n > NODE_MAX_LINES}
    assert not big, f'node modules over {NODE_MAX_LINES} lines: {big}'


def test_scripts_hold_at_most_4000_lines_of_python():
    sizes = scripts_python_lines()
    assert 'scripts/launch.py' in sizes and 'scripts/faults.py' in sizes
    total = sum(sizes.values())
    top = sorted(sizes.items(), key=lambda kv: -kv[1])[:5]
    assert total <= SCRIPTS_MAX_PYTHON_LINES, f'{total} lines of Python in scripts/; most: {top}'


def test_the_python_scripts_are_counted_with_or_without_an_extension(tmp_path):
    (tmp_path / 'a.py').write_text('x = 1\n')
    (tmp_path / 'tool').write_text('#!/usr/bin/env python3\nprint(1)\n')
    (tmp_path / 'run').write_text('#!/usr/bin/env bash\nexec true\n')
    (tmp_path / 'b.sh').write_text('# sourced: python is named here\n')
    got = {p.name for p in tmp_path.iterdir() if _is_python(str(p))}
    assert got == {'a.py', 'tool'}


#: what assigns ROS_DOMAIN_ID in Python (environ[...] = , dict(..., ROS_DOMAIN_ID=...),
#: setdefault), in a shell script (export or a command's prefix), and what starts the launcher
#: (its module or its script as a command)
ASSIGNS = re.compile(
    r"""\[\s*(['"]ROS_DOMAIN_ID['"]|DOMAIN_VAR)\s*\]\s*=(?!=)"""
    r"""|ROS_DOMAIN_ID\s*=\s*str|setdefault\(\s*['"]ROS_DOMAIN_ID"""
)
SHELL_ASSIGNS = re.compile(r'(^|[\s;&|(])(export\s+)?ROS_DOMAIN_ID=', re.M)
STARTS = re.compile(r"""['"]-m['"]\s*,\s*['"]rov_bringup\.launcher['"]|['"]launch\.py['"]\)""")


def _code_files():
    """(path relative to ROOT, is Python) of the code under scripts/, tests/, ros2_ws/, .ci/."""
    for top in ('scripts', 'tests', 'ros2_ws', '.ci'):
        for p in _walk(os.path.join(ROOT, top)):
            if _is_python(p):
                yield os.path.relpath(p, ROOT), True
            elif p.endswith('.sh') or not os.path.splitext(p)[1]:
                with open(p, 'rb') as f:
                    if f.read(2) == b'#!' or p.endswith('.sh'):
                        yield os.path.relpath(p, ROOT), False


def test_one_module_starts_the_launcher_and_assigns_the_domain():
    assigns, starts = set(), set()
    this = os.path.relpath(__file__, ROOT)
    for rel, python in _code_files():
        if rel == this:
            continue
        with open(os.path.join(ROOT, rel), errors='replace') as f:
            text = f.read()
        if (ASSIGNS if python else SHELL_ASSIGNS).search(text):
            assigns.add(rel)
        if python and STARTS.search(text):
            starts.add(rel)
    assert assigns == {RUNS}, assigns
    assert starts - {RUNS_TEST} == {RUNS}, starts


def test_the_patterns_see_what_they_look_for():
    assert ASSIGNS.search("os.environ['ROS_DOMAIN_ID'] = '3'")
    assert ASSIGNS.search('env = dict(os.environ, ROS_DOMAIN_ID=str(d))')
    assert ASSIGNS.search("env.setdefault('ROS_DOMAIN_ID', '7')")
    assert not ASSIGNS.search("if os.environ['ROS_DOMAIN_ID'] == '3':")
    assert SHELL_ASSIGNS.search('export ROS_DOMAIN_ID=5\n')
    assert SHELL_ASSIGNS.search('ROS_DOMAIN_ID=5 ./scripts/run\n')
    assert not SHELL_ASSIGNS.search('echo "$ROS_DOMAIN_ID"\n')
    assert STARTS.search("cmd = [sys.executable, '-m', 'rov_bringup.launcher']")
    assert STARTS.search("os.path.join(ROOT, 'scripts', 'launch.py')")
