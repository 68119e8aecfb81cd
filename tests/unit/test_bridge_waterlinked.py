"""rov_bridge.waterlinked: DVL A50 JSON and serial wrz/wrp reports."""

import json

import numpy as np
import pytest

from rov_bridge import ParseError
from rov_bridge import waterlinked as wl

WRZ = 'wrz,0.120,-0.400,2.000,y,1.30,1.855,1e-07;0;1.4;0;1.2;0;0.2;0;1e+09,7,14,123.00,1*50'
WRP = 'wrp,49056.809,0.41,0.15,1.23,0.4,53.9,13.0,19.3,0*de'


def crc8_ref(data):
    """Bitwise CRC-8 poly 0x07 init 0 written independently of the module."""
    crc = 0
    for byte in data:
        for i in range(7, -1, -1):
            bit = ((crc >> 7) ^ (byte >> i)) & 1
            crc = ((crc << 1) & 0xFF) ^ (0x07 if bit else 0)
    return crc


@pytest.mark.parametrize('s', [WRZ, WRP])
def test_sample_checksums_recomputed(s):
    body, cs = s.rsplit('*', 1)
    assert crc8_ref(body.encode()) == int(cs, 16) == wl.crc8(body.encode())
    assert wl.with_crc(body) == s


def test_crc8_check_value():
    assert wl.crc8(b'123456789') == 0xF4 == crc8_ref(b'123456789')  # CRC-8/SMBUS check


def test_wrz_sample():
    v = wl.parse_serial(WRZ)
    assert isinstance(v, wl.VelocityReport)
    assert (v.vx, v.vy, v.vz) == pytest.approx((0.12, -0.4, 2.0))
    assert v.valid and v.altitude == pytest.approx(1.30) and v.fom == pytest.approx(1.855)
    np.testing.assert_allclose(v.covariance, [[1e-7, 0, 1.4], [0, 1.2, 0], [0.2, 0, 1e9]])
    assert (v.time_of_validity, v.time_of_transmission, v.time_ms, v.status) == (7, 14, 123.0, 1)
    np.testing.assert_allclose(v.velocity, [0.12, -0.4, 2.0])


def test_wrp_sample():
    p = wl.parse_serial(WRP)
    assert isinstance(p, wl.PositionReport)
    assert (p.ts, p.x, p.y, p.z, p.std) == pytest.approx((49056.809, 0.41, 0.15, 1.23, 0.4))
    assert (p.roll, p.pitch, p.yaw, p.status) == (53.9, 13.0, 19.3, 0)


def test_wrz_invalid_flag_n():
    v = wl.parse_wrz(wl.with_crc(WRZ.rsplit('*', 1)[0].replace(',y,', ',n,')))
    assert not v.valid


@pytest.mark.parametrize('s', [WRZ, WRP])
def test_serial_bad_checksum(s):
    bad = s[:-2] + ('00' if s[-2:] != '00' else '01')
    with pytest.raises(ParseError, match='bad checksum'):
        wl.parse_serial(bad)
    with pytest.raises(ParseError, match='lowercase'):
        wl.parse_serial(s[:-2] + s[-2:].upper() if s[-2:] != s[-2:].upper() else s[:-2] + 'ZZ')
    body = s.rsplit('*', 1)[0]
    with pytest.raises(ParseError, match='bad checksum'):
        wl.parse_serial(body.replace('0.4', '0.5', 1) + s[-3:])


@pytest.mark.parametrize('s', [WRZ, WRP])
@pytest.mark.parametrize('cut', [1, 2, 3, 10])
def test_serial_truncated(s, cut):
    with pytest.raises(ParseError):
        wl.parse_serial(s[:-cut])


@pytest.mark.parametrize(
    'body,reason',
    [
        ('wrp,49056.809,0.41,0.15,1.23,0.4,53.9,13.0,19.3', 'field count'),
        ('wrp,49056.809,0.41,0.15,1.23,0.4,53.9,13.0,19.3,0,0', 'field count'),
        (
            'wrz,0.120,-0.400,2.000,y,1.30,1.855,1e-07;0;1.4;0;1.2;0;0.2;0;1e+09,7,14,123.00',
            'field count',
        ),
        (
            'wrz,0.120,-0.400,2.000,y,1.30,1.855,1e-07;0;1.4;0;1.2;0;0.2;0,7,14,123.00,1',
            'covariance',
        ),
        (
            'wrz,nan,-0.400,2.000,y,1.30,1.855,1e-07;0;1.4;0;1.2;0;0.2;0;1e+09,7,14,123.00,1',
            'not finite',
        ),
        (
            'wrz,0.1,-0.400,2.000,y,1.30,1.855,1e-07;0;nan;0;1.2;0;0.2;0;1e+09,7,14,123.00,1',
            'not finite',
        ),
        (
            'wrz,0.1,-0.400,2.000,x,1.30,1.855,1e-07;0;1;0;1.2;0;0.2;0;1e+09,7,14,123.00,1',
            "'y' or 'n'",
        ),
        ('wrp,49056.809,abc,0.15,1.23,0.4,53.9,13.0,19.3,0', 'not numeric'),
        ('wrp,49056.809,0.41,0.15,NaN,0.4,53.9,13.0,19.3,0', 'not finite'),
        ('wrp,49056.809,0.41,0.15,1.0,0.4,53.9,13.0,19.3,', 'empty'),
    ],
)
def test_serial_malformed_fields(body, reason):
    with pytest.raises(ParseError, match=reason):
        wl.parse_serial(wl.with_crc(body))


