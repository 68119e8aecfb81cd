"""NMEA 0183 framing and the sentences the bridge needs (pure Python, no ROS).

Framing: ``$<talker+type>,<fields...>*hh`` where hh is the XOR of every byte between ``$`` and ``*``
as two hex digits. Parsers: Kongsberg HiPAP/HPR ``$PSIMSSB`` (USBL), ``--HDT`` (true heading),
``--HDG`` (magnetic heading with deviation/variation), ``--DPT`` (depth below transducer),
``--XDR`` (transducer measurements; pressure), ``--MTW`` (water temperature).

Every parser raises :class:`ParseError` (a ``ValueError``) with a reason on a bad checksum, a
truncated sentence, the wrong field count, or non-numeric / NaN / infinite numeric fields, and
nothing but ParseError whatever it is given (numbers: plain decimal ASCII only, see
:func:`rov_bridge.parse_float`).

Division of labour with pynmea2: :func:`split_sentence` has pynmea2 match the sentence grammar
and verify the checksum (``pynmea2.NMEASentence.parse(..., check=True)``). The per-sentence field
checks stay here because pynmea2 is lenient by design: it accepts missing and extra fields
(``HDT`` with one field parses), returns blank numbers as ``None`` and ``nan`` as a number, and
treats ``$PSIMSSB`` as a generic proprietary sentence whose fields it does not know. A bridge
that steers thrusters from these values must refuse all of that, with a reason. The Bar30 raw
sentence ``$PBAR30`` (our own format, see bar30.py) goes through the same framing.
"""

from dataclasses import dataclass
from typing import List, Optional, Tuple

import pynmea2

from rov_bridge import ParseError
from rov_bridge import parse_float as _float

__all__ = [
    'ParseError',
    'checksum',
    'with_checksum',
    'split_sentence',
    'Sentence',
    'parse',
    'UsblFix',
    'parse_psimssb',
    'TrueHeading',
    'parse_hdt',
    'MagneticHeading',
    'parse_hdg',
    'Depth',
    'parse_dpt',
    'XdrMeasurement',
    'parse_xdr',
    'xdr_pressure_pa',
    'WaterTemperature',
    'parse_mtw',
]


def checksum(body: str) -> int:
    """XOR of the bytes of ``body`` (the text between ``$`` and ``*``, exclusive)."""
    c = 0
    for b in body.encode('ascii'):
        c ^= b
    return c


def with_checksum(body: str, start: str = '$') -> str:
    """Build a full sentence from its body (no ``$``/``*``): ``$body*hh``."""
    return '%s%s*%02X' % (start, body, checksum(body))


@dataclass(frozen=True)
class Sentence:
    talker: str  # e.g. 'HE' ('' for proprietary sentences such as PSIMSSB)
    type: str  # e.g. 'HDT', or the whole address for proprietary ones ('PSIMSSB')
    fields: Tuple[str, ...]
    checksum_present: bool

    @property
    def address(self) -> str:
        return self.talker + self.type


