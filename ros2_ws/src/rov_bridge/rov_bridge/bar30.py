"""Blue Robotics Bar30 (TE MS5837-30BA): raw D1/D2 + PROM C1..C6 -> pressure, temperature, depth.

First- and second-order compensation per the MS5837-30BA datasheet (integer arithmetic, floor
division by powers of two; pressure resolution 0.1 mbar). depth = (P_Pa - 101300)/(rho*g).

Wire format (ours: the sensor sits on the vehicle's I2C bus, so a companion computer forwards
its raw conversions to the topside): ``$PBAR30,<D1>,<D2>*hh`` with the NMEA XOR checksum, one
line per conversion; the PROM words C0..C6 (read once at power-up, CRC-4 in C0) are in the
bridge configuration (``depth.bar30_prom``). :func:`raw_for_pressure` inverts the conversion
for fake devices and tests.

MS5837 variants: the -02BA (Bar02) has its own formulas (OFF = C2 2^17 + C4 dT/2^6, SENS = C1 2^16
+ C3 dT/2^7, P = (D1 SENS/2^21 - OFF)/2^15 in 0.01 mbar; second order only below 20 C) and
reading its PROM as a 30BA's gives a pressure 20 times too high. PROM word C0 carries the CRC-4
(bits 15..12) and the product version (bits 11..5): 0x1A = 30BA26, 0x00 = 02BA01, 0x15 = 02BA21
(the codes of TE's datasheets, as Blue Robotics' ms5837 libraries read them). So with C0..C6 the
model is read from the PROM (an unknown version code is a ParseError unless ``model`` is given;
a ``model`` that contradicts the code is a ParseError). With C1..C6 only, the PROM cannot tell
the variants apart: the model is then ``model``, default '30BA' (this module's sensor) - pass
``model='02BA'`` (or the 7 words) for a Bar02.
"""

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from rov_bridge import ParseError

__all__ = [
    'ParseError',
    'G',
    'RHO_FRESH',
    'RHO_SALT',
    'P_ATM_PA',
    'Bar30Reading',
    'compensate',
    'depth_m',
    'crc4',
    'MODELS',
    'PROM_VERSIONS',
    'prom_model',
    'parse_sentence',
    'sentence',
    'raw_for_pressure',
]

G = 9.80665
RHO_FRESH = 997.0
RHO_SALT = 1029.0
P_ATM_PA = 101300.0


@dataclass(frozen=True)
class Bar30Reading:
    pressure_mbar: float
    temperature_c: float

    @property
    def pressure_pa(self) -> float:
        return self.pressure_mbar * 100.0

    def depth_m(self, rho: float = RHO_FRESH) -> float:
        return depth_m(self.pressure_pa, rho)


def _tdiv(a: int, b: int) -> int:
    """Division by a power of two as an arithmetic right shift (floor), which reproduces the
    datasheet's worked example (TEMP = 1981 for dT = -5962)."""
    return a // b


def _check_int(v, name, bits):
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and math.isfinite(v) and v == int(v):
            v = int(v)
        else:
            raise ParseError('%s must be an integer, got %r' % (name, v))
    if not 0 <= v < (1 << bits):
        raise ParseError('%s = %d out of range for %d bits' % (name, v, bits))
    return v


def _words(prom, first: int):
    """PROM words (16-bit integers) from a sequence; ParseError for anything else."""
    if isinstance(prom, (str, bytes, bytearray)) or not hasattr(prom, '__len__'):
        raise ParseError('PROM must be a sequence of integers, got %s' % type(prom).__name__)
    return [_check_int(w, 'C%d' % (i + first), 16) for i, w in enumerate(prom)]


