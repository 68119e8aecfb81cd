"""Water Linked DVL A50/A125 (protocol 2.x): JSON reports over TCP and the serial wrz/wrp forms.

JSON (TCP 16171, one object per line): ``type: "velocity"`` and ``type: "position_local"``.
Serial: ``wrz,vx,vy,vz,valid,altitude,fom,cov(9 ';'-separated),tov,tot,time,status*cc`` and
``wrp,ts,x,y,z,pos_std,roll,pitch,yaw,status*cc``; cc = CRC-8 (poly 0x07, init 0, no reflection,
no final XOR) over everything before ``*``, two lowercase hex digits; computed with crcmod's
predefined ``crc-8`` (CRC-8/SMBUS, check value 0xF4). The field parsing is hand-written: no
library on the package index parses the Water Linked protocol.
Every parser raises :class:`ParseError` with a reason, and nothing else whatever it is given
(malformed, deeply nested or huge-number JSON included).

Water tracking (json_v3.2+): a ``type: "velocity_water"`` report (same fields as ``velocity``)
decodes to a :class:`WaterVelocityReport`, the velocity relative to the water, not the bottom;
the DVL input rejects it (it is no ground velocity).
"""

import json
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import crcmod
import crcmod.predefined
import numpy as np

from rov_bridge import ParseError, parse_float

__all__ = [
    'ParseError',
    'crc8',
    'with_crc',
    'VelocityReport',
    'WaterVelocityReport',
    'PositionReport',
    'parse_json',
    'parse_serial',
    'parse_wrz',
    'parse_wrp',
    'COMMAND_GET_CONFIG',
    'COMMAND_RESET_DEAD_RECKONING',
]

COMMAND_GET_CONFIG = '{"command": "get_config"}\n'
COMMAND_RESET_DEAD_RECKONING = '{"command": "reset_dead_reckoning"}\n'


_crc8_smbus = crcmod.predefined.mkPredefinedCrcFun('crc-8')  # poly 0x07, init 0


def crc8(data: bytes, poly: int = 0x07, init: int = 0x00) -> int:
    """CRC-8, MSB first, no reflection, no final XOR (Water Linked: poly 0x07, init 0)."""
    if poly == 0x07 and init == 0:
        return _crc8_smbus(bytes(data))
    return crcmod.mkCrcFun(0x100 | poly, initCrc=init, rev=False, xorOut=0)(bytes(data))


def with_crc(body: str) -> str:
    return '%s*%02x' % (body, crc8(body.encode('ascii')))


@dataclass(frozen=True)
class VelocityReport:
    vx: float  # m/s, DVL mounted frame
    vy: float
    vz: float
    valid: bool
    altitude: float  # m
    fom: float  # figure of merit, m/s
    covariance: np.ndarray  # 3x3
    time_of_validity: Optional[int]  # Unix us
    time_of_transmission: Optional[int]  # Unix us
    time_ms: float  # ms since the previous report
    status: int  # 0 = ok
    transducers: Tuple[dict, ...] = ()
    format: Optional[str] = None

    @property
    def velocity(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.vz])


@dataclass(frozen=True)
class WaterVelocityReport(VelocityReport):
    """``type: "velocity_water"``: velocity relative to the water mass (water tracking)."""


@dataclass(frozen=True)
class PositionReport:
    ts: float  # s
    x: float  # NED, m
    y: float
    z: float
    std: float  # m
    roll: float  # deg
    pitch: float
    yaw: float
    status: int


def _num(v, name):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParseError('field %s is not numeric: %.40r' % (name, v))
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise ParseError('field %s is not finite: %.40r' % (name, v))
    return f


def _int(v, name):
    f = _num(v, name) if not isinstance(v, str) else parse_float(v, name)
    if isinstance(v, int):
        return int(v)  # exact (a float would round Unix microseconds beyond 2^53)
    if f != int(f):
        raise ParseError('field %s is not an integer: %r' % (name, v))
    return int(f)


