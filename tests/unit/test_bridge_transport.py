"""rov_bridge.transport on real loopback sockets and a pty pair (no ROS): lines arrive whole,
links reconnect with backoff, the greeting (zeros) is the first thing written on every open."""

import time

import pytest

from rov_bridge.endpoints import PtyPort, TcpLineServer, UdpLineSender
from rov_bridge.safety import Backoff
from rov_bridge.transport import LineSplitter, Link, parse_transport


def wait_events(link, pred, timeout=3.0):
    got = []
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        got += link.poll()
        if pred(got):
            return got
        time.sleep(0.01)
    return got


def lines(evs):
    return [p for k, p, _ in evs if k == 'line']


def test_parse_transport():
    assert parse_transport('tcp://192.168.194.95:16171') == ('tcp', '192.168.194.95', 16171)
    assert parse_transport('udp://:10110') == ('udp', '0.0.0.0', 10110)
    assert parse_transport('/dev/ttyUSB0') == ('serial', '/dev/ttyUSB0', 0)
    assert parse_transport('serial:///dev/ttyS1') == ('serial', '/dev/ttyS1', 0)
    assert parse_transport('rfc2217://host:2217') == ('serial', 'rfc2217://host:2217', 0)
    assert parse_transport('').kind == 'none' and parse_transport('none').kind == 'none'
    for bad in ('tcp://host', 'tcp://:80', 'udp://h:99999', 'ttyUSB0', 'tcp://h:0'):
        with pytest.raises(ValueError):
            parse_transport(bad)


def test_line_splitter_partial_crlf_and_overlong():
    s = LineSplitter(max_line=16)
    assert s.feed(b'$HEHDT,4.0') == []
    assert s.feed(b',T*2B\r\n$A\n\n') == [b'$HEHDT,4.0,T*2B', b'$A']
    assert s.feed(b'x' * 40) == [] and s.overflows == 1
    assert s.feed(b'yyy\nok\n') == [b'ok']  # the rest of the long line is dropped


def test_tcp_lines_reconnect_after_the_peer_drops_and_after_a_restart():
    srv = TcpLineServer()
    link = Link('dvl', srv.url, backoff=Backoff(0.05, 0.2, jitter=0.0)).start()
    try:
        assert wait_events(link, lambda e: any(k == 'up' for k, _, _ in e))
        t_end = time.monotonic() + 2
        while not srv.clients and time.monotonic() < t_end:
            time.sleep(0.01)
        srv.send_line('{"a": 1}')
        srv.send_line('{"b": 2}')
        assert lines(wait_events(link, lambda e: len(lines(e)) == 2)) == [b'{"a": 1}', b'{"b": 2}']
        srv.drop_clients()
        evs = wait_events(link, lambda e: [k for k, _, _ in e][-2:] == ['down', 'up'])
        assert [k for k, _, _ in evs][-2:] == ['down', 'up'], evs
        assert link.reconnects == 1
        port = srv.port
        srv.close()
        # the server is gone: the link keeps retrying (connections that were still in the
        # listen backlog may come up and fail once more first)
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end and not (
            link.state == 'down' and 'cannot open' in link.last_error
        ):
            link.poll()
            time.sleep(0.01)
        assert link.state == 'down' and 'cannot open' in link.last_error
        srv = TcpLineServer(port=port)
        assert wait_events(link, lambda e: any(k == 'up' for k, _, _ in e), 3.0)
        assert link.reconnects >= 2
    finally:
        link.close()
        srv.close()


def test_tcp_idle_timeout_reconnects():
    srv = TcpLineServer()
    link = Link('dvl', srv.url, idle_timeout_s=0.3, backoff=Backoff(0.05, 0.1)).start()
    try:
        evs = wait_events(link, lambda e: [k for k, _, _ in e].count('up') >= 2, 3.0)
        downs = [p for k, p, _ in evs if k == 'down']
        assert downs and 'idle timeout' in downs[0]
    finally:
        link.close()
        srv.close()


def test_udp_datagram_with_several_lines():
    link = Link('nmea', 'udp://127.0.0.1:0').start()
    try:
        assert link.bound_port
        tx = UdpLineSender('127.0.0.1', link.bound_port)
        tx._s.sendto(b'$HEHDT,4.0,T*2B\r\n$INMTW,17.9,C*1B\r\n', tx.addr)
        got = lines(wait_events(link, lambda e: len(lines(e)) == 2))
        assert got == [b'$HEHDT,4.0,T*2B', b'$INMTW,17.9,C*1B']
        assert link.write(b'x') is False  # a listener cannot write
        tx.close()
    finally:
        link.close()


def test_serial_pty_greeting_first_write_hangup_and_replug(tmp_path):
    port = PtyPort(str(tmp_path / 'ttyFAKE'))
    link = Link(
        'thr', port.path, greeting=lambda: b'ZERO\n', backoff=Backoff(0.02, 0.05, jitter=0.0)
    ).start()
    try:
        assert wait_events(link, lambda e: any(k == 'up' for k, _, _ in e))
        assert port.read(1.0) == b'ZERO\n'  # before anything else
        assert link.write(b'CMD\n')
        assert port.read(1.0) == b'CMD\n'
        port.send_line('$HEHDT,4.0,T*2B')
        assert lines(wait_events(link, lambda e: lines(e))) == [b'$HEHDT,4.0,T*2B']
        port.drop()
        evs = wait_events(link, lambda e: any(k == 'down' for k, _, _ in e), 2.0)
        assert any(k == 'down' for k, _, _ in evs) and not link.up
        assert link.write(b'CMD\n') is False
        port.restore()
        assert wait_events(link, lambda e: any(k == 'up' for k, _, _ in e), 2.0)
        assert port.read(1.0) == b'ZERO\n'  # zeros first on the re-opened device
        assert link.reconnects == 1
    finally:
        link.close()
        port.close()


def test_disabled_link():
    link = Link('x', '')
    assert not link.enabled and link.state == 'closed'
    link.start()
    assert link.poll() == [] and link.write(b'a') is False
    link.close()


def test_deadline_thread_writes_zeros_on_time_unless_moved(tmp_path):
    port = PtyPort(str(tmp_path / 'ttyWD'))
    link = Link('thr', port.path, lines=False, greeting=lambda: b'ZERO\n').start()
    try:
        assert wait_events(link, lambda e: any(k == 'up' for k, _, _ in e))
        assert port.read(1.0) == b'ZERO\n'
        t0 = time.monotonic()
        link.set_deadline(t0 + 0.2)
        assert port.read(1.0) == b'ZERO\n'
        assert 0.19 <= time.monotonic() - t0 < 0.3
        time.sleep(0.02)
        assert link.deadline_writes == 1
        link.set_deadline(time.monotonic() + 0.2)
        time.sleep(0.1)
        link.set_deadline(time.monotonic() + 0.3)  # a fresh command moved it
        assert port.read(0.25) == b''
        assert port.read(0.3) == b'ZERO\n'
        link.set_deadline(time.monotonic() + 0.1)
        link.set_deadline(None)  # zeros were written: cleared
        assert port.read(0.3) == b'' and link.deadline_writes == 2
    finally:
        link.close()
        port.close()
