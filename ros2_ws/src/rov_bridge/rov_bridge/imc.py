"""LSTS IMC (Inter-Module Communication) framing and SetThrusterActuation (pure Python).

Frame: 20-byte header ``<HHHdHBHB`` (sync 0xFE54, message id, payload size, timestamp fp64 s,
src u16, src_ent u8, dst u16, dst_ent u8), payload, CRC-16/ARC (poly 0x8005 reflected = 0xA001,
init 0) over header + payload. IMC allows either byte order: the sender writes the whole frame
(header, payload fields and CRC) in its own order, and the sync number tells which (bytes
``54 FE``: little-endian, ``FE 54``: big-endian, as LSTS/pyimclsts writes by default).
:func:`decode` accepts both and records the order in :attr:`ImcMessage.big_endian` (payload
decoders such as :func:`decode_set_thruster_actuation` unpack the payload in that order);
:func:`encode` writes little-endian unless the message says ``big_endian=True``.

:func:`decode_stream` resynchronises: a candidate frame is taken only when its CRC-16 checks;
otherwise (bad CRC, or a header whose size field promises more bytes than a later CRC-valid frame
leaves room for) the decoder skips to the next sync word instead of trusting the size.
Every decoder raises only :class:`ParseError`, whatever it is given.

The CRC is crcmod's predefined ``crc-16`` (= CRC-16/ARC, check value 0xBB3D). The framing is
written here by hand: the IMC libraries on the package index (pyimclsts, imcpy) generate their
message classes from the IMC XML at install time or need a C++ build, which is a lot of weight
for one 5-byte message; the header layout is 8 lines of ``struct``.
"""

import math
import struct
from dataclasses import dataclass
from typing import Tuple

import crcmod.predefined

from rov_bridge import ParseError

__all__ = [
    'ParseError',
    'SYNC',
    'HEADER',
    'HEADER_SIZE',
    'ID_SET_THRUSTER_ACTUATION',
    'ID_ESTIMATED_STATE',
    'ID_DEPTH',
    'ID_EULER_ANGLES',
    'ID_GROUND_VELOCITY',
    'ID_USBL_FIX',
    'crc16_arc',
    'ImcMessage',
    'encode',
    'decode',
    'decode_stream',
    'encode_set_thruster_actuation',
    'decode_set_thruster_actuation',
]

SYNC = 0xFE54
HEADER = '<HHHdHBHB'
HEADER_SIZE = struct.calcsize(HEADER)  # 20
CRC_SIZE = 2
BROADCAST_SYS = 0xFFFF
BROADCAST_ENT = 0xFF

ID_EULER_ANGLES = 254
ID_GROUND_VELOCITY = 259
ID_DEPTH = 265
ID_SET_THRUSTER_ACTUATION = 301
ID_ESTIMATED_STATE = 350
ID_USBL_FIX = 892


_crc16_arc = crcmod.predefined.mkPredefinedCrcFun('crc-16')  # CRC-16/ARC


def crc16_arc(data: bytes, crc: int = 0) -> int:
    """CRC-16/ARC of ``data`` (``crc``: running value of the bytes before, for chunked data)."""
    return _crc16_arc(bytes(data), crc)


@dataclass(frozen=True)
class ImcMessage:
    msg_id: int
    payload: bytes
    timestamp: float = 0.0
    src: int = 0
    src_ent: int = BROADCAST_ENT
    dst: int = BROADCAST_SYS
    dst_ent: int = BROADCAST_ENT
    big_endian: bool = False  # byte order of the frame (header, payload and CRC)

    @property
    def byte_order(self) -> str:
        """``struct`` prefix of the frame's byte order ('>' or '<'), for payload fields."""
        return '>' if self.big_endian else '<'


def encode(msg: ImcMessage) -> bytes:
    """One frame, in the byte order of ``msg.big_endian`` (``msg.payload`` must already be in
    that order: see :func:`encode_set_thruster_actuation`)."""
    if len(msg.payload) > 0xFFFF:
        raise ValueError('IMC payload too large: %d bytes' % len(msg.payload))
    if not math.isfinite(msg.timestamp):
        raise ValueError('IMC timestamp must be finite')
    end = msg.byte_order
    try:
        hdr = struct.pack(
            end + HEADER[1:],
            SYNC,
            msg.msg_id,
            len(msg.payload),
            msg.timestamp,
            msg.src,
            msg.src_ent,
            msg.dst,
            msg.dst_ent,
        )
    except struct.error as e:
        raise ValueError('IMC header field out of range: %s' % e) from None
    body = hdr + bytes(msg.payload)
    return body + struct.pack(end + 'H', crc16_arc(body))