def _cov(values, name='covariance'):
    """3x3 nested lists (or 9 flat values) of JSON numbers -> 3x3 array."""
    seq = (list, tuple)
    if (
        isinstance(values, seq)
        and len(values) == 3
        and all(isinstance(r, seq) and len(r) == 3 for r in values)
    ):
        flat = [x for r in values for x in r]
    elif isinstance(values, seq) and len(values) == 9:
        flat = list(values)
    else:
        raise ParseError('%s must have 9 values (3x3), got %.60r' % (name, values))
    return np.array(
        [_num(x, '%s[%d][%d]' % (name, k // 3, k % 3)) for k, x in enumerate(flat)]
    ).reshape(3, 3)


#: the fields of a DVL report's ``transducers`` entry (Water Linked DVL protocol): beam id,
#: velocity (m/s), distance (m), rssi (dBm), nsd (dBm), beam_valid
_TRANSDUCER_NUM = ('velocity', 'distance', 'rssi', 'nsd')


def _transducers(tr):
    """The ``transducers`` list as dicts of its known fields with finite values: diagnostics
    only, so an entry that is not an object is skipped and a bad field dropped (the velocity
    next to it is still good), never a non-finite number passed on."""
    out = []
    for e in tr:
        if not isinstance(e, dict):
            continue
        d = {}
        i = e.get('id')
        if isinstance(i, int) and not isinstance(i, bool) and 0 <= i < 1000:
            d['id'] = i
        for k in _TRANSDUCER_NUM:
            try:
                d[k] = _num(e.get(k), k)
            except ParseError:
                pass  # absent, not a number or not finite: the field is dropped, not the entry
        if isinstance(e.get('beam_valid'), bool):
            d['beam_valid'] = e['beam_valid']
        out.append(d)
    return tuple(out)


def _need(obj, keys, what):
    missing = [k for k in keys if k not in obj]
    if missing:
        raise ParseError('%s report is missing %s' % (what, ', '.join(missing)))


def parse_json(line):
    """Parse one JSON line into a VelocityReport or PositionReport (other types: ParseError)."""
    if isinstance(line, (bytes, bytearray)):
        line = bytes(line).decode('utf-8', errors='replace')
    if not isinstance(line, str):
        raise ParseError('JSON report must be str or bytes, got %s' % type(line).__name__)
    try:
        obj = json.loads(line, parse_constant=lambda c: float('nan'))
    except json.JSONDecodeError as e:
        raise ParseError('invalid or truncated JSON: %s' % e) from None
    except RecursionError:
        raise ParseError('JSON nested too deeply') from None
    except ValueError as e:  # e.g. an integer literal beyond Python's int-string limit
        raise ParseError('invalid JSON: %s' % e) from None
    if not isinstance(obj, dict):
        raise ParseError('JSON report is not an object')
    typ = obj.get('type')
    if typ in ('velocity', 'velocity_water'):
        _need(
            obj,
            ('vx', 'vy', 'vz', 'fom', 'altitude', 'velocity_valid', 'status', 'time', 'covariance'),
            'velocity',
        )
        if not isinstance(obj['velocity_valid'], bool):
            raise ParseError('velocity_valid is not a boolean: %r' % obj['velocity_valid'])
        tr = obj.get('transducers', [])
        if not isinstance(tr, list):
            raise ParseError('transducers is not a list')
        tov = obj.get('time_of_validity')
        tot = obj.get('time_of_transmission')
        fmt = obj.get('format')
        if fmt is not None and not isinstance(fmt, str):
            raise ParseError('format is not a string: %.40r' % (fmt,))
        cls = VelocityReport if typ == 'velocity' else WaterVelocityReport
        return cls(
            vx=_num(obj['vx'], 'vx'),
            vy=_num(obj['vy'], 'vy'),
            vz=_num(obj['vz'], 'vz'),
            valid=obj['velocity_valid'],
            altitude=_num(obj['altitude'], 'altitude'),
            fom=_num(obj['fom'], 'fom'),
            covariance=_cov(obj['covariance']),
            time_of_validity=None if tov is None else _int(tov, 'time_of_validity'),
            time_of_transmission=None if tot is None else _int(tot, 'time_of_transmission'),
            time_ms=_num(obj['time'], 'time'),
            status=_int(obj['status'], 'status'),
            transducers=_transducers(tr),
            format=fmt,
        )
    if typ == 'position_local':
        _need(obj, ('ts', 'x', 'y', 'z', 'std', 'roll', 'pitch', 'yaw', 'status'), 'position_local')
        return PositionReport(
            *(_num(obj[k], k) for k in ('ts', 'x', 'y', 'z', 'std', 'roll', 'pitch', 'yaw')),
            status=_int(obj['status'], 'status'),
        )
    raise ParseError('unsupported report type %r' % (typ,))


def _split_serial(line, prefix, count):
    if isinstance(line, (bytes, bytearray)):
        try:
            line = bytes(line).decode('ascii')
        except UnicodeDecodeError:
            raise ParseError('non-ASCII bytes in serial report') from None
    if not isinstance(line, str):
        raise ParseError('serial report must be str or bytes, got %s' % type(line).__name__)
    if not line.isascii():
        raise ParseError('non-ASCII characters in serial report')
    s = line.strip('\r\n ')
    if '*' not in s:
        raise ParseError("missing checksum ('*cc'): truncated report?")
    body, _, cs = s.rpartition('*')
    if len(cs) != 2 or any(ch not in '0123456789abcdef' for ch in cs):
        raise ParseError('malformed checksum %r (need two lowercase hex digits)' % cs)
    want = crc8(body.encode('ascii'))
    if int(cs, 16) != want:
        raise ParseError('bad checksum: report says %s, computed %02x' % (cs, want))
    parts = body.split(',')
    if parts[0] != prefix:
        raise ParseError('expected a %s report, got %r' % (prefix, parts[0]))
    if len(parts) - 1 != count:
        raise ParseError('%s: wrong field count %d (expected %d)' % (prefix, len(parts) - 1, count))
    return parts[1:]


def parse_wrz(line) -> VelocityReport:
    f = _split_serial(line, 'wrz', 11)
    if f[3] not in ('y', 'n'):
        raise ParseError("wrz: valid must be 'y' or 'n', got %r" % f[3])
    cov = f[6].split(';')
    if len(cov) != 9:
        raise ParseError('wrz: covariance must have 9 values, got %d' % len(cov))
    cov = np.array([parse_float(c, 'covariance[%d]' % i) for i, c in enumerate(cov)]).reshape(3, 3)
    return VelocityReport(
        vx=parse_float(f[0], 'vx'),
        vy=parse_float(f[1], 'vy'),
        vz=parse_float(f[2], 'vz'),
        valid=(f[3] == 'y'),
        altitude=parse_float(f[4], 'altitude'),
        fom=parse_float(f[5], 'fom'),
        covariance=cov,
        time_of_validity=_int(f[7], 'time_of_validity'),
        time_of_transmission=_int(f[8], 'time_of_transmission'),
        time_ms=parse_float(f[9], 'time'),
        status=_int(f[10], 'status'),
    )


def parse_wrp(line) -> PositionReport:
    f = _split_serial(line, 'wrp', 9)
    names = ('ts', 'x', 'y', 'z', 'std', 'roll', 'pitch', 'yaw')
    return PositionReport(
        *(parse_float(v, n) for v, n in zip(f[:8], names)), status=_int(f[8], 'status')
    )


def parse_serial(line):
    s = line.decode('ascii', errors='replace') if isinstance(line, (bytes, bytearray)) else line
    if not isinstance(s, str):
        raise ParseError('serial report must be str or bytes, got %s' % type(line).__name__)
    s = s.lstrip()
    if s.startswith('wrz,'):
        return parse_wrz(line)
    if s.startswith('wrp,'):
        return parse_wrp(line)
    raise ParseError('unsupported serial report %r' % s[:10])
