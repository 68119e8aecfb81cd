"""The replay tool feeds a recorded log to a running bridge as if the devices were live.

tests/data/bridge_sample.log holds the genuine samples of docs/device-protocols.md (checksums
recomputed), lines built with correct checksums and corrupted variants. `python -m
rov_bridge.replay` serves it on the transports of the bridge config (the DVL on a pty symlinked
at the configured serial path, NMEA on the configured UDP port); the bridge node publishes the
valid ones with the documented values and counts the others, and keeps running.
"""

import math
import os
import socket
import subprocess
import sys

import numpy as np
import pytest
import yaml

from rov_bringup.launch_bridge import NODES, BridgeSuite
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LOG = os.path.join(ROOT, 'tests', 'data', 'bridge_sample.log')


def _free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def replayed(tmp_path, bench_kit):
    udp = f'udp://127.0.0.1:{_free_udp_port()}'
    dvl_path = str(tmp_path / 'dvl_serial')
    cfg = tmp_path / 'bridge_replay.yaml'
    cfg.write_text(
        yaml.safe_dump(
            {
                '/**/bridge': {
                    'ros__parameters': {
                        'dvl': {'transport': dvl_path, 'format': 'serial'},
                        'usbl': {'transport': udp},
                        'compass': {'transport': udp},
                        'depth': {'transport': udp, 'format': 'dpt'},
                        'reconnect_min_s': 0.05,
                        'reconnect_max_s': 0.1,
                        'record_file': str(tmp_path / 'rec.log'),
                    }
                }
            }
        )
    )
    s = BridgeSuite(str(cfg), skip_nodes=[n for n, _, _ in NODES if n != 'bridge'])
    probe = bench_kit.Probe(s.executor)
    p = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'rov_bridge.replay',
            LOG,
            '--config',
            str(cfg),
            '--speed',
            '2',
            '--delay',
            '1.0',
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        s.spin_until(lambda: p.poll() is not None, 30.0)
        s.spin_for(0.5)
        out = p.communicate(timeout=10)[0]
        assert p.returncode == 0, out
        yield s, probe, out, tmp_path
    finally:
        if p.poll() is None:
            p.kill()
        probe.close()
        s.close()


def test_replay_publishes_the_documented_values_and_counts_the_bad(replayed):
    s, probe, out, tmp_path = replayed
    assert '14 lines sent' in out, out
    sen = probe.sensors
    # compass: HEHDT 4.0, GPHDT 274.07, SDHDG 229.8 magnetic + 1.3 E variation; the HCHDT with
    # the circulated wrong checksum is rejected
    psi = [cv.compass_from_msg(m)[1] for m in sen[c.TOPIC_COMPASS]]
    np.testing.assert_allclose(np.degrees(psi), [4.0, 274.07 - 360.0, 231.1 - 360.0], atol=1e-9)
    # depth: DPT 5.000 and 5.100 (the NaN one rejected), as the pressure the EKF inverts
    depth = [cv.pressure_from_msg(m)[1] for m in sen[c.TOPIC_PRESSURE]]
    np.testing.assert_allclose(depth, [5.0, 5.1], atol=1e-9)
    # DVL (serial wrz): the built status-0 report; the genuine sample has status 1 -> rejected
    assert len(sen[c.TOPIC_DVL]) == 1
    _, v, R = cv.dvl_from_msg(sen[c.TOPIC_DVL][0])
    np.testing.assert_allclose(v, [0.12, -0.4, 0.02])
    np.testing.assert_allclose(np.diag(R), [0.005**2, 0.005**2, 0.005**2])  # min_sigma
    # USBL: the M44 fix (x north, y east, depth), sigma = its expected accuracy 0.072 m; the
    # M17 fix carries error code NRy -> rejected
    assert len(sen[c.TOPIC_USBL]) == 1
    _, pos, R = cv.usbl_from_msg(sen[c.TOPIC_USBL][0])
    np.testing.assert_allclose(pos, [-61.3, 39.017, 34.026])
    assert math.sqrt(R[0, 0]) == pytest.approx(0.072)
    st = {
        x.name: {kv.key: kv.value for kv in x.values}
        for x in s.nodes['bridge'].diagnostic_statuses()
    }
    counts = {
        k: (st[f'bridge/{k}']['parse_errors'], st[f'bridge/{k}']['rejected'])
        for k in ('dvl', 'usbl', 'compass', 'depth')
    }
    assert counts == {
        'dvl': ('1', '1'),
        'usbl': ('0', '1'),
        'compass': ('1', '0'),
        'depth': ('1', '0'),
    }, counts
    assert (
        'truncated' in st['bridge/dvl']['last_error']
        or 'checksum' in st['bridge/dvl']['last_error']
    )


def test_the_bridge_records_what_it_received(replayed):
    s, _, _, tmp_path = replayed
    s.nodes['bridge']._on_diagnostics()  # flush
    from rov_bridge.logfile import read_log

    with open(tmp_path / 'rec.log') as f:
        recs = list(read_log(f))
    with open(LOG) as f:
        orig = list(read_log(f))
    # every line came back, in order per channel (the NMEA inputs share one UDP link: they
    # are recorded under its first input, usbl)
    assert len(recs) == len(orig)
    assert [r.payload for r in recs if r.channel == 'dvl'] == [
        r.payload for r in orig if r.channel == 'dvl'
    ]
    assert sorted(r.payload for r in recs if r.channel == 'usbl') == sorted(
        r.payload for r in orig if r.channel != 'dvl'
    )
