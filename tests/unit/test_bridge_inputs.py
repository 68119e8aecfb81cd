"""rov_bridge.inputs: raw lines -> measurements in the contract's frames (pure decoders),
on the genuine samples of docs/device-protocols.md and on corrupted variants."""

import json
import math

import numpy as np
import pytest

from rov_bridge import ParseError, bar30, nmea
from rov_bridge import waterlinked as wl
from rov_bridge.frames import DepthCorrection, DvlMounting, HeadingCorrection, UsblFrame
from rov_bridge.inputs import (
    CompassDecoder,
    DepthDecoder,
    DvlDecoder,
    Rejected,
    UsblDecoder,
    address_of,
    check_surface_band,
    resolve_time_of_day,
)
from rov_msgs_py import convert as cv

WRZ = 'wrz,0.120,-0.400,2.000,y,1.30,1.855,1e-07;0;1.4;0;1.2;0;0.2;0;1e+09,7,14,123.00,1*50'
WRP = 'wrp,49056.809,0.41,0.15,1.23,0.4,53.9,13.0,19.3,0*de'
PSIMSSB_1 = '$PSIMSSB,180554.432,M44,A,,C,N,M,-61.300,39.017,34.026,0.072,T,0.050576,*47'
PSIMSSB_2 = '$PSIMSSB,083733.036,M17,A,NRy,C,N,F,0.000,0.000,0.000,20.000,T,0.003731,*08'


def velocity_json(**over):
    d = dict(
        type='velocity',
        time=100.0,
        vx=0.1,
        vy=-0.2,
        vz=0.05,
        fom=0.002,
        covariance=[[1e-4, 0, 0], [0, 1e-4, 0], [0, 0, 1e-4]],
        altitude=3.2,
        transducers=[],
        velocity_valid=True,
        status=0,
        time_of_validity=1700000000123456,
        time_of_transmission=1700000000125000,
        format='json_v3.1',
    )
    d.update(over)
    return json.dumps(d)


def test_address_of():
    assert address_of('$HEHDT,4.0,T*2B') == 'HDT'
    assert address_of(b'$PSIMSSB,1,2*00') == 'PSIMSSB'
    assert address_of('{"type": "velocity"}') == '{'
    assert address_of(WRZ) == 'wrz'
    assert address_of('garbage') == '' and address_of('') == ''


def test_dvl_json_velocity_mounted_and_device_time():
    dec = DvlDecoder('json', DvlMounting([0, 0, 90], [0, 0, 0]))
    m = dec.decode(velocity_json())
    np.testing.assert_allclose(m.value, [0.2, 0.1, 0.05], atol=1e-12)  # x_dvl = body y
    np.testing.assert_allclose(np.diag(m.cov), [1e-4] * 3)
    assert m.device_time == pytest.approx(1700000000.123456)
    assert dec.claims(velocity_json()) and not dec.claims(WRZ)


@pytest.mark.parametrize(
    'over,reason',
    [
        (dict(velocity_valid=False), 'bottom lock'),
        (dict(status=3), 'status 3'),
        (dict(covariance=[[4.0, 0, 0], [0, 1, 0], [0, 0, 1]]), 'covariance too large'),
    ],
)
def test_dvl_rejections(over, reason):
    with pytest.raises(Rejected, match=reason):
        DvlDecoder('json').decode(velocity_json(**over))


@pytest.mark.parametrize(
    'line',
    [velocity_json()[:-5], '{"type": "velocity"}', velocity_json(vx=float('nan')), 'not json'],
)
def test_dvl_malformed(line):
    with pytest.raises(ParseError):
        DvlDecoder('json').decode(line)


def test_dvl_serial_genuine_samples():
    dec = DvlDecoder('serial')
    with pytest.raises(Rejected, match='status 1'):  # genuine wrz: status 1
        dec.decode(WRZ)
    assert dec.decode(WRP) is None and dec.dead_reckoning.yaw == 19.3
    ok = wl.with_crc(WRZ.rsplit('*', 1)[0].rsplit(',', 1)[0].replace('1e+09', '1e-05') + ',0')
    with pytest.raises(Rejected, match='covariance'):  # 1.2 (m/s)^2 on vy: too large
        dec.decode(ok)
    good = wl.with_crc(
        'wrz,0.120,-0.400,0.020,y,1.30,0.002,1e-05;0;0;0;1e-05;0;0;0;1e-05,7,14,123.00,0'
    )
    m = dec.decode(good)
    np.testing.assert_allclose(m.value, [0.12, -0.4, 0.02])
    np.testing.assert_allclose(np.diag(m.cov), [0.005**2] * 3)  # min_sigma floor


