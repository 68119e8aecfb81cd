"""docs/bridge.md lists every bridge parameter; the packaged configs are valid parameter sets."""

import os

import pytest
import yaml

from rov_bridge.bridge_node import param_specs
from rov_bridge.replay import flatten_params, load_bridge_transports

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = os.path.join(ROOT, 'ros2_ws', 'src', 'rov_bridge', 'config')


def test_every_parameter_is_documented():
    with open(os.path.join(ROOT, 'docs', 'bridge.md')) as f:
        doc = f.read()
    missing = [s.name for s in param_specs() if f'`{s.name}`' not in doc]
    assert not missing, f'docs/bridge.md does not list {missing}'


@pytest.mark.parametrize('name', ['bridge.yaml', 'bridge_fake.yaml'])
def test_packaged_configs_are_valid(name):
    with open(os.path.join(CONFIG, name)) as f:
        doc = yaml.safe_load(f)
    params = flatten_params(doc['/**/bridge']['ros__parameters'])
    specs = {s.name: s for s in param_specs()}
    unknown = sorted(set(params) - set(specs))
    assert not unknown, unknown
    for k, v in params.items():
        assert specs[k].check(v) is None, (k, v, specs[k].check(v))
    tr = load_bridge_transports(os.path.join(CONFIG, name))
    assert all(tr.values()), tr
