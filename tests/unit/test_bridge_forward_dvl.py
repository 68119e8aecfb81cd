"""A forward-mounted Water Linked A50 through the bridge without ROS (issue 28,
rov_bridge.forward_dvl): the genuine samples of ../shared/protocol-samples (the protocol page's
json v3.1 velocity report with its four transducers; the beams of reports captured on a real
A50) mapped to the four beam ranges (REP 117: +inf for no echo, nan for an invalid beam), the
velocity and covariance passed on, water tracking and transducer-less reports rejected; the
core routes it on its own link and shows it in the diagnostics only when configured; the
estimator's plane fit on the genuine ranges agrees with the A50's own altitude."""

import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from rov_bridge import ParseError
from rov_bridge.core import BridgeCore
from rov_bridge.forward_dvl import ForwardDvlDecoder, beam_ranges
from rov_bridge.inputs import Rejected
from rov_ekf.net_relative import NetRelativeEstimator, NetRelativeParams
from rov_msgs_py.dvl_forward import geometry

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLES = os.path.join(os.path.dirname(ROOT), 'shared', 'protocol-samples')
DOCS = os.path.join(SAMPLES, 'waterlinked_docs_dvl_protocol.txt')
CAPTURED = os.path.join(SAMPLES, 'mr_dvl_captured_tcp_json_v1.txt')
V33 = os.path.join(SAMPLES, 'waterlinked_docs_json_v3_3_and_serial_2_8.txt')


def _sample(path, sid):
    """The text of sample ``sid`` (the lines after its ## sample / ## expect header)."""
    text = open(path, encoding='utf-8').read()
    block = text.split(f'## sample {sid} ')[1].split('\n## sample')[0]
    return '\n'.join(ln for ln in block.splitlines()[1:] if not ln.startswith('## '))


needs_samples = pytest.mark.skipif(not os.path.isdir(SAMPLES), reason='no ../shared samples')


@needs_samples
def test_the_protocol_pages_report():
    m = ForwardDvlDecoder().decode(_sample(DOCS, 'json_velocity_v3_1'))
    # the four transducers' distances, by id, all beam_valid
    assert m.ranges.tolist() == [
        0.5568000078201294,
        0.5663999915122986,
        0.537600040435791,
        0.5472000241279602,
    ]
    assert m.velocity.tolist() == [
        -3.713480691658333e-05,
        5.703703573090024e-05,
        2.4990416932269e-05,
    ]
    assert m.cov[0, 0] == 2.4471841442164077e-08 and m.cov[2, 2] == 1.5971971523143225e-09
    assert m.device_time == pytest.approx(1638191471.563017)


@needs_samples
def test_the_fit_on_the_genuine_ranges_agrees_with_the_a50_altitude():
    # the unit looked down at the bottom (altitude 0.4950 m in the report): the plane fitted to
    # its four genuine ranges from the sensor's origin lies 0.509 m away, within 2 cm
    m = ForwardDvlDecoder().decode(_sample(DOCS, 'json_velocity_v3_1'))
    est = NetRelativeEstimator(NetRelativeParams(geometry=geometry({'position': [0, 0, 0]})))
    (d, rel, cov, rms, n), _ = est.fit(m.ranges)
    assert n == 4 and abs(d - 0.4949815273284912) < 0.02 and rms < 0.01


@needs_samples
def test_water_tracking_and_legacy_reports():
    v33 = [
        ln for ln in open(V33, encoding='utf-8') if '"velocity_water"' in ln and 'transducers' in ln
    ]
    assert v33
    with pytest.raises(Rejected, match='water-tracking'):
        ForwardDvlDecoder().decode(v33[0])
    # the captured json_v1 lines (no type) are not a protocol the parser takes ...
    lines = [ln for ln in open(CAPTURED, encoding='utf-8') if ln.startswith('{')]
    with pytest.raises(ParseError):
        ForwardDvlDecoder().decode(lines[0])
    # ... but their genuine beams show the mapping: no echo (-1, invalid) is +inf, a distance
    # the unit marked invalid is nan, valid distances pass
    first = json.loads(lines[0])['transducers']
    r = beam_ranges(first, 50.0)
    assert np.isnan(r[:3]).all() and r[3] == math.inf
    valid = json.loads(lines[1])['transducers']
    assert all(e['beam_valid'] for e in valid)
    assert beam_ranges(valid, 50.0).tolist() == [e['distance'] for e in valid]
    assert beam_ranges(valid, 1.95).tolist()[:2] == [valid[0]['distance'], math.inf]