def test_usbl_genuine_sample_in_the_transceiver_frame():
    dec = UsblDecoder(UsblFrame([1.0, 2.0, 0.0]))
    m = dec.decode(PSIMSSB_1)
    np.testing.assert_allclose(m.value, [1.0 - 61.3, 2.0 + 39.017, 34.026])
    assert m.sigma == pytest.approx((0.072, 0.3))
    assert m.device_time == pytest.approx(18 * 3600 + 5 * 60 + 54.432)
    with pytest.raises(Rejected, match='error code NRy'):
        dec.decode(PSIMSSB_2)
    with pytest.raises(Rejected, match='transponder M44'):
        UsblDecoder(transponder='B01').decode(PSIMSSB_1)
    body = PSIMSSB_1[1:].rsplit('*', 1)[0]
    with pytest.raises(Rejected, match='predicted'):
        dec.decode(nmea.with_checksum(body.replace(',C,N,M,', ',C,N,P,')))
    with pytest.raises(Rejected, match='coordinate system'):
        dec.decode(nmea.with_checksum(body.replace(',C,N,M,', ',P,N,M,')))
    with pytest.raises(Rejected, match='status V'):
        dec.decode(nmea.with_checksum(body.replace(',M44,A,', ',M44,V,')))
    with pytest.raises(ParseError, match='bad checksum'):
        dec.decode(PSIMSSB_1[:-1] + '8')


def test_compass_decoder_samples():
    dec = CompassDecoder(HeadingCorrection(declination_deg=-3.0))
    assert math.degrees(dec.decode('$HEHDT,4.0,T*2B').value[0]) == pytest.approx(4.0)
    # genuine HDG carries a variation (1.3 E): it wins over the configured declination
    assert math.degrees(dec.decode('$SDHDG,229.8,,,1.3,E*36').value[0]) == pytest.approx(
        231.1 - 360.0
    )
    assert math.degrees(dec.decode(nmea.with_checksum('HCHDG,10.0,,,,')).value[0]) == pytest.approx(
        7.0
    )
    assert dec.decode('$INMTW,17.9,C*1B') is None and dec.water_temperature_c == 17.9
    with pytest.raises(ParseError, match='bad checksum'):
        dec.decode('$HCHDT,295.5,T*2B')


def test_depth_decoder_formats():
    corr = DepthCorrection(1025.0, 101325.0, 101300.0, sensor_z_m=0.1)
    d = DepthDecoder('dpt', corr).decode(nmea.with_checksum('SDDPT,5.1,'))
    assert cv.pressure_to_depth(d.value[0]) == pytest.approx(5.0)
    p_pa = 101300.0 + 1025.0 * 9.80665 * 5.1
    x = DepthDecoder('xdr', corr).decode(nmea.with_checksum('YXXDR,P,%.7f,B,PRESS' % (p_pa / 1e5)))
    assert cv.pressure_to_depth(x.value[0]) == pytest.approx(5.0, abs=1e-6)
    prom = [34982, 36352, 20328, 22354, 26646, 26146]
    d1 = bar30.raw_for_pressure(p_pa / 100.0, prom)
    b = DepthDecoder('bar30', corr, bar30_prom=prom).decode(bar30.sentence(d1, 6815414))
    assert cv.pressure_to_depth(b.value[0]) == pytest.approx(5.0, abs=0.002)  # 0.1 mbar
    with pytest.raises(ParseError, match='not finite'):
        DepthDecoder('dpt', corr).decode(nmea.with_checksum('SDDPT,nan,'))
    with pytest.raises(Rejected, match='outside'):
        DepthDecoder('dpt', corr).decode(nmea.with_checksum('SDDPT,5000,'))
    with pytest.raises(ParseError, match='PROM'):
        DepthDecoder('bar30', corr, bar30_prom=prom[:4])


RHO_G = 1025.0 * 9.80665
PROM = [34982, 36352, 20328, 22354, 26646, 26146]


def _depth_lines(sensor_depth_m, p_surface=101300.0):
    """The same sensor depth reading in the three formats (DPT, XDR bar, Bar30 raw)."""
    p_pa = p_surface + RHO_G * sensor_depth_m
    return {
        'dpt': nmea.with_checksum('SDDPT,%.3f,' % sensor_depth_m),
        'xdr': nmea.with_checksum('YXXDR,P,%.7f,B,PRESS' % (p_pa / 1e5)),
        'bar30': bar30.sentence(bar30.raw_for_pressure(p_pa / 100.0, PROM), 6815414),
    }


