"""rov_bridge.output (IMC / PWM thruster encodings) and rov_bridge.logfile (replay format)."""

import io

import numpy as np
import pytest

from rov_bridge import ParseError, imc
from rov_bridge.logfile import LogWriter, format_record, parse_record, read_log
from rov_bridge.output import ImcDecoder, PwmDecoder, ThrusterEncoder, parse_pwm_line

U = [0.25, -0.5, 0.0, 1.0, -1.0, 0.125]


def test_imc_encoding_one_frame_per_thruster_with_ids_direction_header():
    enc = ThrusterEncoder(
        'imc',
        ids=[10, 11, 12, 13, 14, 15],
        direction=[1, -1, 1, 1, 1, 1],
        src=0x4001,
        dst=0x22,
        dst_ent=3,
    )
    data = enc.encode(U, timestamp=1700000000.5)
    assert len(data) == 6 * 27
    msgs, rest = imc.decode_stream(data)
    assert rest == b'' and len(msgs) == 6
    got = [imc.decode_set_thruster_actuation(m)[:2] for m in msgs]
    assert got == [(10, 0.25), (11, 0.5), (12, 0.0), (13, 1.0), (14, -1.0), (15, 0.125)]
    assert {(m.timestamp, m.src, m.dst, m.dst_ent) for m in msgs} == {
        (1700000000.5, 0x4001, 0x22, 3)
    }
    # the notes' test vector is what encoding thruster id 2 at 0.25 gives
    v = ThrusterEncoder('imc', n=1, ids=[2], src=1).encode([0.25], 1.7e9)
    assert v == bytes.fromhex('54fe2d01050000000040fc54d9410100ffffffff020000803e37e3')
    dec = ImcDecoder()
    # split inside a frame, and line noise between two frames: nothing lost
    out = dec.feed(data[:40]) + dec.feed(data[40:54]) + dec.feed(b'\x00garbage' + data[54:])
    assert [(t, v) for t, v, _ in out] == got
    # a frame corrupted in flight is dropped (CRC), the next ones still decode
    bad = bytearray(data)
    bad[27 + 22] ^= 0xFF
    assert [t for t, _, _ in ImcDecoder().feed(bytes(bad))] == [10, 12, 13, 14, 15]


def test_encoder_clips_nan_to_zero_and_validates():
    enc = ThrusterEncoder('imc')
    msgs, _ = imc.decode_stream(enc.encode([float('nan'), 3.0, -3.0, 0, 0, 0]))
    assert [imc.decode_set_thruster_actuation(m)[1] for m in msgs][:3] == [0.0, 1.0, -1.0]
    with pytest.raises(ValueError):
        ThrusterEncoder('can')
    with pytest.raises(ValueError):
        ThrusterEncoder('imc', ids=[0, 0, 1, 2, 3, 4])
    with pytest.raises(ValueError):
        ThrusterEncoder('imc', direction=[1, 1, 1, 1, 1, 0.5])
    with pytest.raises(ValueError):
        enc.encode([0.0] * 5)


def test_pwm_line_and_decoder():
    enc = ThrusterEncoder('pwm')
    line = enc.encode(U)
    assert line.startswith(b'$PROVPWM,1600,1300,1500,1900,1100,1550*') and line.endswith(b'\r\n')
    assert parse_pwm_line(line) == [1600, 1300, 1500, 1900, 1100, 1550]
    dec = PwmDecoder()
    out = dec.feed(line[:10]) + dec.feed(line[10:] + b'$PROVPWM,1500*00\r\n')
    np.testing.assert_allclose([v for _, v, _ in out], U)
    assert dec.errors == 1
    with pytest.raises(ParseError, match='outside'):
        from rov_bridge import nmea

        parse_pwm_line(nmea.with_checksum('PROVPWM,1000,1500'))


def test_log_records_round_trip_text_and_binary():
    assert format_record(1.5, 'dvl', b'wrz,1,2*00\r\n') == '1.500000 dvl wrz,1,2*00\n'
    b = bytes([0x54, 0xFE, 0x00, 0x0A])
    line = format_record(2.0, 'usbl', b)
    assert line == '2.000000 usbl hex:54fe000a\n'
    assert parse_record(line).payload == b
    assert parse_record(format_record(0, 'compass', 'hex:abc')).payload == b'hex:abc'
    with pytest.raises(ValueError):
        format_record(0, 'two words', b'x')


def test_read_log_errors_have_line_numbers():
    good = ['# rov_bridge log v1', '', '0.1 dvl {"a": 1}', '0.2 compass $HEHDT,4.0,T*2B']
    recs = list(read_log(good))
    assert [r.channel for r in recs] == ['dvl', 'compass'] and recs[1].t == 0.2
    for bad, reason in (
        (['x dvl a'], 'line 1: time'),
        (['0.5 dvl a', '0.4 dvl b'], 'line 2: time goes backwards'),
        (['nan dvl a'], 'finite'),
        (['1.0'], 'need'),
        (['1.0 dvl hex:zz'], 'hex'),
    ):
        with pytest.raises(ParseError, match=reason):
            list(read_log(bad))


def test_log_writer_and_the_sample_log_parses():
    s = io.StringIO()
    w = LogWriter(s, t0=100.0)
    w.write(100.25, 'dvl', b'abc')
    w.write(99.0, 'dvl', b'def')  # earlier (another link): kept non-decreasing
    recs = list(read_log(s.getvalue().splitlines()))
    assert [(r.t, r.payload) for r in recs] == [(0.25, b'abc'), (0.25, b'def')]
    import os

    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, '..', 'data', 'bridge_sample.log')) as f:
        sample = list(read_log(f))
    assert len(sample) == 14 and {r.channel for r in sample} == {'dvl', 'usbl', 'compass', 'depth'}
