"""Property tests of the rov_bridge parsers (hypothesis): whatever they are fed, the parsers raise
only their documented error, ParseError (the input decoders also Rejected, their documented
verdict on a well-formed but unusable message); what they return is finite; and the encoders'
output decodes back to what was encoded (IMC in both byte orders, PWM, NMEA checksums), also
after a corrupted frame in an IMC stream."""

import json
import math
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from rov_bridge import ParseError, bar30, imc, inputs, logfile, nmea, output, pwm, waterlinked
from rov_bridge.inputs import DepthDecoder, DvlDecoder, Rejected, UsblDecoder

CompassDecoder = inputs.CompassDecoder

SETTINGS = settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

# -- inputs -----------------------------------------------------------------------------------
NMEA_TYPES = ('PSIMSSB', 'HDT', 'HDG', 'DPT', 'XDR', 'MTW', 'PBAR30', 'PROVPWM')
FIELD_ALPHABET = '0123456789.-+eE,*$!ABCDEFGHIJKLMNOPQRSTUVWXYZnaifty _\t\r\n\x00\x7f\u00e9\u0663'
field = st.one_of(
    st.text(alphabet='0123456789.-+eE', max_size=12),
    st.sampled_from(
        [
            '',
            'nan',
            'NaN',
            'inf',
            '-inf',
            '1e999',
            '1_0',
            ' 1',
            '\u0661',
            '9' * 5000,
            'A',
            'V',
            'T',
            'C',
            'N',
            'E',
            'W',
            'P',
            'B',
            'M',
            'F',
            'H',
            'U',
            'R',
            'D',
        ]
    ),
    st.text(alphabet=FIELD_ALPHABET, max_size=8),
)


@st.composite
def nmea_like(draw):
    """Sentences near the real ones: a known address, random fields, a checksum that is right,
    wrong, missing or malformed."""
    typ = draw(st.sampled_from(NMEA_TYPES))
    addr = typ if typ.startswith('P') else draw(st.sampled_from(['GP', 'HE', 'II', 'SD'])) + typ
    body = ','.join([addr] + draw(st.lists(field, max_size=18)))
    mode = draw(st.integers(0, 3))
    try:
        good = nmea.checksum(body)
    except UnicodeEncodeError:
        good = 0
    tail = ['*%02X' % good, '*%02X' % (good ^ 0x5A), '', '*' + draw(st.text(max_size=3))][mode]
    return draw(st.sampled_from(['$', '!', ''])) + body + tail + draw(st.sampled_from(['', '\r\n']))


json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.builds(lambda k: k * 10**400, st.sampled_from([-1, 1])),  # beyond float
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=10),
    ),
    lambda ch: st.lists(ch, max_size=10) | st.dictionaries(st.text(max_size=8), ch, max_size=6),
    max_leaves=30,
)

VELOCITY = json.loads(
    '{"time": 106.39, "vx": -3.7e-05, "vy": 5.7e-05, "vz": 2.5e-05, '
    '"fom": 0.00016, "covariance": [[1e-8, 0, 0], [0, 1e-8, 0], [0, 0, 1e-8]], '
    '"altitude": 0.49, "transducers": [], "velocity_valid": true, "status": 0, '
    '"format": "json_v3.3", "type": "velocity", '
    '"time_of_validity": 1638191471563017, '
    '"time_of_transmission": 1638191471752336}'
)
POSITION = {
    'ts': 49056.809,
    'x': 12.4,
    'y': 64.6,
    'z': 1.77,
    'std': 0.002,
    'roll': 0.6,
    'pitch': 0.6,
    'yaw': 0.6,
    'type': 'position_local',
    'status': 0,
    'format': 'json_v3.3',
}


