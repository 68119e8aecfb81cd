"""The bridge's thruster watchdog: zero reaches every thruster within 0.5 s, each time.

"Reaches every thruster" is measured at the device end of the thruster link (the pty master
the fake ROV reads): the time from the event until the last value decoded for each of the six
thrusters is 0 and stays 0 (tests/graph/conftest.py zero_time). Cases:

a. the command stream stops (the publisher goes quiet; three times in a row);
b. the controller, or the allocator itself, is destroyed (no on_shutdown: a crash) while DP
   is holding the fake ROV against the current;
c. the link drops (the pty pair is closed: a USB adapter pulled out) and comes back behind the
   same device path. Nothing can reach the thrusters while the link is down (the ESCs' own
   signal-loss failsafe acts then); the bridge's guarantee is that the first bytes on the
   re-opened link are zeros for every thruster, written within 0.5 s of the link being back
   (thrusters.reconnect_max_s 0.25 s bounds the retry gap), before any command;
d. shutdown (on_shutdown) writes zeros.
"""

import time

import numpy as np
import pytest

from rov_msgs_py import contract as c

LIMIT_S = 0.5
U = np.array([0.2, -0.3, 0.1, 0.4, -0.5, 0.25])


def _stream(b, seconds, u=U, rate=50.0):
    """Publish commands at `rate` for `seconds` while reading the pty; time of the last one."""
    t_end = time.monotonic() + seconds
    t_last = None
    next_pub = time.monotonic()
    while time.monotonic() < t_end:
        now = time.monotonic()
        if now >= next_pub:
            b.probe.publish_cmd(u)
            t_last = time.monotonic()
            next_pub += 1.0 / rate
        b.spin_reading(0.004)
    return t_last


def _arm(b):
    """Bridge-only bench: wait for the thruster link, then arm with a thrusters/enabled edge."""
    assert b.spin_reading(5.0, until=lambda: b.bridge.thruster_link.up)
    b.probe.publish_gate(False)
    b.spin_reading(0.2)
    b.probe.publish_gate(True)
    assert b.spin_reading(2.0, until=lambda: b.bridge.guard.armed)


@pytest.fixture
def bench(tmp_path, bench_kit):
    b = bench_kit.Bench(tmp_path, nodes='bridge', plant=False)
    try:
        _arm(b)
        yield b
    finally:
        b.close()


def _stream_flowing(b, seconds):
    """_stream, then assert that non-zero commands reached the pty; time of the last one."""
    t0 = time.monotonic()
    t_last = _stream(b, seconds)
    got = [v for t, k, v, _ in b.frames if t >= t0]
    assert any(v != 0.0 for v in got), 'no non-zero command reached the pty'
    return t_last


def test_a_command_stream_stops(bench):
    b = bench
    latencies = []
    for _ in range(3):
        t_stop = _stream_flowing(b, 1.0)
        b.spin_reading(1.0)
        tz = b.zero_time(b.frames, t_stop)
        assert tz is not None, 'zero never reached every thruster'
        latencies.append(tz - t_stop)
    print(
        'watchdog (a) command stream stopped: zero after '
        + ', '.join(f'{x:.3f}' for x in latencies)
        + ' s'
    )
    assert max(latencies) < LIMIT_S
    assert min(latencies) > 0.3  # not before the 0.4 s timeout (no false trips)
    assert b.bridge.guard.watchdog_trips == 3


def test_c_link_drops_and_comes_back_zero_first(bench):
    b = bench
    _stream_flowing(b, 0.8)
    t_drop = time.monotonic()
    b.thr.drop()
    # the bridge notices the hang-up at once (read EIO) and stops writing
    detected = None
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end and detected is None:
        b.probe.publish_cmd(U)
        b.spin_reading(0.01)
        if not b.bridge.thruster_link.up and not b.bridge.guard.link_up:
            detected = time.monotonic() - t_drop
    assert detected is not None and detected < LIMIT_S, detected
    _stream(b, 0.6)  # commands keep coming while it is down
    n_before = len(b.frames)
    from rov_bridge.output import make_decoder

    b._decoder = make_decoder('imc')  # a new device: a fresh byte stream
    b.thr.restore()
    t_back = time.monotonic()
    _stream(b, 1.0)  # commands still coming
    new = b.frames[n_before:]
    assert len(new) >= 12, 'nothing written on the re-opened link'
    first = new[: c.N_THRUSTERS]
    assert sorted(k for _, k, _, _ in first) == list(range(c.N_THRUSTERS))
    assert all(v == 0.0 for _, _, v, _ in first), first
    t_zero = first[-1][0]
    assert any(v != 0.0 for _, _, v, _ in new), 'commands did not resume after the zeros'
    print(
        f'watchdog (c) link drop: detected after {detected:.3f} s; zeros on the re-opened '
        f'link {t_zero - t_back:.3f} s after it came back, before any command'
    )
    assert t_zero - t_back < LIMIT_S
    assert b.bridge.thruster_link.reconnects >= 1


