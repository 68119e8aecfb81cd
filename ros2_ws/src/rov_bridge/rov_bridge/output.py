"""Thruster output encodings (pure): normalized commands u in [-1, 1] -> bytes on the link.

* ``imc``: one IMC SetThrusterActuation (id 301) frame per thruster, ``{id: u8, value: fp32}``,
  thruster k (thruster_1..6) -> IMC id ``ids[k]``. Header timestamp: the stamp (s, system time)
  of the thruster command the value comes from, or the time of writing for the zeros of the
  arming / watchdog logic; src / src_ent / dst / dst_ent from the configuration.
* ``pwm``: one line ``$PROVPWM,<us_1>,...,<us_n>*hh\\r\\n`` (NMEA framing, XOR checksum; our
  format, for a microcontroller that drives the Basic ESCs) with us = 1500 + 400 u clipped to
  [1100, 1900] (pwm.py).

``direction`` (+1 / -1 per thruster) flips a thruster whose propeller is mounted reversed; it is
applied before encoding, so the allocator's u stays the thrust direction of the vehicle file.
The decoders are for fake devices, tests and bench tools.
"""

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from rov_bridge import ParseError, imc, nmea, pwm

__all__ = [
    'PROTOCOLS',
    'ThrusterEncoder',
    'ImcDecoder',
    'PwmDecoder',
    'parse_pwm_line',
    'make_decoder',
]

PROTOCOLS = ('imc', 'pwm')
PWM_ADDRESS = 'PROVPWM'


class ThrusterEncoder:
    def __init__(
        self,
        protocol: str = 'imc',
        n: int = 6,
        ids: Optional[Sequence[int]] = None,
        direction: Optional[Sequence[float]] = None,
        src: int = 0,
        src_ent: int = 0xFF,
        dst: int = 0xFFFF,
        dst_ent: int = 0xFF,
    ):
        if protocol not in PROTOCOLS:
            raise ValueError(
                'thruster protocol must be one of %s, got %r' % (list(PROTOCOLS), protocol)
            )
        self.protocol = protocol
        self.n = int(n)
        self.ids = list(range(self.n)) if ids is None else [int(i) for i in ids]
        if (
            len(self.ids) != self.n
            or len(set(self.ids)) != self.n
            or not all(0 <= i <= 255 for i in self.ids)
        ):
            raise ValueError('thruster ids must be %d distinct values in 0..255' % self.n)
        d = np.ones(self.n) if direction is None else np.asarray(direction, dtype=float)
        if d.shape != (self.n,) or not np.all(np.isin(d, (-1.0, 1.0))):
            raise ValueError('thruster direction must be %d values of +1 or -1' % self.n)
        self.direction = d
        self.header = dict(src=int(src), src_ent=int(src_ent), dst=int(dst), dst_ent=int(dst_ent))

    def encode(self, u: Sequence[float], timestamp: float = 0.0) -> bytes:
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (self.n,):
            raise ValueError('need %d thruster commands, got %d' % (self.n, u.size))
        u = np.where(np.isfinite(u), np.clip(u, -1.0, 1.0), 0.0) * self.direction
        if self.protocol == 'imc':
            ts = float(timestamp) if math.isfinite(float(timestamp)) else 0.0
            return b''.join(
                imc.encode_set_thruster_actuation(i, float(v), timestamp=ts, **self.header)
                for i, v in zip(self.ids, u)
            )
        us = pwm.to_pwm_us(u)
        return (
            nmea.with_checksum(PWM_ADDRESS + ',' + ','.join(str(int(x)) for x in us)) + '\r\n'
        ).encode('ascii')


def parse_pwm_line(line) -> List[int]:
    sent = nmea.split_sentence(line)
    if sent.type != PWM_ADDRESS:
        raise ParseError('expected a %s sentence, got %s' % (PWM_ADDRESS, sent.address))
    out = []
    for f in sent.fields:
        if not f.isdigit() or len(f) > 6:  # (and no int() of a huge digit string)
            raise ParseError('%s: %.12r is not a pulse width' % (PWM_ADDRESS, f))
        v = int(f)
        if not pwm.PWM_MIN_US <= v <= pwm.PWM_MAX_US:
            raise ParseError(
                '%s: %d us outside [%d, %d]' % (PWM_ADDRESS, v, pwm.PWM_MIN_US, pwm.PWM_MAX_US)
            )
        out.append(v)
    return out


def _bytes(data) -> bytes:
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ParseError('link data must be bytes, got %s' % type(data).__name__)
    return bytes(data)


class ImcDecoder:
    """Byte stream -> [(thruster id, value, header timestamp)] (what the ROV end does)."""

    def __init__(self):
        self._buf = b''
        self.errors = 0

    def feed(self, data: bytes) -> List[Tuple[int, float, float]]:
        msgs, self._buf = imc.decode_stream(self._buf + _bytes(data))
        out = []
        for m in msgs:
            try:
                tid, v, _ = imc.decode_set_thruster_actuation(m)
            except ParseError:
                self.errors += 1
                continue
            out.append((tid, v, m.timestamp))
        return out


class PwmDecoder:
    """Byte stream -> [(thruster index, normalized value, nan)] from $PROVPWM lines."""

    def __init__(self):
        self._buf = b''
        self.errors = 0

    def feed(self, data: bytes) -> List[Tuple[int, float, float]]:
        self._buf += _bytes(data)
        out = []
        while b'\n' in self._buf:
            line, self._buf = self._buf.split(b'\n', 1)
            try:
                us = parse_pwm_line(line)
            except ParseError:
                self.errors += 1
                continue
            out += [(i, float(pwm.from_pwm_us(v)), float('nan')) for i, v in enumerate(us)]
        return out


def make_decoder(protocol: str):
    return ImcDecoder() if protocol == 'imc' else PwmDecoder()