def _bytes(data, what='IMC frame') -> bytes:
    """bytes / bytearray / memoryview -> bytes; anything else is a ParseError (``bytes(5)``
    would be five zero bytes, ``bytes(10**12)`` a MemoryError)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ParseError('%s must be bytes, got %s' % (what, type(data).__name__))
    return bytes(data)


class _Truncated(ParseError):
    """The frame at this position may still be complete once more bytes arrive."""


def _decode_one(data: bytes, pos: int = 0) -> Tuple[ImcMessage, int]:
    """The frame at ``data[pos:]`` -> (message, its length). Raises _Truncated (a ParseError)
    when more bytes are needed, ParseError when it is not a frame."""
    avail = len(data) - pos
    if avail < HEADER_SIZE + CRC_SIZE:
        raise _Truncated(
            'truncated IMC frame: %d bytes, header+CRC need %d' % (avail, HEADER_SIZE + CRC_SIZE)
        )
    (sync,) = struct.unpack_from('<H', data, pos)
    if sync == SYNC:
        end = '<'
    elif sync == 0x54FE:
        end = '>'
    else:
        raise ParseError('bad IMC sync 0x%04X (expected 0xFE54)' % sync)
    _, mid, size, ts, src, src_ent, dst, dst_ent = struct.unpack_from(end + HEADER[1:], data, pos)
    total = HEADER_SIZE + size + CRC_SIZE
    if avail < total:
        raise _Truncated(
            'truncated IMC frame: header says %d payload bytes, frame needs %d, '
            'got %d' % (size, total, avail)
        )
    (crc,) = struct.unpack_from(end + 'H', data, pos + HEADER_SIZE + size)
    want = crc16_arc(data[pos : pos + HEADER_SIZE + size])
    if crc != want:
        raise ParseError('bad IMC CRC: frame says 0x%04X, computed 0x%04X' % (crc, want))
    if not math.isfinite(ts):
        raise ParseError('IMC timestamp is not finite')
    return ImcMessage(
        mid,
        bytes(data[pos + HEADER_SIZE : pos + HEADER_SIZE + size]),
        ts,
        src,
        src_ent,
        dst,
        dst_ent,
        end == '>',
    ), total


def decode(data: bytes) -> ImcMessage:
    """Decode exactly one frame (either byte order); trailing bytes are an error."""
    data = _bytes(data)
    msg, n = _decode_one(data)
    if n != len(data):
        raise ParseError('%d trailing bytes after IMC frame' % (len(data) - n))
    return msg


_SYNCS = (b'\x54\xfe', b'\xfe\x54')


def _next_sync(buf: bytes, i: int) -> int:
    cands = [j for j in (buf.find(s, i) for s in _SYNCS) if j >= 0]
    return min(cands) if cands else -1


def _complete_frame_after(buf: bytes, i: int) -> int:
    """Where the first complete, CRC-valid frame at or after ``i`` starts, -1 if none."""
    j = _next_sync(buf, i)
    while j >= 0:
        try:
            _decode_one(buf, j)
            return j
        except ParseError:
            j = _next_sync(buf, j + 1)
    return -1


def decode_stream(buf: bytes):
    """Decode every complete frame in ``buf`` (either byte order, mixed); returns (messages,
    unconsumed tail). Garbage before a sync word and frames with a bad CRC are skipped. An
    incomplete frame at the end is kept as the tail, unless a complete CRC-valid frame follows
    its sync word: then its size field is corrupt (a real frame cannot contain a later one), and
    the decoder resynchronises on the next sync word instead of waiting for the promised bytes."""
    buf = _bytes(buf, 'IMC stream')
    out, i = [], 0
    good = -1  # a complete CRC-valid frame found ahead (cached: the scan is linear)
    while True:
        j = _next_sync(buf, i)
        if j < 0:
            return out, buf[max(i, len(buf) - 1) :] if buf[-1:] in (b'\x54', b'\xfe') else b''
        try:
            msg, n = _decode_one(buf, j)
        except _Truncated:
            if good <= j:
                good = _complete_frame_after(buf, j + 1)
            if good < 0:
                return out, buf[j:]
            i = j + 1
            continue
        except ParseError:
            i = j + 1
            continue
        out.append(msg)
        i = j + n


def encode_set_thruster_actuation(
    thruster_id: int, value: float, big_endian: bool = False, **header
) -> bytes:
    """One SetThrusterActuation frame; ``big_endian`` selects the byte order of the whole frame
    (default little-endian); ``header``: timestamp, src, src_ent, dst, dst_ent."""
    if not 0 <= int(thruster_id) <= 255:
        raise ValueError('thruster id must be a u8, got %r' % thruster_id)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('thruster actuation must be finite, got %r' % value)
    value = min(1.0, max(-1.0, value))
    end = '>' if big_endian else '<'
    return encode(
        ImcMessage(
            ID_SET_THRUSTER_ACTUATION,
            struct.pack(end + 'Bf', int(thruster_id), value),
            big_endian=bool(big_endian),
            **header,
        )
    )


def decode_set_thruster_actuation(data) -> Tuple[int, float, ImcMessage]:
    """Frame bytes (or an already-decoded ImcMessage) -> (thruster id, value, message); the
    payload is read in the frame's byte order."""
    msg = data if isinstance(data, ImcMessage) else decode(data)
    if msg.msg_id != ID_SET_THRUSTER_ACTUATION:
        raise ParseError(
            'not a SetThrusterActuation (id %d, expected %d)'
            % (msg.msg_id, ID_SET_THRUSTER_ACTUATION)
        )
    if not isinstance(msg.payload, (bytes, bytearray)) or len(msg.payload) != 5:
        raise ParseError(
            'SetThrusterActuation payload must be 5 bytes, got %r'
            % (
                len(msg.payload)
                if isinstance(msg.payload, (bytes, bytearray))
                else type(msg.payload).__name__
            )
        )
    tid, value = struct.unpack(msg.byte_order + 'Bf', msg.payload)
    if not math.isfinite(value):
        raise ParseError('SetThrusterActuation value is not finite')
    if not -1.0 <= value <= 1.0:
        raise ParseError('SetThrusterActuation value %r outside [-1, 1]' % value)
    return tid, value, msg