def test_d_shutdown_writes_zero(bench):
    b = bench
    _stream_flowing(b, 0.5)
    t_close = time.monotonic()
    b.bridge.on_shutdown()
    b.spin_reading(0.3)
    tz = b.zero_time(b.frames, t_close)
    assert tz is not None and tz - t_close < LIMIT_S
    print(f'watchdog (d) shutdown: zero after {tz - t_close:.3f} s')


@pytest.mark.parametrize('victim', [c.NODE_CONTROLLER, c.NODE_ALLOCATOR])
def test_b_controller_or_allocator_killed(tmp_path, victim, bench_kit):
    b = bench_kit.Bench(tmp_path, nodes='all', plant=True)
    try:
        b.arm_and_engage()
        b.spin_for(3.0)
        recent = [v for t, k, v, _ in b.world.received if t > time.monotonic() - 0.5]
        assert recent and any(v != 0.0 for v in recent), 'DP is not commanding thrust'
        t_kill = time.monotonic()
        b.suite.destroy(victim)
        b.spin_for(1.5)
        tz = b.zero_time(b.world.received, t_kill)
        assert tz is not None, 'zero never reached every thruster'
        print(f'watchdog (b) {victim} destroyed: zero after {tz - t_kill:.3f} s')
        assert tz - t_kill < LIMIT_S
    finally:
        b.close()


def test_a_pwm_output_carries_the_commands_and_the_watchdog(tmp_path, bench_kit):
    """The second output option: $PROVPWM microseconds lines (1500 + 400 u)."""
    b = bench_kit.Bench(tmp_path, nodes='bridge', plant=False, protocol='pwm')
    try:
        _arm(b)
        t0 = time.monotonic()
        t_stop = _stream(b, 0.8)
        got = {}
        for t, k, v, _ in b.frames:
            if t0 <= t <= t_stop:
                got[k] = v
        np.testing.assert_allclose([got[k] for k in range(c.N_THRUSTERS)], U)
        b.spin_reading(1.0)
        tz = b.zero_time(b.frames, t_stop)
        assert tz is not None and tz - t_stop < LIMIT_S
        print(f'watchdog (a, pwm) command stream stopped: zero after {tz - t_stop:.3f} s')
    finally:
        b.close()


def test_e_foreign_publisher_never_reaches_the_thrusters(bench):
    """e. A second publisher on thrusters/command (node 'rogue') while armed: none of its
    commands reaches the pty, alone or interleaved with the allocator's (here the probe, named
    after the allocator), and the bridge logs it by name and counts it in its diagnostics."""
    from rcl_interfaces.msg import Log
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from rov_msgs_py import convert as cv

    b = bench
    rogue = Node('rogue', namespace=c.DEFAULT_NAMESPACE, start_parameter_services=False)
    pub = rogue.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
    logs = []
    qos = QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
    )
    rogue.create_subscription(Log, '/rosout', lambda m: logs.append((m.name, m.msg)), qos)
    b.executor.add_node(rogue)
    R = np.array([-0.6, 0.6, -0.6, 0.6, -0.6, 0.6])

    def send_rogue():
        m = cv.thruster_command_to_msg(0.0, R)  # names no sender, as `ros2 topic pub` would not
        m.header.stamp = rogue.get_clock().now().to_msg()
        pub.publish(m)

    try:
        t0 = time.monotonic()
        while time.monotonic() < t0 + 1.0:
            send_rogue()
            b.spin_reading(0.02)
        alone = [v for t, k, v, _ in b.frames if t >= t0]
        assert alone, 'nothing written (the keepalive zeros are missing)'
        assert all(v == 0.0 for v in alone), 'a foreign command reached the pty'
        n_rogue = b.bridge.cmd_source.rejected
        assert n_rogue >= 20, n_rogue
        # interleaved with the allocator's stream: only U (or zero) is ever written
        t1 = time.monotonic()
        t_end = t1 + 1.0
        while time.monotonic() < t_end:
            b.probe.publish_cmd(U)
            send_rogue()
            b.spin_reading(0.02)
        t2 = time.monotonic()
        sets = b.decoded_sets([f for f in b.frames if t1 <= f[0] <= t2])
        nonzero = [v for v in sets.values() if any(sets_v != 0.0 for sets_v in v)]
        assert nonzero, "the allocator's commands did not pass"
        for v in nonzero:
            np.testing.assert_allclose(v, U, atol=1e-3)
        assert b.bridge.cmd_source.rejected > n_rogue
        assert any(n.endswith('bridge') and '/rov/rogue' in m for n, m in logs), logs
        diag = lambda: b.probe.diag.get('bridge/thrusters', ('', {}))[1]  # noqa: E731
        assert b.spin_reading(2.5, until=lambda: int(diag().get('foreign_commands', 0)) > 0)
        assert '/rov/rogue' in diag()['foreign_publishers']
        assert diag()['command_source'] == f'{c.DEFAULT_NAMESPACE}/{c.NODE_ALLOCATOR}'
        print(
            f'foreign publisher: {b.bridge.cmd_source.rejected} commands ignored, '
            f'{len(nonzero)} allocator command sets written'
        )
    finally:
        b.executor.remove_node(rogue)
        rogue.destroy_node()