@st.composite
def dvl_json_like(draw):
    """A real report with some values replaced by arbitrary JSON values (or keys dropped)."""
    obj = dict(draw(st.sampled_from([VELOCITY, POSITION])))
    for k in draw(st.lists(st.sampled_from(sorted(obj)), max_size=4)):
        if draw(st.booleans()):
            obj[k] = draw(json_values)
        else:
            obj.pop(k, None)
    return json.dumps(obj, allow_nan=True)


@st.composite
def wl_serial_like(draw):
    prefix = draw(st.sampled_from(['wrz', 'wrp', 'wrx', 'wru', 'wrs']))
    n = draw(st.integers(0, 13))
    fields = draw(
        st.lists(
            st.one_of(field, st.just('1;2;3;4;5;6;7;8;9'), st.sampled_from('yn')),
            min_size=n,
            max_size=n,
        )
    )
    body = ','.join([prefix] + fields)
    try:
        good = waterlinked.crc8(body.encode('ascii'))
    except UnicodeEncodeError:
        good = 0
    return body + draw(st.sampled_from(['*%02x' % good, '*%02x' % (good ^ 0x11), '', '*ZZ']))


def _deep_json():
    return '[' * 100000


def _long_int_json():
    return '{"vx": ' + '1' * 5000 + '}'


any_text = st.one_of(
    st.text(max_size=120),
    nmea_like(),
    dvl_json_like(),
    wl_serial_like(),
    st.builds(_deep_json),
    st.builds(_long_int_json),
)
any_input = st.one_of(
    any_text,
    any_text.map(lambda s: s.encode('utf-8', 'surrogatepass')),
    st.binary(max_size=120),
    json_values,
)


def only_parse_error(fn, *args, allowed=(ParseError,), **kw):
    """Call fn; ParseError (or ``allowed``) is fine, any other exception fails the test."""
    try:
        return fn(*args, **kw)
    except allowed:
        return None


def _finite(obj):
    """Every number reachable in a parser's result is finite (None is allowed: blank field)."""
    if obj is None or isinstance(obj, (bool, str, bytes)):
        return True
    if isinstance(obj, int):
        return True  # exact (Unix microseconds, ids)
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, np.ndarray):
        return bool(np.all(np.isfinite(obj)))
    if isinstance(obj, (list, tuple)):
        return all(_finite(x) for x in obj)
    if isinstance(obj, dict):  # DVL 'transducers' entries: their known fields, checked
        return all(_finite(v) for v in obj.values())
    if hasattr(obj, '__dataclass_fields__'):
        return all(_finite(getattr(obj, f)) for f in obj.__dataclass_fields__)
    return True


TEXT_PARSERS = [
    nmea.split_sentence,
    nmea.parse,
    nmea.parse_psimssb,
    nmea.parse_hdt,
    nmea.parse_hdg,
    nmea.parse_dpt,
    nmea.parse_xdr,
    nmea.xdr_pressure_pa,
    nmea.parse_mtw,
    bar30.parse_sentence,
    output.parse_pwm_line,
    waterlinked.parse_json,
    waterlinked.parse_serial,
    waterlinked.parse_wrz,
    waterlinked.parse_wrp,
    logfile.parse_record,
]
BYTE_PARSERS = [imc.decode, imc.decode_stream, imc.decode_set_thruster_actuation]


# -- (a) only ParseError, whatever the input ----------------------------------------------------
# (every parser gets every example: the generation, not the parsing, is what costs time)
def _name(f):
    return f.__module__.rsplit('.', 1)[-1] + '.' + f.__name__


def _takes_require_checksum(f):
    return (f.__module__.endswith('nmea') and f is not nmea.parse) or f is bar30.parse_sentence


@SETTINGS
@given(data=any_input, require=st.booleans())
@example(data='wrz,\u00e9*00', require=True)
@example(data='$GPHDT,1,T*\u0661\u0662', require=True)
@example(data='$PBAR30,' + '9' * 5000 + ',1', require=False)
@example(data='$PROVPWM,' + '9' * 5000, require=False)
@example(data=5, require=True)
@example(data=10**12, require=True)
@example(data=None, require=True)
def test_parsers_raise_only_parse_error(data, require):
    for parser in TEXT_PARSERS + BYTE_PARSERS:
        kw = {'require_checksum': require} if _takes_require_checksum(parser) else {}
        try:
            out = parser(data, **kw)
        except ParseError:
            continue
        except Exception as e:  # noqa: BLE001 - the point of the test
            raise AssertionError('%s raised %s: %s' % (_name(parser), type(e).__name__, e)) from e
        assert _finite(out), (_name(parser), out)


@SETTINGS
@given(data=any_input, name=st.one_of(st.none(), st.text(max_size=5)))
def test_xdr_pressure_by_name_raises_only_parse_error(data, name):
    out = only_parse_error(nmea.xdr_pressure_pa, data, name)
    assert out is None or math.isfinite(out)


@SETTINGS
@given(
    lines=st.lists(
        st.one_of(
            st.text(max_size=60),
            st.just('1.0 dvl hex:zz'),
            st.just('-1 dvl x'),
            st.just('nan depth x'),
        ),
        max_size=6,
    )
)
def test_read_log_raises_only_parse_error(lines):
    only_parse_error(lambda: list(logfile.read_log(lines)))


number = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.none(),
    st.booleans(),
)


@SETTINGS
@given(
    d1=number,
    d2=number,
    prom=st.one_of(
        st.lists(st.one_of(st.integers(-5, 70000), number), min_size=5, max_size=8),
        st.text(max_size=8),
        st.none(),
        number,
    ),
    second=st.booleans(),
    model=st.sampled_from([None, '30BA', '02BA', 'x', 5]),
)
@example(
    d1=4958179, d2=6815414, prom=[34982, 36352, 20328, 22354, 26646, 26146], second=True, model=None
)
def test_bar30_raises_only_parse_error(d1, d2, prom, second, model):
    out = only_parse_error(bar30.compensate, d1, d2, prom, second, model)
    assert _finite(out)
    only_parse_error(bar30.crc4, prom)
    only_parse_error(bar30.prom_model, prom)


@SETTINGS
@given(u=st.one_of(number, st.lists(number, max_size=6), st.just([[1.0, float('nan')]])))
@example(u=float('nan'))
@example(u=float('inf'))
@example(u=10**400)
def test_pwm_raises_only_parse_error(u):
    for fn in (pwm.to_pwm_us, pwm.from_pwm_us):
        try:
            out = fn(u)
        except ParseError:
            continue
        a = np.asarray(out, dtype=float)
        assert np.all(np.isfinite(a))
        if fn is pwm.to_pwm_us:
            assert np.all((a >= pwm.PWM_MIN_US) & (a <= pwm.PWM_MAX_US))
        else:
            assert np.all((a >= -1.0) & (a <= 1.0))


def test_pwm_non_finite_is_an_error():
    for fn in (pwm.to_pwm_us, pwm.from_pwm_us):
        for bad in (float('nan'), float('inf'), -float('inf'), [0.0, float('nan')]):
            with pytest.raises(ParseError):
                fn(bad)


DECODERS = [
    lambda: DvlDecoder('json'),
    lambda: DvlDecoder('serial'),
    lambda: UsblDecoder(),
    lambda: UsblDecoder(require_checksum=False),
    lambda: CompassDecoder(),
    lambda: DepthDecoder('dpt'),
    lambda: DepthDecoder('xdr'),
    lambda: DepthDecoder('bar30', bar30_prom=[34982, 36352, 20328, 22354, 26646, 26146]),
]