def crc4(prom: Sequence[int]) -> int:
    """MS5837 PROM CRC-4 (datasheet). ``prom`` is the 7 words C0..C6; the CRC is C0 >> 12."""
    if (
        not isinstance(prom, (str, bytes, bytearray))
        and hasattr(prom, '__len__')
        and len(prom) != 7
    ):
        raise ParseError('need 7 PROM words C0..C6, got %d' % len(prom))
    n = _words(prom, 0) + [0]
    if len(n) != 8:
        raise ParseError('need 7 PROM words C0..C6')
    n[0] &= 0x0FFF
    rem = 0
    for cnt in range(16):
        rem ^= (n[cnt >> 1] & 0x00FF) if cnt & 1 else (n[cnt >> 1] >> 8)
        for _ in range(8):
            rem = ((rem << 1) ^ 0x3000) if rem & 0x8000 else (rem << 1)
            rem &= 0xFFFF
    return (rem >> 12) & 0xF


MODELS = ('30BA', '02BA')
#: PROM C0 version code (bits 11..5) -> model
PROM_VERSIONS = {0x1A: '30BA', 0x00: '02BA', 0x15: '02BA'}


def prom_model(prom: Sequence[int]) -> Optional[str]:
    """The model ('30BA' / '02BA') a 7-word PROM C0..C6 names in C0, None for an unknown
    version code (the CRC-4 is not checked here)."""
    words = _words(prom, 0)
    if len(words) != 7:
        raise ParseError('need 7 PROM words C0..C6 to read the model, got %d' % len(words))
    return PROM_VERSIONS.get((words[0] >> 5) & 0x7F)


def compensate(
    d1: int, d2: int, prom: Sequence[int], second_order: bool = True, model: Optional[str] = None
) -> Bar30Reading:
    """``prom`` is C1..C6 (6 values) or C0..C6 (7 values, C0 carries the CRC, checked, and the
    model). ``model``: '30BA' or '02BA'; None: from C0 (7 words) or '30BA' (6 words)."""
    if model is not None and model not in MODELS:
        raise ParseError('MS5837 model must be one of %s, got %r' % (list(MODELS), model))
    if isinstance(prom, (str, bytes, bytearray)) or not hasattr(prom, '__len__'):
        raise ParseError('PROM must be a sequence of integers, got %s' % type(prom).__name__)
    if len(prom) == 7:
        words = _words(prom, 0)
        if crc4(words) != words[0] >> 12:
            raise ParseError(
                'PROM CRC-4 mismatch: C0 says %d, computed %d' % (words[0] >> 12, crc4(words))
            )
        named = prom_model(words)
        if named is None and model is None:
            raise ParseError(
                'PROM C0 version code 0x%02X is not a known MS5837 (30BA26 0x1A, '
                '02BA01 0x00, 02BA21 0x15): give the model explicitly' % ((words[0] >> 5) & 0x7F)
            )
        if named is not None and model is not None and named != model:
            raise ParseError(
                'PROM C0 names an MS5837-%s, the configured model is %s' % (named, model)
            )
        model = model or named
        c = words
    elif len(prom) == 6:
        c = [0] + _words(prom, 1)
    else:
        raise ParseError('PROM must be C1..C6 (6 values) or C0..C6 (7), got %d' % len(prom))
    d1 = _check_int(d1, 'D1', 24)
    d2 = _check_int(d2, 'D2', 24)
    if d1 == 0 or d2 == 0:
        raise ParseError('D1/D2 is 0: conversion not finished or ADC read too early')
    if model == '02BA':
        return _compensate_02ba(d1, d2, c, second_order)
    dT = d2 - c[5] * 256
    temp = 2000 + _tdiv(dT * c[6], 1 << 23)
    off = c[2] * (1 << 16) + _tdiv(c[4] * dT, 1 << 7)
    sens = c[1] * (1 << 15) + _tdiv(c[3] * dT, 1 << 8)
    if second_order:
        if temp < 2000:
            ti = _tdiv(3 * dT * dT, 1 << 33)
            offi = _tdiv(3 * (temp - 2000) ** 2, 2)
            sensi = _tdiv(5 * (temp - 2000) ** 2, 8)
            if temp < -1500:
                offi += 7 * (temp + 1500) ** 2
                sensi += 4 * (temp + 1500) ** 2
        else:
            ti = _tdiv(2 * dT * dT, 1 << 37)
            offi = _tdiv((temp - 2000) ** 2, 16)
            sensi = 0
        off -= offi
        sens -= sensi
        temp -= ti
    p = _tdiv(_tdiv(d1 * sens, 1 << 21) - off, 1 << 13)  # 0.1 mbar
    return Bar30Reading(pressure_mbar=p / 10.0, temperature_c=temp / 100.0)


