"""The launcher's check of a run's parameters, before any node starts.

Every value that the run's parameter files give its nodes (the packages' YAML files, the
scenario's overrides, the plant-dependent extras, the operator's ``--params`` and
``--bridge-config`` files) is checked against each node's own declarations
(``param_schema()`` of its module: the same ``Param`` and ``CrossCheck`` lists its ParamSet
declares), with ``rov_msgs_py.params.check_files``. A problem is one line naming the file, the
node, the key and why; the launcher prints it and exits 2, so that no node runs on a value that
was asked for and refused (the nodes refuse it again themselves: ``node_utils.ParamSet``).
"""

import importlib
import os
import tempfile
from typing import Dict, List, Sequence

import yaml

from rov_msgs_py import contract as c
from rov_msgs_py import params as pm

#: node name -> the module whose param_schema() declares its parameters
SCHEMA_MODULES = {
    c.NODE_SIM: 'rov_sim.sim_node',
    c.NODE_EKF: 'rov_ekf.ekf_node',
    c.NODE_CONTROLLER: 'rov_dp_controller.controller_node',
    c.NODE_ALLOCATOR: 'rov_dp_controller.allocator_node',
    c.NODE_OPERATOR: 'rov_bringup.operator_node',
    c.NODE_RECORDER: 'rov_bringup.recorder_node',
    c.NODE_COVERAGE: 'rov_bringup.coverage_live',
    'bridge': 'rov_bridge.bridge_node',
}


def schemas(names: Sequence[str], namespace: str = c.DEFAULT_NAMESPACE) -> Dict[str, tuple]:
    """{fully qualified name: (specs, cross checks)} of the named nodes."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    out = {}
    for name in names:
        mod = importlib.import_module(SCHEMA_MODULES[name])
        out[f'{ns}/{name}'] = mod.param_schema()
    return out


def check_run(
    files: Sequence[str],
    names: Sequence[str],
    namespace: str = c.DEFAULT_NAMESPACE,
    user_files: Sequence[str] = (),
) -> List[str]:
    """The problems of a run's parameter ``files`` (in load order) for its nodes ``names``
    (``user_files``: those the operator wrote, where a key naming no node is a mistake too).
    [] = every node would start on exactly what was asked for."""
    return pm.check_files(list(files), schemas(names, namespace), user_files=list(user_files))


def normalized_copies(
    user_files: Sequence[str], names: Sequence[str], namespace: str = c.DEFAULT_NAMESPACE
) -> List[str]:
    """Temporary copies of the operator's (already checked) parameter files with every value
    in its declared type: integers where doubles are declared become doubles, so that a list
    like [0.5, 0.5, 1, 10], which rcl refuses to parse, loads as the doubles it means. The
    caller removes them (``remove``)."""
    nodes = schemas(names, namespace)
    out = []
    for path in user_files:
        doc = pm.normalized(pm.read_params_file(path), nodes)
        f = tempfile.NamedTemporaryFile(
            'w', prefix='rov_params_', suffix='_' + os.path.basename(path), delete=False
        )
        yaml.safe_dump(doc, f)
        f.close()
        out.append(f.name)
    return out


def remove(paths: Sequence[str]):
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass
