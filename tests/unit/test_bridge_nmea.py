"""rov_bridge.nmea: genuine samples (../shared/docs/device-protocols.md) decode; corrupted ones
are rejected."""

import math
from functools import reduce

import pytest

from rov_bridge import ParseError, nmea

PSIMSSB_1 = '$PSIMSSB,180554.432,M44,A,,C,N,M,-61.300,39.017,34.026,0.072,T,0.050576,*47'
PSIMSSB_2 = '$PSIMSSB,083733.036,M17,A,NRy,C,N,F,0.000,0.000,0.000,20.000,T,0.003731,*08'
HDG = '$SDHDG,229.8,,,1.3,E*36'
HDT_1 = '$HEHDT,4.0,T*2B'
HDT_2 = '$GPHDT,274.07,T*03'
MTW = '$INMTW,17.9,C*1B'
GENUINE = [PSIMSSB_1, PSIMSSB_2, HDG, HDT_1, HDT_2, MTW]


def xor(body):
    return reduce(lambda a, b: a ^ b, body.encode(), 0)


@pytest.mark.parametrize('s', GENUINE)
def test_sample_checksums_recomputed_independently(s):
    body, cs = s[1:].rsplit('*', 1)
    assert xor(body) == int(cs, 16)
    assert nmea.checksum(body) == int(cs, 16)
    assert nmea.with_checksum(body) == s


def test_circulated_hchdt_example_with_wrong_checksum_is_rejected():
    assert xor('HCHDT,295.5,T') == 0x22
    with pytest.raises(ParseError, match='bad checksum'):
        nmea.parse_hdt('$HCHDT,295.5,T*2B')
    assert nmea.parse_hdt('$HCHDT,295.5,T*22').heading_deg == pytest.approx(295.5)


def test_psimssb_sample_1():
    f = nmea.parse_psimssb(PSIMSSB_1)
    assert f.time_s == pytest.approx(18 * 3600 + 5 * 60 + 54.432)
    assert f.transponder == 'M44' and f.valid and f.error_code == ''
    assert (f.coord_system, f.orientation, f.filter) == ('C', 'N', 'M')
    assert f.cartesian_north_up
    assert (f.x, f.y, f.depth) == pytest.approx((-61.300, 39.017, 34.026))
    assert f.accuracy == pytest.approx(0.072)
    assert f.info_flag == 'T' and f.info1 == pytest.approx(0.050576) and f.info2 is None


def test_psimssb_sample_2_with_error_code():
    f = nmea.parse(PSIMSSB_2)
    assert isinstance(f, nmea.UsblFix)
    assert f.transponder == 'M17' and f.error_code == 'NRy' and f.filter == 'F'
    assert (f.x, f.y, f.depth, f.accuracy) == pytest.approx((0.0, 0.0, 0.0, 20.0))


def test_psimssb_status_v_and_optional_checksum():
    body = PSIMSSB_1[1:].rsplit('*', 1)[0].replace(',M44,A,', ',M44,V,')
    assert not nmea.parse_psimssb(nmea.with_checksum(body)).valid
    with pytest.raises(ParseError, match='missing checksum'):
        nmea.parse_psimssb('$' + body)
    assert nmea.parse_psimssb('$' + body, require_checksum=False).x == pytest.approx(-61.3)
    with pytest.raises(ParseError, match='status'):
        nmea.parse_psimssb(nmea.with_checksum(body.replace(',M44,V,', ',M44,X,')))


def test_hdg_sample():
    h = nmea.parse_hdg(HDG)
    assert h.talker == 'SD' and h.magnetic_deg == pytest.approx(229.8)
    assert h.deviation_deg is None and h.variation_deg == pytest.approx(1.3)
    assert h.true_deg == pytest.approx(231.1)
    w = nmea.parse_hdg(nmea.with_checksum('HCHDG,10.0,2.0,W,5.0,W'))
    assert (w.deviation_deg, w.variation_deg) == (-2.0, -5.0)
    assert w.true_deg == pytest.approx(3.0)


def test_hdt_samples_and_mtw():
    assert nmea.parse_hdt(HDT_1).heading_deg == pytest.approx(4.0)
    assert nmea.parse_hdt(HDT_2).heading_deg == pytest.approx(274.07)
    assert nmea.parse_hdt(HDT_2).talker == 'GP'
    assert nmea.parse_mtw(MTW).celsius == pytest.approx(17.9)


def test_dpt_and_xdr_built_sentences():
    d = nmea.parse(nmea.with_checksum('SDDPT,12.5,-0.3,100'))
    assert (d.depth_m, d.offset_m, d.max_range_m) == (12.5, -0.3, 100.0)
    d = nmea.parse_dpt(nmea.with_checksum('SDDPT,3.2,'))
    assert d.offset_m is None and d.max_range_m is None
    # a negative depth is well-formed (a sensor at the surface, its offset): no ParseError here,
    # the depth decoder judges it (depth.surface_band_m)
    assert nmea.parse_dpt(nmea.with_checksum('SDDPT,-0.035,')).depth_m == -0.035
    x = nmea.with_checksum('YXXDR,C,12.1,C,TEMP,P,1.2134,B,PRESS')
    ms = nmea.parse_xdr(x)
    assert [m.type for m in ms] == ['C', 'P']
    assert nmea.xdr_pressure_pa(x) == pytest.approx(121340.0)
    assert nmea.xdr_pressure_pa(nmea.with_checksum('YXXDR,P,101325,P,BARO')) == 101325.0
    with pytest.raises(ParseError, match='no pressure'):
        nmea.xdr_pressure_pa(nmea.with_checksum('YXXDR,C,12.1,C,TEMP'))


def _flip_last_digit(s):
    return s[:-1] + ('0' if s[-1] != '0' else '1')


@pytest.mark.parametrize('s', GENUINE)
def test_bad_checksum_rejected(s):
    with pytest.raises(ParseError, match='bad checksum'):
        nmea.parse(_flip_last_digit(s))


@pytest.mark.parametrize('s', GENUINE)
def test_corrupted_body_rejected_by_checksum(s):
    i = s.index(',') + 1
    bad = s[:i] + ('9' if s[i] != '9' else '8') + s[i + 1 :]
    with pytest.raises(ParseError, match='bad checksum'):
        nmea.parse(bad)


@pytest.mark.parametrize('s', GENUINE)
@pytest.mark.parametrize('cut', [1, 3, 8])
def test_truncated_rejected(s, cut):
    with pytest.raises(ParseError):
        nmea.parse(s[:-cut])


@pytest.mark.parametrize(
    'body,reason',
    [
        ('HEHDT,4.0', 'field count'),
        ('HEHDT,4.0,T,1', 'field count'),
        ('SDHDG,229.8,,,1.3', 'field count'),
        ('PSIMSSB,180554.432,M44,A,,C,N,M,-61.300,39.017,34.026,0.072,T,0.050576', 'field count'),
        ('PSIMSSB,180554.432,M44,A,,C,N,M,-61.300,39.017,34.026,0.072,T,0.05,,', 'field count'),
        ('SDDPT', 'field count'),
        ('YXXDR,P,1.0,B', 'field count'),
        ('INMTW,17.9', 'field count'),
    ],
)
def test_wrong_field_count_rejected(body, reason):
    with pytest.raises(ParseError, match=reason):
        nmea.parse(nmea.with_checksum(body))


@pytest.mark.parametrize(
    'body',
    [
        'HEHDT,nan,T',
        'HEHDT,NaN,T',
        'HEHDT,inf,T',
        'HEHDT,abc,T',
        'HEHDT,,T',
        'SDHDG,nan,,,1.3,E',
        'SDHDG,229.8,,,nan,E',
        'PSIMSSB,180554.432,M44,A,,C,N,M,nan,39.017,34.026,0.072,T,0.050576,',
        'PSIMSSB,180554.432,M44,A,,C,N,M,-61.3,39.017,x,0.072,T,0.050576,',
        'PSIMSSB,180554.432,M44,A,,C,N,M,-61.3,,34.0,0.072,T,0.050576,',
        'SDDPT,nan,0.0',
        'YXXDR,P,NaN,B,PRESS',
        'INMTW,nan,C',
    ],
)
def test_nan_and_non_numeric_fields_rejected(body):
    with pytest.raises(ParseError, match='not numeric|not finite|empty'):
        nmea.parse(nmea.with_checksum(body))


@pytest.mark.parametrize(
    'line,reason',
    [
        ('', 'empty'),
        ('HEHDT,4.0,T*2B', 'start'),
        ('$HEHDT,4.0,T*2', 'checksum'),
        ('$HEHDT,4.0,T*ZZ', 'hexadecimal'),
        ('$HEHDT,4.0,T', 'missing checksum'),
        (b'$HE\xffHDT,4.0,T*2B', 'non-ASCII'),
    ],
)
def test_framing_errors_have_reasons(line, reason):
    with pytest.raises(ParseError, match=reason):
        nmea.parse(line)


def test_parse_error_is_value_error_and_bytes_accepted():
    assert issubclass(ParseError, ValueError)
    assert nmea.parse((HDT_2 + '\r\n').encode()).heading_deg == pytest.approx(274.07)
    with pytest.raises(ParseError, match='unsupported'):
        nmea.parse(nmea.with_checksum('GPGGA,1,2'))
    assert not math.isnan(nmea.parse(HDT_1).heading_deg)