@pytest.mark.parametrize('fmt', ['dpt', 'xdr', 'bar30'])
def test_depth_slightly_above_the_surface_is_published_with_its_value(fmt):
    # the issue: 'DPT: negative depth -0.035' at the surface was dropped as malformed
    corr = DepthCorrection(1025.0, 101325.0, 101300.0, sensor_z_m=0.0)
    dec = DepthDecoder(fmt, corr, bar30_prom=PROM)
    tol = 0.002 if fmt == 'bar30' else 1e-6  # Bar30: 0.1 mbar = 1 mm
    for d in (-0.035, -0.05, -0.199, 0.0, 0.02):
        m = dec.decode(_depth_lines(d)[fmt])
        # not clamped: the EKF gets the reading, below the contract atmosphere when negative
        assert cv.pressure_to_depth(m.value[0]) == pytest.approx(d, abs=tol), (fmt, d)
    assert cv.pressure_to_depth(dec.decode(_depth_lines(-0.05)[fmt]).value[0]) < 0.0
    # beyond the band: rejected (well-formed but not a sensor at the surface), with the reason
    with pytest.raises(Rejected, match='surface_band_m = 0.2 m'):
        dec.decode(_depth_lines(-0.25)[fmt])


def test_surface_band_is_a_parameter_on_the_sensor_reading():
    lines = _depth_lines(-0.05)
    with pytest.raises(Rejected, match='surface_band_m = 0.01 m'):
        DepthDecoder('dpt', surface_band_m=0.01).decode(lines['dpt'])
    assert DepthDecoder('dpt', surface_band_m=0.5).decode(_depth_lines(-0.45)['dpt'])
    # the band applies to what the sensor reads, before its lever arm to the CO: a sensor 0.3 m
    # above the CO reading -0.1 m at the surface is inside; the CO is then 0.2 m deep
    corr = DepthCorrection(1025.0, 101325.0, 101300.0, sensor_z_m=-0.3)
    m = DepthDecoder('xdr', corr).decode(_depth_lines(-0.1)['xdr'])
    assert cv.pressure_to_depth(m.value[0]) == pytest.approx(0.2, abs=1e-6)
    # the surface calibration comes first: a sensor whose surface reading is 101800 Pa reads
    # 0 m there, not +0.05 m
    corr = DepthCorrection(1025.0, 101325.0, 101800.0)
    m = DepthDecoder('xdr', corr).decode(_depth_lines(-0.15, p_surface=101800.0)['xdr'])
    assert cv.pressure_to_depth(m.value[0]) == pytest.approx(-0.15, abs=1e-6)
    assert check_surface_band(-0.2) == -0.2 and check_surface_band(3.0) == 3.0
    with pytest.raises(Rejected):
        check_surface_band(-0.2001)
    with pytest.raises(ParseError):
        check_surface_band(float('nan'))
    with pytest.raises(ValueError):
        DepthDecoder('dpt', surface_band_m=-0.1)


def test_pbar30_sentence():
    assert bar30.parse_sentence(bar30.sentence(4958179, 6815414)) == (4958179, 6815414)
    with pytest.raises(ParseError, match='field count'):
        bar30.parse_sentence(nmea.with_checksum('PBAR30,1'))
    with pytest.raises(ParseError, match='integer'):
        bar30.parse_sentence(nmea.with_checksum('PBAR30,1.5,2'))
    with pytest.raises(ParseError, match='out of range'):
        bar30.parse_sentence(nmea.with_checksum('PBAR30,%d,2' % (1 << 24)))
    with pytest.raises(ParseError, match='bad checksum'):
        bar30.parse_sentence(bar30.sentence(4958179, 6815414)[:-1] + '0')
    assert (
        bar30.compensate(
            bar30.raw_for_pressure(3999.8, [34982, 36352, 20328, 22354, 26646, 26146]),
            6815414,
            [34982, 36352, 20328, 22354, 26646, 26146],
        ).pressure_mbar
        == 3999.8
    )


def test_time_of_day_resolution_across_midnight():
    day = 1700000000 - 1700000000 % 86400
    assert resolve_time_of_day(3600.0, day + 3601.0) == day + 3600.0
    assert resolve_time_of_day(86399.5, day + 0.5) == day - 0.5  # fix before midnight
    assert resolve_time_of_day(0.5, day + 86399.0) == day + 86400.5