@SETTINGS
@given(data=any_input)
@example(data=nmea.with_checksum('HCHDG,10,1e308,E,1e308,E'))  # was a NaN heading
@example(data='{"type": "velocity_water"}')
def test_input_decoders_raise_only_parse_error_or_rejected(data):
    for make in DECODERS:
        dec = make()
        assert isinstance(dec.claims(data), bool)
        try:
            out = dec.decode(data)
        except (ParseError, Rejected):
            continue
        except Exception as e:  # noqa: BLE001 - the point of the test
            raise AssertionError(
                '%s.decode raised %s: %s' % (type(dec).__name__, type(e).__name__, e)
            ) from e
        if out is not None:
            assert np.all(np.isfinite(out.value)), out
            assert out.cov is None or np.all(np.isfinite(out.cov)), out
            assert all(math.isfinite(s) for s in out.sigma), out


@SETTINGS
@given(chunks=st.lists(st.one_of(st.binary(max_size=40), st.text(max_size=40)), max_size=6))
def test_output_decoders_raise_only_parse_error(chunks):
    for dec in (output.ImcDecoder(), output.PwmDecoder()):
        for c in chunks:
            out = only_parse_error(dec.feed, c)
            assert out is None or all(math.isfinite(v) for _, v, _ in out)


# -- (b) round trips --------------------------------------------------------------------------
u8 = st.integers(0, 255)
u16 = st.integers(0, 0xFFFF)
timestamps = st.floats(allow_nan=False, allow_infinity=False)
f32_values = st.floats(-1.0, 1.0, width=32)


@SETTINGS
@given(
    tid=u8,
    value=f32_values,
    ts=timestamps,
    src=u16,
    src_ent=u8,
    dst=u16,
    dst_ent=u8,
    big=st.booleans(),
)
def test_imc_set_thruster_actuation_round_trip_both_byte_orders(
    tid, value, ts, src, src_ent, dst, dst_ent, big
):
    frame = imc.encode_set_thruster_actuation(
        tid, value, big_endian=big, timestamp=ts, src=src, src_ent=src_ent, dst=dst, dst_ent=dst_ent
    )
    assert frame[:2] == (b'\xfe\x54' if big else b'\x54\xfe')
    t, v, msg = imc.decode_set_thruster_actuation(frame)
    assert (t, v) == (tid, value)
    assert (msg.timestamp, msg.src, msg.src_ent, msg.dst, msg.dst_ent, msg.big_endian) == (
        ts,
        src,
        src_ent,
        dst,
        dst_ent,
        big,
    )
    assert imc.encode(msg) == frame


@SETTINGS
@given(mid=u16, payload=st.binary(max_size=64), ts=timestamps, big=st.booleans())
def test_imc_generic_round_trip(mid, payload, ts, big):
    msg = imc.ImcMessage(mid, payload, ts, 1, 2, 3, 4, big)
    assert imc.decode(imc.encode(msg)) == msg


@SETTINGS
@given(value=st.floats(-1.0, 1.0, width=32).filter(lambda v: v not in (0.0, 1.0, -1.0)))
def test_imc_byte_order_is_not_mixed_up(value):
    """A big-endian frame's payload read little-endian would be garbage; it must not be."""
    be = imc.encode_set_thruster_actuation(3, value, big_endian=True)
    le = imc.encode_set_thruster_actuation(3, value)
    assert (
        imc.decode_set_thruster_actuation(be)[1]
        == imc.decode_set_thruster_actuation(le)[1]
        == value
    )


frames = st.lists(st.tuples(u8, f32_values, st.booleans()), min_size=1, max_size=6)