def _compensate_02ba(d1: int, d2: int, c, second_order: bool) -> Bar30Reading:
    """MS5837-02BA (datasheet): pressure resolution 0.01 mbar; second order below 20 C only."""
    dT = d2 - c[5] * 256
    temp = 2000 + _tdiv(dT * c[6], 1 << 23)
    off = c[2] * (1 << 17) + _tdiv(c[4] * dT, 1 << 6)
    sens = c[1] * (1 << 16) + _tdiv(c[3] * dT, 1 << 7)
    if second_order and temp < 2000:
        off -= _tdiv(31 * (temp - 2000) ** 2, 8)
        sens -= _tdiv(63 * (temp - 2000) ** 2, 32)
        temp -= _tdiv(11 * dT * dT, 1 << 35)
    p = _tdiv(_tdiv(d1 * sens, 1 << 21) - off, 1 << 15)  # 0.01 mbar
    return Bar30Reading(pressure_mbar=p / 100.0, temperature_c=temp / 100.0)


def depth_m(pressure_pa: float, rho: float = RHO_FRESH) -> float:
    if not (math.isfinite(pressure_pa) and math.isfinite(rho)) or rho <= 0:
        raise ValueError('pressure and density must be finite, density > 0')
    return (pressure_pa - P_ATM_PA) / (rho * G)


def parse_sentence(line, require_checksum: bool = True):
    """``$PBAR30,D1,D2*hh`` -> (D1, D2) as integers (checksum, field count, range checked)."""
    from rov_bridge import nmea

    sent = nmea.split_sentence(line, require_checksum)
    if sent.type != 'PBAR30':
        raise ParseError('expected a PBAR30 sentence, got %s' % sent.address)
    if len(sent.fields) != 2:
        raise ParseError('PBAR30: wrong field count %d (expected 2)' % len(sent.fields))
    out = []
    for name, f in zip(('D1', 'D2'), sent.fields):
        if not (f.isdigit() and f.isascii()):
            raise ParseError('PBAR30: %s is not a non-negative integer: %r' % (name, f))
        if len(f.lstrip('0')) > 8:  # (also keeps int() off huge digit strings)
            raise ParseError('PBAR30: %s = %.12s... out of range for 24 bits' % (name, f))
        out.append(_check_int(int(f), name, 24))
    return out[0], out[1]


def sentence(d1: int, d2: int) -> str:
    from rov_bridge import nmea

    return nmea.with_checksum('PBAR30,%d,%d' % (int(d1), int(d2)))


def raw_for_pressure(
    pressure_mbar: float,
    prom: Sequence[int],
    d2: int = 6815414,
    second_order: bool = True,
    model: Optional[str] = None,
) -> int:
    """The D1 whose conversion (with ``d2`` and the PROM) is closest to ``pressure_mbar``
    (bisection: the pressure grows monotonically with D1)."""
    lo, hi = 1, (1 << 24) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if compensate(mid, d2, prom, second_order, model).pressure_mbar < pressure_mbar:
            lo = mid
        else:
            hi = mid
    plo = compensate(lo, d2, prom, second_order, model).pressure_mbar
    phi = compensate(hi, d2, prom, second_order, model).pressure_mbar
    return lo if abs(plo - pressure_mbar) <= abs(phi - pressure_mbar) else hi
