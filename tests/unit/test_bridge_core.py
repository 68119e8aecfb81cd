"""rov_bridge.core.BridgeCore without ROS: routing, stamps, statistics, the thruster output
decisions, link events and the diagnostics' content, all on explicit times."""

import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from rov_bridge import nmea
from rov_bridge.bridge_params import param_specs
from rov_bridge.core import ERROR, NS, OK, WARN, BridgeCore, Log
from rov_bridge.output import make_decoder
from rov_bridge.safety import ARMED, LINK_DOWN, WAITING, WATCHDOG
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

TEL = 'udp://127.0.0.1:0'
THR = 'tcp://127.0.0.1:9'


def params(**over):
    p = {s.name: (list(s.default) if isinstance(s.default, tuple) else s.default)
         for s in param_specs()}  # fmt: skip
    p.update({k.replace('__', '.'): v for k, v in over.items()})
    return p


def core_with(t0=0.0, **over):
    return BridgeCore(params(**over), t0)


def hdt(deg):
    return nmea.with_checksum('HEHDT,%.2f,T' % deg)


def dpt(depth):
    return nmea.with_checksum('SDDPT,%.3f,' % depth)


def feed(core, tr, line, t, now_m, now_ns):
    out = []
    logs = core.on_line(tr, line, t, now_m, now_ns, out.append)
    return out, logs


def test_the_core_imports_no_ros():
    code = (
        'import sys, rov_bridge.core, rov_bridge.bridge_params\n'
        "sys.exit(any(m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'std_msgs') "
        'for m in sys.modules))\n'
    )
    assert subprocess.run([sys.executable, '-c', code], timeout=120).returncode == 0


def test_link_layout_shares_one_tether_and_reports_a_baud_conflict():
    core = core_with(
        compass__transport=TEL, depth__transport=TEL, depth__baud=9600, thrusters__transport=THR
    )
    assert list(core.link_specs) == [TEL, THR]
    tel, thr = core.link_specs[TEL], core.link_specs[THR]
    assert (tel.name, tel.inputs, tel.baud, tel.lines) == (
        'compass',
        ['compass', 'depth'],
        115200,
        True,
    )
    assert (thr.name, thr.inputs, thr.lines, thr.idle_timeout_s) == ('thrusters', [], False, 0.0)
    assert thr.backoff == (0.1, 0.25)  # thrusters.reconnect_max_s caps the first delay too
    assert core.startup_logs == [
        Log('error', f'depth: shares {TEL} with compass but asks for another baud rate; '
            'using 115200')
    ]  # fmt: skip
    shared = core_with(compass__transport=TEL, thrusters__transport=TEL)
    assert list(shared.link_specs) == [TEL] and shared.thruster_transport == TEL


def test_a_rejected_configuration_disables_the_input_with_a_log_line():
    core = core_with(
        depth__transport=TEL, depth__format='bar30', depth__bar30_prom=[1, 2, 3, 4, 5, 6, 7]
    )
    assert 'depth' not in core.decoders and TEL not in core.link_specs
    assert core.startup_logs == [
        Log(
            'error',
            'depth: configuration rejected (PROM CRC-4 mismatch: C0 says 0, computed 10); '
            'input disabled',
        )
    ]


def test_lines_are_routed_by_claim_and_stamped_at_arrival_minus_latency():
    core = core_with(compass__transport=TEL, depth__transport=TEL, compass__latency_s=0.25)
    now_m, now_ns = 100.0, 5_000 * NS
    out, logs = feed(core, TEL, hdt(90.0), 99.5, now_m, now_ns)
    assert logs == [] and len(out) == 1
    s = out[0]
    assert s.name == 'compass' and s.value == pytest.approx(math.pi / 2)
    assert s.sigma == pytest.approx(math.radians(0.5))
    assert s.stamp_ns == now_ns - int(0.5 * NS) - int(0.25 * NS)
    st = core.stats
    assert (st['compass'].received, st['compass'].published, st['compass'].last_pub) == (
        1,
        1,
        100.0,
    )
    assert st['depth'].received == 0  # the DPT decoder does not claim an HDT line
    assert core.heading_now(101.9) == pytest.approx(math.pi / 2)
    assert core.heading_now(102.1) is None  # older than 2 s: no heading for the USBL fix


