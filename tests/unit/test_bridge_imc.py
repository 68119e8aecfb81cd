"""rov_bridge.imc: CRC-16/ARC, framing round trip, SetThrusterActuation and the notes' vector."""

import struct

import pytest

from rov_bridge import ParseError, imc

VECTOR = bytes.fromhex('54fe2d01050000000040fc54d9410100ffffffff020000803e37e3')


def test_crc16_arc_check_value():
    assert imc.crc16_arc(b'123456789') == 0xBB3D
    assert imc.crc16_arc(b'') == 0


def test_vector_decodes_to_thruster_2_quarter():
    hdr = struct.unpack('<HHHdHBHB', VECTOR[:20])
    assert hdr[0] == 0xFE54 and hdr[1] == 301 and hdr[2] == 5
    assert imc.crc16_arc(VECTOR[:-2]) == struct.unpack('<H', VECTOR[-2:])[0]
    tid, value, msg = imc.decode_set_thruster_actuation(VECTOR)
    assert tid == 2 and value == 0.25
    assert (msg.timestamp, msg.src, msg.src_ent, msg.dst, msg.dst_ent) == (
        1.7e9,
        1,
        255,
        0xFFFF,
        255,
    )


def test_vector_reencodes_bit_exact():
    assert (
        imc.encode_set_thruster_actuation(
            2, 0.25, timestamp=1.7e9, src=1, src_ent=255, dst=0xFFFF, dst_ent=255
        )
        == VECTOR
    )


@pytest.mark.parametrize('tid,val', [(0, 0.0), (5, -1.0), (255, 1.0), (7, 0.3333)])
def test_round_trip(tid, val):
    frame = imc.encode_set_thruster_actuation(tid, val, timestamp=123.456, src=0x22, dst=0x33)
    t, v, msg = imc.decode_set_thruster_actuation(frame)
    assert t == tid and v == pytest.approx(val, abs=1e-7)
    assert msg.timestamp == 123.456 and msg.src == 0x22 and msg.dst == 0x33
    generic = imc.ImcMessage(350, bytes(range(40)), 5.0, 1, 2, 3, 4)
    assert imc.decode(imc.encode(generic)) == generic


def test_encode_clips_and_rejects_nan():
    assert imc.decode_set_thruster_actuation(imc.encode_set_thruster_actuation(1, 3.0))[1] == 1.0
    with pytest.raises(ValueError):
        imc.encode_set_thruster_actuation(1, float('nan'))
    with pytest.raises(ValueError):
        imc.encode_set_thruster_actuation(256, 0.0)


def test_big_endian_frame_accepted():
    body = struct.pack('>HHHdHBHB', 0xFE54, 301, 5, 1.7e9, 1, 255, 0xFFFF, 255) + struct.pack(
        '>Bf', 2, 0.25
    )
    frame = body + struct.pack('>H', imc.crc16_arc(body))
    msg = imc.decode(frame)
    assert msg.msg_id == 301 and msg.timestamp == 1.7e9


def test_corrupted_frames_rejected():
    with pytest.raises(ParseError, match='CRC'):
        imc.decode(VECTOR[:-1] + bytes([VECTOR[-1] ^ 1]))
    flipped = bytearray(VECTOR)
    flipped[21] ^= 0x40
    with pytest.raises(ParseError, match='CRC'):
        imc.decode(bytes(flipped))
    for n in (0, 10, 21, 26):
        with pytest.raises(ParseError, match='truncated'):
            imc.decode(VECTOR[:n])
    with pytest.raises(ParseError, match='sync'):
        imc.decode(b'\x00\x00' + VECTOR[2:])
    with pytest.raises(ParseError, match='trailing'):
        imc.decode(VECTOR + b'\x00')


def test_wrong_payload_size_and_nan_value_rejected():
    bad = imc.encode(imc.ImcMessage(301, b'\x02\x00\x00\x80'))
    with pytest.raises(ParseError, match='5 bytes'):
        imc.decode_set_thruster_actuation(bad)
    nan = imc.encode(imc.ImcMessage(301, struct.pack('<Bf', 1, float('nan'))))
    with pytest.raises(ParseError, match='not finite'):
        imc.decode_set_thruster_actuation(nan)
    with pytest.raises(ParseError, match='outside'):
        imc.decode_set_thruster_actuation(
            imc.encode(imc.ImcMessage(301, struct.pack('<Bf', 1, 2.0)))
        )
    with pytest.raises(ParseError, match='not a SetThrusterActuation'):
        imc.decode_set_thruster_actuation(imc.encode(imc.ImcMessage(350, b'')))


def test_decode_stream_skips_garbage_and_keeps_tail():
    a = imc.encode_set_thruster_actuation(1, 0.5)
    b = imc.encode_set_thruster_actuation(2, -0.5)
    msgs, tail = imc.decode_stream(b'\x01\x02' + a + b + b[:7])
    assert [imc.decode_set_thruster_actuation(m)[0] for m in msgs] == [1, 2]
    assert tail == b[:7]
