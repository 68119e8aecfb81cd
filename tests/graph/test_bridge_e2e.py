"""End to end through the hardware bridge, no hardware: the suite holds DP on a fake ROV.

The world is the simulator's plant and sensor models (rov_sim, `field` noise, 50/50 N current)
advanced in real time on a thread (rov_bringup.fake_rov.FakeRov). It speaks the device
protocols on real transports: Water Linked DVL JSON on a loopback TCP server, Kongsberg
$PSIMSSB USBL fixes as UDP datagrams, magnetic heading (HDG) and XDR pressure multiplexed on a
pty "serial" line, and it reads IMC SetThrusterActuation frames from the pty the bridge writes
to, decodes them and applies them to the plant through the vehicle's thrust mapping. The bridge,
EKF, controller and allocator run in this process on system time (no /clock, no lockstep). The
mountings are deliberately non-trivial (tests/graph/conftest.py MOUNTING), so DP only holds if the
bridge applies them all.

Bound: the measured N-E error over the 30 s after a 20 s settling is 0.097 m mean (0.15 m max)
with the default EKF (dvl_bias states; 0.083 / 0.12 m with the former 8-state default, 0.12 /
0.25 m with the ned_velocity_bias states; the simulated suite gives 0.049 m in lockstep). The
asserted 0.25 m mean / 0.6 m max leave 2x margin for a loaded 2-core machine (real time: a stall
of the executor delays commands) and stay inside the 0.3 m the issue suggests. About 55 s of
wall time.
"""

import math

import numpy as np
import pytest

from rov_msgs_py import contract as c

SETTLE_S = 20.0
MEASURE_S = 30.0
NE_MEAN_BOUND_M = 0.25
NE_MAX_BOUND_M = 0.6

SENSOR_TYPES = {
    c.TOPIC_DVL: 'geometry_msgs/msg/TwistWithCovarianceStamped',
    c.TOPIC_USBL: 'geometry_msgs/msg/PoseWithCovarianceStamped',
    c.TOPIC_PRESSURE: 'sensor_msgs/msg/FluidPressure',
    c.TOPIC_COMPASS: 'sensor_msgs/msg/Imu',
}
FRAMES = {
    c.TOPIC_DVL: c.BODY_FRAME,
    c.TOPIC_USBL: c.WORLD_FRAME,
    c.TOPIC_PRESSURE: c.BODY_FRAME,
    c.TOPIC_COMPASS: c.BODY_FRAME,
}


@pytest.fixture(scope='module')
def run(tmp_path_factory, bench_kit):
    b = bench_kit.Bench(tmp_path_factory.mktemp('bridge_e2e'))
    try:
        pr = b.probe
        b.arm_and_engage()
        import time

        t_enable = time.time()
        b.spin_for(SETTLE_S + MEASURE_S)
        pub_info = {
            t: [
                (i.node_name, i.topic_type)
                for i in pr.node.get_publishers_info_by_topic(f'{c.DEFAULT_NAMESPACE}/{t}')
            ]
            for t in SENSOR_TYPES
        }
        yield b, t_enable, pub_info
    finally:
        b.close()


def test_dp_holds_through_the_bridge(run):
    b, t_enable, _ = run
    st = b.probe.dp_state
    assert st.get('mode') == 'dp', st
    sp = np.array([st['setpoint_n'], st['setpoint_e']])
    rows = [(t, eta) for t, eta, _u in b.world.truth if t >= t_enable + SETTLE_S]
    assert len(rows) > 0.8 * MEASURE_S * 10, len(rows)
    ne = np.array([math.hypot(eta[0] - sp[0], eta[1] - sp[1]) for _, eta in rows])
    print(
        f'DP through the bridge: N-E error mean {ne.mean():.4f} m, std {ne.std():.4f} m, '
        f'max {ne.max():.4f} m over {len(ne)} samples; world lag resets '
        f'{b.world.lag_resets}'
    )
    assert ne.mean() < NE_MEAN_BOUND_M
    assert ne.max() < NE_MAX_BOUND_M
    # really holding against the 50/50 N current (not drifting with it at zero thrust)
    assert np.mean([np.max(np.abs(u)) for _, _, u in b.world.truth[-50:]]) > 0.01


def test_imc_bytes_on_the_pty_decode_to_the_commanded_efforts(run):
    b, _, _ = run
    sets = b.decoded_sets(b.world.received)
    cmds = {s: u for _, s, u in b.probe.cmds}
    # When the fixture stops spinning, the bridge may already have written the newest command
    # while the probe's callback for the same message has not run yet: frames stamped after the
    # last command the probe saw cannot be checked (at most the few of the last executor pass).
    t_last = max(cmds)
    late = [ts for ts in sets if ts > t_last]
    assert len(late) <= 5, late
    matched = 0
    for ts, vals in sets.items():
        if ts > t_last:
            continue
        if ts in cmds:
            # the IMC header carries the command's stamp: the values are the efforts, as fp32
            np.testing.assert_array_equal(np.float32(vals), np.float32(cmds[ts]))
            matched += 1
        else:
            # written by the arming / watchdog logic (stamped with the write time): zeros only
            assert vals == [0.0] * c.N_THRUSTERS, (ts, vals)
    assert matched > 0.9 * len(sets) and matched > 500, (matched, len(sets))
    nonzero = [vals for ts, vals in sets.items() if ts in cmds and any(vals)]
    assert len(nonzero) > 500


def test_sensor_topics_types_and_frames_are_the_sims(run):
    b, _, pub_info = run
    for topic, typ in SENSOR_TYPES.items():
        assert ('bridge', typ) in pub_info[topic], (topic, pub_info[topic])
        msgs = b.probe.sensors[topic]
        assert len(msgs) > 20, topic
        assert {m.header.frame_id for m in msgs} == {FRAMES[topic]}, topic
    dvl = b.probe.sensors[c.TOPIC_DVL][-1]
    cov = np.array(dvl.twist.covariance).reshape(6, 6)
    assert np.all(np.diag(cov)[:3] > 0) and np.all(np.diag(cov)[3:] >= 1e5)
    usbl = b.probe.sensors[c.TOPIC_USBL][-1]
    assert usbl.pose.pose.orientation.w == 1.0
    imu = b.probe.sensors[c.TOPIC_COMPASS][-1]
    assert imu.angular_velocity_covariance[0] == -1.0
    assert b.probe.sensors[c.TOPIC_PRESSURE][-1].variance > 0


def test_diagnostics_report_every_input_fresh_and_armed(run):
    b, _, _ = run
    d = b.probe.diag
    assert set(d) == {
        'bridge/dvl',
        'bridge/usbl',
        'bridge/compass',
        'bridge/depth',
        'bridge/thrusters',
    }
    for name in ('dvl', 'usbl', 'compass', 'depth'):
        msg, vals = d[f'bridge/{name}']
        assert msg == 'ok', (name, msg, vals)
        assert vals['stale'] == 'False' and int(vals['published']) > 0
        assert vals['parse_errors'] == '0' and vals['link'] == 'up'
    msg, vals = d['bridge/thrusters']
    assert msg == 'armed' and vals['armed'] == 'True' and vals['link'] == 'up'
    assert int(vals['writes']) > 500
