"""LSTS IMC (Inter-Module Communication) framing and SetThrusterActuation (pure Python).

Frame: 20-byte header ``<HHHdHBHB`` (sync 0xFE54, message id, payload size, timestamp fp64 s,
src u16, src_ent u8, dst u16, dst_ent u8), payload, CRC-16/ARC (poly 0x8005 reflected = 0xA001,
init 0) over header + payload, little-endian. A frame whose sync reads 0x54FE was written
big-endian; :func:`decode` accepts both.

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

__all__ = ['ParseError', 'SYNC', 'HEADER', 'HEADER_SIZE', 'ID_SET_THRUSTER_ACTUATION',
           'ID_ESTIMATED_STATE', 'ID_DEPTH', 'ID_EULER_ANGLES', 'ID_GROUND_VELOCITY',
           'ID_USBL_FIX', 'crc16_arc', 'ImcMessage', 'encode', 'decode', 'decode_stream',
           'encode_set_thruster_actuation', 'decode_set_thruster_actuation']

SYNC = 0xFE54
HEADER = '<HHHdHBHB'
HEADER_SIZE = struct.calcsize(HEADER)      # 20
CRC_SIZE = 2
BROADCAST_SYS = 0xFFFF
BROADCAST_ENT = 0xFF

ID_EULER_ANGLES = 254
ID_GROUND_VELOCITY = 259
ID_DEPTH = 265
ID_SET_THRUSTER_ACTUATION = 301
ID_ESTIMATED_STATE = 350
ID_USBL_FIX = 892


_crc16_arc = crcmod.predefined.mkPredefinedCrcFun('crc-16')     # CRC-16/ARC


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


def encode(msg: ImcMessage) -> bytes:
    if len(msg.payload) > 0xFFFF:
        raise ValueError('IMC payload too large: %d bytes' % len(msg.payload))
    if not math.isfinite(msg.timestamp):
        raise ValueError('IMC timestamp must be finite')
    try:
        hdr = struct.pack(HEADER, SYNC, msg.msg_id, len(msg.payload), msg.timestamp, msg.src,
                          msg.src_ent, msg.dst, msg.dst_ent)
    except struct.error as e:
        raise ValueError('IMC header field out of range: %s' % e) from None
    body = hdr + bytes(msg.payload)
    return body + struct.pack('<H', crc16_arc(body))


def _decode_one(data: bytes) -> Tuple[ImcMessage, int]:
    if len(data) < HEADER_SIZE + CRC_SIZE:
        raise ParseError('truncated IMC frame: %d bytes, header+CRC need %d'
                         % (len(data), HEADER_SIZE + CRC_SIZE))
    (sync,) = struct.unpack_from('<H', data)
    if sync == SYNC:
        end = '<'
    elif sync == 0x54FE:
        end = '>'
    else:
        raise ParseError('bad IMC sync 0x%04X (expected 0xFE54)' % sync)
    _, mid, size, ts, src, src_ent, dst, dst_ent = struct.unpack_from(end + HEADER[1:], data)
    total = HEADER_SIZE + size + CRC_SIZE
    if len(data) < total:
        raise ParseError('truncated IMC frame: header says %d payload bytes, frame needs %d, '
                         'got %d' % (size, total, len(data)))
    (crc,) = struct.unpack_from(end + 'H', data, HEADER_SIZE + size)
    want = crc16_arc(data[:HEADER_SIZE + size])
    if crc != want:
        raise ParseError('bad IMC CRC: frame says 0x%04X, computed 0x%04X' % (crc, want))
    if not math.isfinite(ts):
        raise ParseError('IMC timestamp is not finite')
    return ImcMessage(mid, bytes(data[HEADER_SIZE:HEADER_SIZE + size]), ts, src, src_ent, dst,
                      dst_ent), total


def decode(data: bytes) -> ImcMessage:
    """Decode exactly one frame; trailing bytes are an error."""
    data = bytes(data)
    msg, n = _decode_one(data)
    if n != len(data):
        raise ParseError('%d trailing bytes after IMC frame' % (len(data) - n))
    return msg


def decode_stream(buf: bytes):
    """Decode every complete frame in ``buf``; returns (messages, unconsumed tail). Garbage before
    a sync word and frames with a bad CRC are skipped."""
    buf = bytes(buf)
    out, i = [], 0
    syncs = (b'\x54\xfe', b'\xfe\x54')
    while True:
        cands = [j for j in (buf.find(s, i) for s in syncs) if j >= 0]
        if not cands:
            return out, buf[max(i, len(buf) - 1):] if buf[-1:] in (b'\x54', b'\xfe') else b''
        j = min(cands)
        try:
            msg, n = _decode_one(buf[j:])
        except ParseError as e:
            if str(e).startswith('truncated'):
                return out, buf[j:]
            i = j + 1
            continue
        out.append(msg)
        i = j + n


def encode_set_thruster_actuation(thruster_id: int, value: float, **header) -> bytes:
    if not 0 <= int(thruster_id) <= 255:
        raise ValueError('thruster id must be a u8, got %r' % thruster_id)
    value = float(value)
    if not math.isfinite(value):
        raise ValueError('thruster actuation must be finite, got %r' % value)
    value = min(1.0, max(-1.0, value))
    return encode(ImcMessage(ID_SET_THRUSTER_ACTUATION, struct.pack('<Bf', thruster_id, value),
                             **header))


def decode_set_thruster_actuation(data) -> Tuple[int, float, ImcMessage]:
    """Frame bytes (or an already-decoded ImcMessage) -> (thruster id, value, message)."""
    msg = data if isinstance(data, ImcMessage) else decode(data)
    if msg.msg_id != ID_SET_THRUSTER_ACTUATION:
        raise ParseError('not a SetThrusterActuation (id %d, expected %d)'
                         % (msg.msg_id, ID_SET_THRUSTER_ACTUATION))
    if len(msg.payload) != 5:
        raise ParseError('SetThrusterActuation payload must be 5 bytes, got %d' % len(msg.payload))
    tid, value = struct.unpack('<Bf', msg.payload)
    if not math.isfinite(value):
        raise ParseError('SetThrusterActuation value is not finite')
    if not -1.0 <= value <= 1.0:
        raise ParseError('SetThrusterActuation value %r outside [-1, 1]' % value)
    return tid, value, msg
