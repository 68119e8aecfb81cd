"""rov_bridge.pwm and rov_bridge.bar30."""

import math

import numpy as np
import pytest

from rov_bridge import ParseError, bar30, pwm


def test_pwm_mapping_clip_nan():
    assert pwm.to_pwm_us(0.0) == 1500
    assert pwm.to_pwm_us(1.0) == 1900 and pwm.to_pwm_us(-1.0) == 1100
    assert pwm.to_pwm_us(0.25) == 1600
    assert pwm.to_pwm_us(5.0) == 1900 and pwm.to_pwm_us(-5.0) == 1100
    np.testing.assert_array_equal(pwm.to_pwm_us([0.5, -0.5, 2.0]), [1700, 1300, 1900])
    # non-finite commands are an error, not a silent stop (the encoder zeroes them first)
    for bad in (float('nan'), float('inf'), -float('inf'), [0.5, np.nan], 'x', None):
        with pytest.raises(ParseError):
            pwm.to_pwm_us(bad)
    assert pwm.from_pwm_us(1700) == pytest.approx(0.5)


# MS5837-30BA datasheet worked example
C = [34982, 36352, 20328, 22354, 26646, 26146]
D1, D2 = 4958179, 6815414


def test_bar30_datasheet_example():
    # The datasheet's integer conversion gives TEMP = 1981 (19.81 C) and P = 39998 (3999.8
    # mbar) exactly; the resolution is 0.01 C / 0.1 mbar, so a tolerance of 0.02 C (the
    # earlier test) would have let an off-by-one-count error (1982: truncation instead of the
    # floor) pass. The results are compared exactly (up to the float division by 100 / 10).
    r1 = bar30.compensate(D1, D2, C, second_order=False)
    assert r1.pressure_mbar == pytest.approx(3999.8, abs=1e-9)
    assert r1.temperature_c == pytest.approx(19.81, abs=1e-9)
    r2 = bar30.compensate(D1, D2, C)
    # second order at 19.81 C (< 20 C): Ti = 3 dT^2 / 2^33 = 0, OFFi = 3 (TEMP-2000)^2 / 2 =
    # 541, SENSi = 5 (TEMP-2000)^2 / 8 = 225: the pressure stays at 39998 after the floor
    assert r2.temperature_c == pytest.approx(19.81, abs=1e-9)
    assert r2.pressure_mbar == pytest.approx(3999.8, abs=1e-9)


def test_bar30_second_order_by_hand_integer():
    dT = D2 - C[4] * 256
    assert dT == -5962
    temp = 2000 + (dT * C[5]) // 2**23
    assert temp == 1981
    off = C[1] * 2**16 + (C[3] * dT) // 2**7
    sens = C[0] * 2**15 + (C[2] * dT) // 2**8
    ti, offi, sensi = (
        (3 * dT * dT) // 2**33,
        (3 * (temp - 2000) ** 2) // 2,
        (5 * (temp - 2000) ** 2) // 8,
    )
    assert (ti, offi, sensi) == (0, 541, 225)
    p2 = ((D1 * (sens - sensi)) // 2**21 - (off - offi)) // 2**13
    r2 = bar30.compensate(D1, D2, C)
    assert r2.pressure_mbar == p2 / 10.0 and r2.temperature_c == (temp - ti) / 100.0


def test_bar30_first_order_by_hand():
    dT = D2 - C[4] * 256
    temp = 2000 + dT * C[5] / 2**23
    off = C[1] * 2**16 + C[3] * dT / 2**7
    sens = C[0] * 2**15 + C[2] * dT / 2**8
    p = (D1 * sens / 2**21 - off) / 2**13 / 10.0
    r = bar30.compensate(D1, D2, C, second_order=False)
    assert r.pressure_mbar == pytest.approx(p, abs=0.11)
    assert r.temperature_c == pytest.approx(temp / 100.0, abs=0.011)


def test_bar30_second_order_cold_branch_lowers_pressure():
    d2_cold = D2 - 400000  # well below 20 C
    r1 = bar30.compensate(D1, d2_cold, C, second_order=False)
    r2 = bar30.compensate(D1, d2_cold, C)
    assert r2.temperature_c < 20.0
    assert r2.temperature_c <= r1.temperature_c
    assert r2.pressure_mbar != r1.pressure_mbar


def test_depth_formula():
    assert bar30.depth_m(101300.0) == 0.0
    assert bar30.depth_m(101300.0 + 1029 * 9.80665 * 10, bar30.RHO_SALT) == pytest.approx(10.0)
    r = bar30.compensate(D1, D2, C)
    assert r.depth_m() == pytest.approx((r.pressure_mbar * 100 - 101300) / (997 * 9.80665))
    with pytest.raises(ValueError):
        bar30.depth_m(float('nan'))


@pytest.mark.parametrize(
    'd1,d2,prom,reason',
    [
        (0, D2, C, 'conversion'),
        (D1, 0, C, 'conversion'),
        (1 << 24, D2, C, 'out of range'),
        (D1, D2, C[:5], 'PROM'),
        (D1, D2, C[:5] + [70000], 'out of range'),
        (float('nan'), D2, C, 'integer'),
        (D1, D2, C[:5] + ['x'], 'integer'),
    ],
)
def test_bar30_bad_inputs(d1, d2, prom, reason):
    with pytest.raises(ParseError, match=reason):
        bar30.compensate(d1, d2, prom)


def test_bar30_prom_crc4():
    # C0 bits 11..5 = 0x1A: the 30BA26 version code (an unknown code needs an explicit model)
    words = [0x0343] + C
    crc = bar30.crc4(words)
    ok = [(crc << 12) | 0x0343] + C
    assert bar30.compensate(D1, D2, ok).pressure_mbar == bar30.compensate(D1, D2, C).pressure_mbar
    with pytest.raises(ParseError, match='CRC-4'):
        bar30.compensate(D1, D2, [(((crc + 1) & 0xF) << 12) | 0x0343] + C)
    assert not math.isnan(crc)