def test_beam_ranges_by_hand():
    tr = [
        {'id': 2, 'distance': 3.0, 'beam_valid': True},
        {'id': 0, 'distance': -1.0, 'beam_valid': False},
        {'id': 7, 'distance': 1.0, 'beam_valid': True},  # no such beam
        {'id': 1, 'beam_valid': True},  # its distance dropped by the parser (not finite)
    ]
    r = beam_ranges(tr, 50.0)
    assert r[0] == math.inf and math.isnan(r[1]) and r[2] == 3.0 and math.isnan(r[3])


def _report(valid=True, status=0, tr=True):
    d = dict(
        time=1.0,
        vx=0.1,
        vy=0.0,
        vz=0.2,
        fom=0.001,
        altitude=1.0,
        velocity_valid=valid,
        status=status,
        type='velocity',
        covariance=[[1e-6, 0, 0], [0, 1e-6, 0], [0, 0, 1e-6]],
    )
    if tr:
        d['transducers'] = [
            dict(id=i, velocity=0.0, distance=1.0 + i, rssi=-30.0, nsd=-90.0, beam_valid=True)
            for i in range(4)
        ]
    return json.dumps(d)


def test_invalid_velocity_keeps_the_ranges():
    m = ForwardDvlDecoder().decode(_report(valid=False))
    assert m.ranges.tolist() == [1.0, 2.0, 3.0, 4.0] and m.velocity is None and m.cov is None
    assert ForwardDvlDecoder().decode(_report(status=1)).velocity is None
    with pytest.raises(Rejected, match='without transducers'):
        ForwardDvlDecoder().decode(_report(tr=False))
    with pytest.raises(ValueError):
        ForwardDvlDecoder(0.0)


def _params(**over):
    from rov_bridge.bridge_params import param_specs

    p = {
        s.name: (list(s.default) if isinstance(s.default, tuple) else s.default)
        for s in param_specs()
    }
    p.update(over)
    return p


#: the command-source guard's state the diagnostics read (as test_bridge_core's)
SRC = SimpleNamespace(
    expected='/rov/thrust_allocator', rejected=0, last_rejected='', last_rejected_t=None, foreign=()
)


def test_the_core_routes_its_own_link():
    core = BridgeCore(
        _params(
            **{
                'dvl_forward.transport': 'tcp://192.168.2.96:16171',
                'dvl.transport': 'tcp://192.168.2.95:16171',
            }
        ),
        0.0,
    )
    assert core.link_inputs == {
        'tcp://192.168.2.95:16171': ['dvl'],
        'tcp://192.168.2.96:16171': ['dvl_forward'],
    }
    out = []
    logs = core.on_line('tcp://192.168.2.96:16171', _report(), 10.0, 10.0, 10 * 10**9, out.append)
    assert logs == [] and len(out) == 1
    s = out[0]
    assert s.name == 'dvl_forward' and s.stamp_ns == 10 * 10**9
    assert s.value.tolist() == [1.0, 2.0, 3.0, 4.0] and s.sigma.tolist() == [0.1, 0.0, 0.2]
    names = [st.name for st in core.diagnostics(11.0, {}, SRC)[:-1]]
    assert names[-1] == 'bridge/dvl_forward'
    # not configured: not in the diagnostics (a bridge without it is unchanged)
    core = BridgeCore(_params(), 0.0)
    assert 'bridge/dvl_forward' not in [st.name for st in core.diagnostics(1.0, {}, SRC)[:-1]]