@SETTINGS
@given(
    good=frames,
    bad=st.tuples(u8, f32_values, st.booleans()),
    corrupt=st.sampled_from(['size', 'crc', 'payload', 'sync', 'cut']),
    data=st.data(),
)
def test_imc_stream_resynchronises_after_a_corrupt_frame(good, bad, corrupt, data):
    """A corrupted frame followed by good frames yields every good frame (the stream decoder
    skips to the next sync word instead of trusting the corrupt frame's size field)."""
    frame = bytearray(imc.encode_set_thruster_actuation(bad[0], bad[1], big_endian=bad[2]))
    big = bad[2]
    if corrupt == 'size':  # bytes 4..5: payload size
        size = data.draw(st.integers(0, 0xFFFF).filter(lambda s: s != 5))
        frame[4:6] = struct.pack('>H' if big else '<H', size)
    elif corrupt == 'crc':
        frame[-1] ^= data.draw(st.integers(1, 255))
    elif corrupt == 'payload':
        i = data.draw(st.integers(20, 24))
        frame[i] ^= data.draw(st.integers(1, 255))
    elif corrupt == 'sync':
        frame[1] ^= data.draw(st.integers(1, 255))
    else:
        frame = frame[: data.draw(st.integers(0, len(frame) - 1))]
    goods = [imc.encode_set_thruster_actuation(t, v, big_endian=b) for t, v, b in good]
    stream = data.draw(st.binary(max_size=8)) + bytes(frame) + b''.join(goods)
    msgs, tail = imc.decode_stream(stream)
    got = [imc.decode_set_thruster_actuation(m)[:2] for m in msgs]
    assert got == [(t, v) for t, v, _ in good]
    assert tail == b''
    # fed byte-wise chunks to the ROV-side decoder: the same good frames come out
    dec = output.ImcDecoder()
    out = []
    cut = data.draw(st.integers(1, 30))
    for k in range(0, len(stream), cut):
        out += dec.feed(stream[k : k + cut])
    assert [(t, v) for t, v, _ in out] == [(t, v) for t, v, _ in good]


def test_imc_stream_with_five_good_frames_behind_a_huge_size_field():
    """The measured failure: a size field corrupted to 0xFFF0 stalled the 5 frames behind it."""
    bad = bytearray(imc.encode_set_thruster_actuation(1, 0.5))
    bad[4:6] = struct.pack('<H', 0xFFF0)
    goods = [imc.encode_set_thruster_actuation(k, 0.1 * k) for k in range(5)]
    msgs, tail = imc.decode_stream(bytes(bad) + b''.join(goods))
    assert [imc.decode_set_thruster_actuation(m)[0] for m in msgs] == [0, 1, 2, 3, 4]
    assert tail == b''
    # a frame that is only incomplete is still waited for
    frame = imc.encode_set_thruster_actuation(9, 0.25)
    msgs, tail = imc.decode_stream(b''.join(goods[:2]) + frame[:15])
    assert len(msgs) == 2 and tail == frame[:15]


@SETTINGS
@given(u=st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=8))
def test_pwm_round_trip(u):
    us = pwm.to_pwm_us(u)
    back = pwm.from_pwm_us(us)
    assert np.all(np.abs(back - np.asarray(u)) <= 0.5 / pwm.PWM_GAIN_US + 1e-12)
    assert np.array_equal(pwm.to_pwm_us(back), us)
    line = output.ThrusterEncoder('pwm', n=len(u)).encode(u)
    assert output.parse_pwm_line(line.decode('ascii')) == [int(x) for x in us]


printable_field = st.text(
    alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x7E, exclude_characters='$!*,'),
    max_size=10,
)


@SETTINGS
@given(
    addr=st.sampled_from(['GPHDT', 'IIXDR', 'PSIMSSB', 'SDDPT']),
    fields=st.lists(printable_field, max_size=14),
    flip=st.integers(1, 255),
)
def test_nmea_checksum_round_trip(addr, fields, flip):
    body = ','.join([addr] + fields)
    line = nmea.with_checksum(body)
    assert line == '$%s*%02X' % (body, nmea.checksum(body))
    sent = nmea.split_sentence(line)
    assert sent.address == addr and sent.fields == tuple(fields) and sent.checksum_present
    bad = line[:-2] + '%02X' % (int(line[-2:], 16) ^ flip)
    with pytest.raises(ParseError, match='checksum'):
        nmea.split_sentence(bad)