def test_device_time_is_used_within_the_allowed_skew_only():
    core = core_with(dvl__transport=TEL, max_clock_skew_s=1.0, dvl__latency_s=0.1)
    now_ns = 1000 * NS
    assert core.stamp_ns('dvl', 10.0, 10.0, now_ns, 999.5) == 999_500_000_000
    assert core.stats['dvl'].skew == 0
    assert core.stamp_ns('dvl', 10.0, 10.0, now_ns, 990.0) == now_ns - int(0.1 * NS)
    assert core.stats['dvl'].skew == 1


def test_depth_near_the_surface_is_published_with_its_value_and_above_the_band_rejected():
    core = core_with(depth__transport=TEL)
    out, logs = feed(core, TEL, dpt(-0.05), 1.0, 1.0, NS)
    assert logs == [] and len(out) == 1
    depth = cv.pressure_to_depth(out[0].value)
    assert depth == pytest.approx(-0.05, abs=1e-6)  # not clamped to 0
    var = core.depth_correction.depth_variance_to_pressure(0.02)
    assert out[0].sigma == var
    out, logs = feed(core, TEL, dpt(-0.5), 2.0, 2.0, 2 * NS)
    assert out == [] and len(logs) == 1 and logs[0][0] == 'info' and logs[0].throttle == 'rejected'
    assert core.stats['depth'].rejected == 1 and core.stats['depth'].published == 1


def test_a_malformed_line_and_an_emit_failure_are_counted_not_raised():
    core = core_with(compass__transport=TEL)
    out, logs = feed(core, TEL, '$HEHDT,90.00,T*00', 1.0, 1.0, NS)
    assert out == [] and [(e.level, e.throttle) for e in logs] == [('warning', 'malformed')]
    assert logs[0].text.startswith('compass: malformed line rejected: ')
    assert core.stats['compass'].parse_errors == 1

    def boom(_s):
        raise RuntimeError('publisher gone')

    logs = core.on_line(TEL, hdt(10.0), 2.0, 2.0, 2 * NS, boom)
    assert logs == [
        Log('error', 'compass: unexpected error on a line: RuntimeError: publisher gone',
            'unexpected')
    ]  # fmt: skip
    assert core.stats['compass'].parse_errors == 2 and core.stats['compass'].published == 0
    assert core.on_line('udp://elsewhere:1', hdt(1.0), 3.0, 3.0, 3 * NS, boom) == []


def _up_link_core(**over):
    core = core_with(thrusters__transport=THR, thrusters__protocol='pwm', **over)
    logs = core.on_link_event(THR, 'up', None, 0.0)
    assert logs == [
        Log('info', f'link {THR} (thrusters) up'),
        Log('warning', 'thruster link up: zero written first; commands pass after the next one'),
    ]
    assert core.zero_writes == 1  # the greeting
    return core


def _decoded(w):
    dec = make_decoder('pwm')
    return np.array([v for _i, v, _ in dec.feed(w.frame)])


def test_disarmed_the_core_writes_zeros_at_the_keepalive_rate_only():
    core = _up_link_core()
    logs, w = core.drive(0.05, True, 1e9)
    assert w is None  # zeros were written 0.05 s ago (the greeting): not due
    assert logs == []  # the first state is not logged
    logs, w = core.drive(0.1, True, 1e9)
    assert w is not None and w.zero and not np.any(_decoded(w))
    assert core.wrote(w, 0.1) is None  # zeros: no deadline for the link's own watchdog
    assert (core.writes, core.zero_writes) == (1, 2)
    assert core.drive(0.15, False, 1e9) == ([], None)  # link down: nothing to write


def test_armed_commands_are_rate_limited_and_the_watchdog_zeroes_them():
    core = _up_link_core(watchdog_timeout_s=0.4, max_output_rate_hz=50.0)
    assert core.on_gate(False, 0.0) == []
    assert core.drive(0.0, True, 1e9) == ([], None)  # disarmed: the first state, not logged
    assert core.on_gate(True, 0.1) == [
        Log('warning', 'thrusters ARMED (thrusters/enabled true): commands pass after the next one')
    ]
    u = [0.5, -0.5, 0.0, 0.0, 0.25, 0.0]
    core.on_command(u, 0.2, stamp=123.0)
    logs, w = core.drive(0.2, True, 1e9)
    assert logs == [Log('info', f'thrusters: {ARMED}')]
    np.testing.assert_allclose(_decoded(w), u, atol=2e-3)
    assert core.wrote(w, 0.2) == pytest.approx(0.6)  # last command + watchdog_timeout_s
    core.on_command([0.6, -0.5, 0.0, 0.0, 0.25, 0.0], 0.21, stamp=123.01)
    assert core.drive(0.21, True, 1e9)[1] is None  # changed, but within 1/max_output_rate_hz
    logs, w = core.drive(0.225, True, 1e9)
    np.testing.assert_allclose(_decoded(w), [0.6, -0.5, 0.0, 0.0, 0.25, 0.0], atol=2e-3)
    core.wrote(w, 0.225)
    assert core.drive(0.3, True, 1e9)[1] is None  # unchanged: the keepalive (0.1 s) only
    assert core.drive(0.33, True, 1e9)[1] is not None
    logs, w = core.drive(0.7, True, 1e9)  # no command for more than 0.4 s
    assert logs == [Log('warning', f'thrusters: {WATCHDOG}')]
    assert w.zero and core.guard.watchdog_trips == 1  # zeros at once, no rate limit
    core.write_failed()
    assert core.write_failures == 1