def split_sentence(line, require_checksum: bool = True) -> Sentence:
    """Validate framing and checksum and split a sentence into address and fields."""
    if isinstance(line, (bytes, bytearray)):
        try:
            line = bytes(line).decode('ascii')
        except UnicodeDecodeError as e:
            raise ParseError('non-ASCII bytes in sentence: %s' % e) from None
    if not isinstance(line, str):
        raise ParseError('sentence must be str or bytes, got %s' % type(line).__name__)
    s = line.strip('\r\n ')
    if not s:
        raise ParseError('empty sentence')
    if s[0] not in '$!':
        raise ParseError("sentence does not start with '$' or '!': %r" % s[:20])
    if '*' in s:
        body, _, cs = s[1:].rpartition('*')
        if len(cs) != 2:
            raise ParseError('truncated or malformed checksum %r (need two hex digits)' % cs)
        if any(ch not in '0123456789abcdefABCDEF' for ch in cs):
            raise ParseError('checksum %r is not hexadecimal' % cs)
        given = int(cs, 16)
        present = True
    else:
        if require_checksum:
            raise ParseError("missing checksum ('*hh'): truncated sentence?")
        body, present, given = s[1:], False, None
    if any(ord(ch) < 0x20 or ord(ch) > 0x7E for ch in body):
        raise ParseError('control or non-printable character in sentence')
    if present and given != checksum(body):  # (pynmea2 below is not asked without fields)
        raise ParseError(
            'bad checksum: sentence says %02X, computed %02X' % (given, checksum(body))
        )
    try:  # (a body without any field is left to the field-count checks below)
        if ',' in body:
            pynmea2.NMEASentence.parse(
                '$' + body + ('*%02X' % given if present else ''), check=require_checksum
            )
    except pynmea2.ChecksumError:
        raise ParseError(
            'bad checksum: sentence says %02X, computed %02X' % (given, checksum(body))
        ) from None
    except pynmea2.SentenceTypeError:
        pass  # framing and checksum are fine; the type is checked by the caller
    except pynmea2.ParseError as e:
        why = e.args[0][0] if e.args and isinstance(e.args[0], tuple) and e.args[0] else e
        raise ParseError('malformed sentence (pynmea2: %s)' % (why,)) from None
    parts = body.split(',')
    addr = parts[0]
    if not addr or not addr.isalnum():
        raise ParseError('bad address field %r' % addr)
    if addr.startswith('P'):
        talker, typ = '', addr
    else:
        if len(addr) != 5:
            raise ParseError('bad address %r (need 2-char talker + 3-char type)' % addr)
        talker, typ = addr[:2], addr[2:]
    return Sentence(talker, typ, tuple(parts[1:]), present)


def _expect(sent: Sentence, typ: str, counts) -> None:
    if sent.type != typ:
        raise ParseError('expected a %s sentence, got %s' % (typ, sent.address))
    n = len(sent.fields)
    if n not in counts:
        raise ParseError(
            '%s: wrong field count %d (expected %s)'
            % (typ, n, ' or '.join(str(c) for c in sorted(counts)))
        )


def _choice(text: str, name: str, allowed: str, blank_ok: bool = False) -> Optional[str]:
    if text == '' and blank_ok:
        return None
    if len(text) != 1 or text not in allowed:
        raise ParseError('field %s must be one of %s, got %r' % (name, '/'.join(allowed), text))
    return text


def _hhmmss(text: str) -> float:
    """hhmmss.ss -> seconds since midnight."""
    if len(text) < 6 or not text[:6].isdigit():
        raise ParseError('time field is not hhmmss[.ss]: %r' % text)
    h, m = int(text[0:2]), int(text[2:4])
    sec = _float(text[4:], 'time seconds')
    if h > 23 or m > 59 or sec >= 61.0:
        raise ParseError('time field out of range: %r' % text)
    return h * 3600.0 + m * 60.0 + sec


# ---------------------------------------------------------------------------------------------
# Kongsberg HiPAP / HPR $PSIMSSB
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class UsblFix:
    time_s: float  # seconds since midnight (UTC)
    transponder: str  # e.g. 'M44', 'B01'
    valid: bool  # status A (True) / V (False)
    error_code: str  # '' or three characters
    coord_system: str  # C Cartesian, P polar, U UTM, R radians (lat/lon)
    orientation: str  # H vessel heading, N north, E east
    filter: str  # M measured, F filtered, P predicted
    x: float  # Cartesian + N: metres (north for orientation N)
    y: float
    depth: float  # metres
    accuracy: Optional[float]  # expected accuracy (m)
    info_flag: Optional[str]  # N/C/I/D/T/V
    info1: Optional[float]
    info2: Optional[float]

    @property
    def cartesian_north_up(self) -> bool:
        return self.coord_system == 'C' and self.orientation == 'N'