@SETTINGS
@given(heading=st.floats(0.0, 359.9), talker=st.sampled_from(['HE', 'GP', 'IN']))
def test_nmea_hdt_round_trip(heading, talker):
    text = '%.2f' % heading
    line = nmea.with_checksum('%sHDT,%s,T' % (talker, text))
    h = nmea.parse_hdt(line)
    assert h.talker == talker and h.heading_deg == float(text)


@SETTINGS
@given(
    body=st.text(
        alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x7E, exclude_characters='*'),
        max_size=40,
    )
)
def test_waterlinked_crc_round_trip(body):
    line = waterlinked.with_crc(body)
    assert line[-3] == '*' and int(line[-2:], 16) == waterlinked.crc8(body.encode('ascii'))


@SETTINGS
@given(vals=st.lists(st.one_of(st.none(), st.floats(-1e5, 1e5)), min_size=1, max_size=6))
def test_xdr_blank_transducers_are_skipped_not_fatal(vals):
    """Blank XDR values are None (not fatal, never a number); the pressure is the first
    non-blank one."""
    groups = []
    for k, v in enumerate(vals):
        groups += ['P', '' if v is None else repr(v), 'P', 'S%d' % k]
    line = nmea.with_checksum('IIXDR,' + ','.join(groups))
    ms = nmea.parse_xdr(line)
    assert [m.value for m in ms] == vals
    present = [v for v in vals if v is not None]
    if present:
        assert nmea.xdr_pressure_pa(line) == present[0]
    else:
        with pytest.raises(ParseError, match='no pressure'):
            nmea.xdr_pressure_pa(line)


# -- the malformed inputs measured on main (each raised something other than ParseError) --------
HUGE = 10**400
MEASURED = [
    (waterlinked.parse_serial, 'wrz,\u00e9*00'),  # UnicodeEncodeError
    (waterlinked.parse_serial, None),  # AttributeError
    (waterlinked.parse_json, '[' * 100000),  # RecursionError
    (waterlinked.parse_json, '{"vx": ' + '1' * 5000 + '}'),  # ValueError (int digits)
    (waterlinked.parse_json, 5),  # TypeError
    (waterlinked.parse_json, json.dumps(dict(POSITION, ts=HUGE))),  # OverflowError
    (waterlinked.parse_json, json.dumps(dict(VELOCITY, covariance=[HUGE] + [0] * 8))),
    (imc.decode, 'abc'),  # TypeError
    (imc.decode, None),  # TypeError
    (imc.decode_stream, -1),  # ValueError
    (bar30.parse_sentence, nmea.with_checksum('PBAR30,' + '9' * 5000 + ',1')),
    (output.parse_pwm_line, nmea.with_checksum('PROVPWM,' + '9' * 5000)),
    (bar30.crc4, [1, 2, 3]),  # ValueError
    (bar30.crc4, None),  # TypeError
    (pwm.to_pwm_us, 'x'),  # ValueError
    (pwm.to_pwm_us, HUGE),  # OverflowError
    (pwm.to_pwm_us, float('nan')),  # was 1500, silently
    (logfile.parse_record, b'1.0 dvl x'),  # TypeError
    (output.ImcDecoder().feed, 'abc'),  # TypeError
    (output.PwmDecoder().feed, 'abc'),  # TypeError
    (lambda x: DvlDecoder('serial').decode(x), None),  # AttributeError
    (lambda x: CompassDecoder().decode(x), None),  # AttributeError
    (
        lambda x: CompassDecoder().decode(x),  # a NaN heading
        nmea.with_checksum('HCHDG,10,1e308,E,1e308,E'),
    ),
]


@pytest.mark.parametrize('fn,arg', MEASURED, ids=[str(i) for i in range(len(MEASURED))])
def test_measured_malformed_inputs_raise_parse_error(fn, arg):
    with pytest.raises(ParseError):
        fn(arg)