def test_link_loss_logs_and_states():
    core = _up_link_core()
    core.on_gate(False, 0.0)
    core.on_gate(True, 0.1)
    core.drive(0.1, True, 0.0)
    logs = core.on_link_event(THR, 'down', 'EOF', 0.2)
    assert logs == [
        Log('warning', f'link {THR} (thrusters) down: EOF; reconnecting', 'link_down'),
        Log('warning', 'thruster link DOWN'),
    ]
    assert core.drive(0.2, False, 0.0)[0] == [Log('warning', 'thrusters: link down')]


def _link(state='up', **kw):
    d = dict(state=state, up=state == 'up', last_error='', reconnects=0, bytes_in=0)
    d.update(deadline_writes=0, **kw)
    return SimpleNamespace(**d)


SRC = SimpleNamespace(expected='/rov/thrust_allocator', rejected=0, last_rejected='',
                      last_rejected_t=None, foreign=())  # fmt: skip


def test_diagnostics_content():
    core = core_with(compass__transport=TEL, usbl__transport='udp://127.0.0.1:1')
    feed(core, TEL, hdt(45.0), 10.0, 10.0, 10 * NS)
    links = {TEL: _link(bytes_in=17), 'udp://127.0.0.1:1': _link('connecting', last_error='x')}
    st = {s.name: s for s in core.diagnostics(10.5, links, SRC)}
    assert list(st) == ['bridge/dvl', 'bridge/usbl', 'bridge/compass', 'bridge/depth',
                        'bridge/thrusters']  # fmt: skip
    assert (st['bridge/dvl'].level, st['bridge/dvl'].message) == (WARN, 'not configured')
    assert (st['bridge/usbl'].level, st['bridge/usbl'].message) == (ERROR, 'link connecting: x')
    comp = st['bridge/compass']
    assert (comp.level, comp.message, comp.hardware_id) == (OK, 'ok', TEL)
    assert comp.values['age_s'] == '0.500' and comp.values['bytes_in'] == '17'
    assert comp.values['received'] == comp.values['published'] == '1'
    core.p['compass.stale_s'] = 0.2  # a run-time parameter: read when used
    comp = {s.name: s for s in core.diagnostics(10.5, links, SRC)}['bridge/compass']
    assert (comp.level, comp.message) == (WARN, 'stale: no message for 0.5 s')
    thr = st['bridge/thrusters']
    assert (thr.level, thr.message, thr.hardware_id) == (WARN, 'no thruster output configured',
                                                         'none')  # fmt: skip
    assert thr.values['state'] == LINK_DOWN and thr.values['command_source'] == SRC.expected


def test_a_recent_foreign_command_warns_on_the_thruster_status():
    core = _up_link_core()
    links = {THR: _link()}
    assert core.diagnostics(1.0, links, SRC)[-1].level == OK  # disarmed is not a fault
    src = SimpleNamespace(**{**vars(SRC), 'rejected': 3, 'last_rejected': '/x',
                             'last_rejected_t': 0.0, 'foreign': ('/x',)})  # fmt: skip
    thr = core.diagnostics(4.9, links, src)[-1]
    assert thr.level == WARN and thr.values['foreign_publishers'] == '/x'
    assert core.diagnostics(5.1, links, src)[-1].level == OK
    core.on_gate(False, 6.0)
    core.on_gate(True, 6.1)
    thr = core.diagnostics(6.2, links, SRC)[-1]
    assert (thr.level, thr.message) == (WARN, WAITING)  # armed, no fresh command yet
    assert c.N_THRUSTERS == len(thr.values['output'].split())