def parse_psimssb(line, require_checksum: bool = True) -> UsblFix:
    """Parse ``$PSIMSSB``. The checksum is optional in the Kongsberg format; pass
    ``require_checksum=False`` to accept sentences without one (a present one is still checked)."""
    sent = split_sentence(line, require_checksum)
    _expect(sent, 'PSIMSSB', {14})
    f = sent.fields
    status = _choice(f[2], 'status', 'AV')
    err = f[3]
    if err not in ('',) and len(err) != 3:
        raise ParseError('PSIMSSB: error code must be blank or 3 characters, got %r' % err)
    if not f[1]:
        raise ParseError('PSIMSSB: transponder code is empty')
    fix = UsblFix(
        time_s=_hhmmss(f[0]),
        transponder=f[1],
        valid=(status == 'A'),
        error_code=err,
        coord_system=_choice(f[4], 'coordinate system', 'CPUR'),
        orientation=_choice(f[5], 'orientation', 'HNE'),
        filter=_choice(f[6], 'filter', 'MFP'),
        x=_float(f[7], 'X'),
        y=_float(f[8], 'Y'),
        depth=_float(f[9], 'depth'),
        accuracy=_float(f[10], 'accuracy', blank_ok=True),
        info_flag=_choice(f[11], 'additional-info flag', 'NCIDTV', blank_ok=True),
        info1=_float(f[12], 'additional value 1', blank_ok=True),
        info2=_float(f[13], 'additional value 2', blank_ok=True),
    )
    return fix


# ---------------------------------------------------------------------------------------------
# Heading
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrueHeading:
    talker: str
    heading_deg: float


def parse_hdt(line, require_checksum: bool = True) -> TrueHeading:
    sent = split_sentence(line, require_checksum)
    _expect(sent, 'HDT', {2})
    if sent.fields[1] != 'T':
        raise ParseError("HDT: reference field must be 'T', got %r" % sent.fields[1])
    h = _float(sent.fields[0], 'heading')
    if not 0.0 <= h <= 360.0:
        raise ParseError('HDT: heading %r out of [0, 360]' % h)
    return TrueHeading(sent.talker, h % 360.0)


@dataclass(frozen=True)
class MagneticHeading:
    talker: str
    magnetic_deg: float
    deviation_deg: Optional[float]  # signed: east positive, west negative; None if blank
    variation_deg: Optional[float]  # signed: east positive, west negative; None if blank

    @property
    def true_deg(self) -> Optional[float]:
        """Magnetic + deviation + variation (deviation blank taken as 0); None without variation."""
        if self.variation_deg is None:
            return None
        return (self.magnetic_deg + (self.deviation_deg or 0.0) + self.variation_deg) % 360.0


def _signed(val: str, hemi: str, name: str) -> Optional[float]:
    v = _float(val, name, blank_ok=True)
    d = _choice(hemi, name + ' direction', 'EW', blank_ok=True)
    if v is None:
        if d is not None:
            raise ParseError('HDG: %s direction given without a value' % name)
        return None
    if d is None:
        raise ParseError('HDG: %s value given without E/W' % name)
    if not abs(v) <= 180.0:  # an angle east or west (1e308 would make the heading NaN)
        raise ParseError('HDG: %s %r out of [-180, 180] degrees' % (name, v))
    return v if d == 'E' else -v


def parse_hdg(line, require_checksum: bool = True) -> MagneticHeading:
    sent = split_sentence(line, require_checksum)
    _expect(sent, 'HDG', {5})
    f = sent.fields
    h = _float(f[0], 'heading')
    if not 0.0 <= h <= 360.0:
        raise ParseError('HDG: heading %r out of [0, 360]' % h)
    return MagneticHeading(
        sent.talker, h % 360.0, _signed(f[1], f[2], 'deviation'), _signed(f[3], f[4], 'variation')
    )


# ---------------------------------------------------------------------------------------------
# Depth, pressure, temperature
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Depth:
    talker: str
    depth_m: float  # below transducer (negative: above the surface, e.g. a sensor offset)
    offset_m: Optional[float]  # + distance transducer->waterline, - transducer->keel
    max_range_m: Optional[float]