VEL = {
    'time': 106.3,
    'vx': -3.1e-05,
    'vy': 0.0016,
    'vz': 0.00096,
    'fom': 0.0023,
    'covariance': [
        [2.1e-06, -9.4e-08, -1.8e-08],
        [-9.4e-08, 2.4e-06, 1.5e-07],
        [-1.8e-08, 1.5e-07, 6.7e-08],
    ],
    'altitude': 0.77,
    'transducers': [
        {
            'id': 0,
            'velocity': 0.001,
            'distance': 0.83,
            'rssi': -39.1,
            'nsd': -99.6,
            'beam_valid': True,
        }
    ],
    'velocity_valid': True,
    'status': 0,
    'format': 'json_v3.1',
    'type': 'velocity',
    'time_of_validity': 1638191471563017,
    'time_of_transmission': 1638191471752336,
}
POS = {
    'ts': 49056.809,
    'x': 0.41,
    'y': 0.15,
    'z': 1.23,
    'std': 0.4,
    'roll': 53.9,
    'pitch': 13.0,
    'yaw': 19.3,
    'type': 'position_local',
    'status': 0,
    'format': 'json_v3.1',
}


def test_json_velocity_and_position():
    v = wl.parse_json(json.dumps(VEL) + '\n')
    assert (v.vx, v.vy, v.vz, v.altitude, v.fom) == (-3.1e-05, 0.0016, 0.00096, 0.77, 0.0023)
    assert v.valid and v.status == 0 and v.format == 'json_v3.1' and len(v.transducers) == 1
    assert v.covariance.shape == (3, 3) and v.time_of_validity == 1638191471563017
    p = wl.parse_json(json.dumps(POS).encode())
    assert (p.x, p.y, p.z, p.yaw, p.status) == (0.41, 0.15, 1.23, 19.3, 0)


@pytest.mark.parametrize(
    'mutate,reason',
    [
        (lambda d: d.pop('vx'), 'missing vx'),
        (lambda d: d.update(vy='fast'), 'not numeric'),
        (lambda d: d.update(vz=float('nan')), 'not finite'),
        (lambda d: d.update(covariance=[[1, 0], [0, 1]]), 'covariance'),
        (lambda d: d.update(velocity_valid='yes'), 'boolean'),
        (lambda d: d.update(type='unknown'), 'unsupported'),
    ],
)
def test_json_velocity_rejected(mutate, reason):
    d = json.loads(json.dumps(VEL))
    mutate(d)
    with pytest.raises(ParseError, match=reason):
        wl.parse_json(json.dumps(d))


def test_json_truncated_and_nan_literal_rejected():
    with pytest.raises(ParseError, match='JSON'):
        wl.parse_json(json.dumps(VEL)[:-5])
    with pytest.raises(ParseError, match='not finite'):
        wl.parse_json(json.dumps(POS).replace('0.41', 'NaN'))
    with pytest.raises(ParseError, match='missing'):
        wl.parse_json(json.dumps({k: v for k, v in POS.items() if k != 'yaw'}))


def test_transducer_entries_are_checked_not_passed_through():
    """Found by the property test (tests/unit/test_bridge_properties.py): 'transducers' entries
    were passed on as received, so [Infinity] gave a NaN and a 300-digit integer a number no
    float holds. Entries are now dicts of their known fields with finite values; anything else is
    skipped, and the velocity next to them is kept."""
    for bad in ([float('inf')], [10**300], ['x', None, [1]]):
        v = wl.parse_json(json.dumps(dict(VEL, transducers=bad)))
        assert v.transducers == () and v.vx == VEL['vx']
    entry = dict(VEL['transducers'][0], rssi=float('nan'), extra='dropped', id=True)
    v = wl.parse_json(json.dumps(dict(VEL, transducers=[entry])))
    (t,) = v.transducers
    assert t == {'velocity': 0.001, 'distance': 0.83, 'nsd': -99.6, 'beam_valid': True}
    v = wl.parse_json(json.dumps(VEL))
    assert v.transducers == (VEL['transducers'][0],)