def parse_dpt(line, require_checksum: bool = True) -> Depth:
    sent = split_sentence(line, require_checksum)
    _expect(sent, 'DPT', {2, 3})
    f = sent.fields
    # A negative depth is well-formed: a depth sensor at the surface reads a few cm either side
    # of 0 (its offset, waves). Whether it is plausible is the depth decoder's call
    # (inputs.DepthDecoder, depth.surface_band_m), not the protocol's.
    d = _float(f[0], 'depth')
    return Depth(
        sent.talker,
        d,
        _float(f[1], 'offset', blank_ok=True),
        _float(f[2], 'max range', blank_ok=True) if len(f) == 3 else None,
    )


@dataclass(frozen=True)
class XdrMeasurement:
    type: str  # 'P' pressure, 'C' temperature, ...
    value: Optional[float]  # None: the transducer's value field is blank (no reading)
    units: str  # for pressure: 'B' bar, 'P' pascal
    name: str


_PRESSURE_SCALE = {'B': 1e5, 'P': 1.0}


def parse_xdr(line, require_checksum: bool = True) -> List[XdrMeasurement]:
    """Every transducer quadruple (type, value, units, name). A blank value is a transducer
    without a reading: its measurement has ``value=None`` (devices such as a B&G Zeus send
    ``C,,C,AIRTEMP`` next to real readings); an all-blank quadruple is skipped. Neither is
    fatal for the rest of the sentence."""
    sent = split_sentence(line, require_checksum)
    if sent.type != 'XDR':
        raise ParseError('expected a XDR sentence, got %s' % sent.address)
    f = sent.fields
    if len(f) == 0 or len(f) % 4:
        raise ParseError('XDR: wrong field count %d (expected a multiple of 4)' % len(f))
    out = []
    for i in range(0, len(f), 4):
        typ, val, units, name = f[i : i + 4]
        if not (typ or val or units or name):
            continue  # an empty quadruple: nothing there
        if not typ:
            raise ParseError('XDR: transducer type of group %d is empty' % (i // 4))
        m = XdrMeasurement(typ, _float(val, 'XDR value %d' % (i // 4), blank_ok=True), units, name)
        if typ == 'P' and units not in _PRESSURE_SCALE:
            raise ParseError('XDR: pressure units must be B or P, got %r' % units)
        out.append(m)
    return out


def xdr_pressure_pa(line, name: Optional[str] = None, require_checksum: bool = True) -> float:
    """The first pressure (type P) with a reading in an XDR sentence (optionally with transducer
    ``name``), Pa. Blank transducers are skipped; none with a reading is a ParseError."""
    for m in parse_xdr(line, require_checksum):
        if m.type == 'P' and m.value is not None and (name is None or m.name == name):
            return m.value * _PRESSURE_SCALE[m.units]
    raise ParseError(
        'XDR: no pressure measurement%s' % ('' if name is None else ' named %r' % name)
    )


@dataclass(frozen=True)
class WaterTemperature:
    talker: str
    celsius: float


def parse_mtw(line, require_checksum: bool = True) -> WaterTemperature:
    sent = split_sentence(line, require_checksum)
    _expect(sent, 'MTW', {2})
    if sent.fields[1] != 'C':
        raise ParseError("MTW: units must be 'C', got %r" % sent.fields[1])
    return WaterTemperature(sent.talker, _float(sent.fields[0], 'temperature'))


_PARSERS = {
    'PSIMSSB': parse_psimssb,
    'HDT': parse_hdt,
    'HDG': parse_hdg,
    'DPT': parse_dpt,
    'XDR': parse_xdr,
    'MTW': parse_mtw,
}


def parse(line, require_checksum: bool = True):
    """Dispatch on the sentence type; unknown types raise ParseError."""
    sent = split_sentence(line, require_checksum)
    p = _PARSERS.get(sent.type)
    if p is None:
        raise ParseError('unsupported sentence type %s' % sent.address)
    return p(line, require_checksum)
