"""The wire form (CDR) of the suite's per-frame messages, read and written without rclpy's
message objects. Pure: the standard library only.

Every frame the graph passes an Odometry (estimate, ground truth), two WrenchStamped (command,
achieved) and a JointState (thruster command) from node to node. Through rclpy each take builds
the nested Python message objects (an Odometry is 13 of them, each ``__init__`` checking its
fields) and each publish converts them back: measured, ``deserialize_message`` of an Odometry
55 us, against about 3 us to unpack its fields here. The suite's hot subscriptions therefore take
the serialized message (``raw=True``) and its publishers publish bytes; on the wire nothing
changes, so every other node, ``ros2 topic echo`` and a recorder see the standard messages.
(mcap_ros2's dynamic decoder, measured for the same Odometry: 70 us; it is built for any type.)

The format is plain CDR, what the ROS 2 middlewares send for these (final) types: a 4-byte
encapsulation header, then the fields in order, each primitive aligned to its size counted from
the end of that header, at most to 8 bytes in XCDR1 (encapsulation 0x0001 little endian, 0x0000
big endian: Fast DDS and Cyclone DDS by default) and to 4 in XCDR2 (0x0007 / 0x0006); a string
is a uint32 length with the terminating NUL, the bytes and the NUL; a sequence a uint32 count
and its elements. Anything else (another encapsulation, a truncated or inconsistent buffer)
raises :class:`CdrError` with the reason. Written: XCDR1 little endian.
``tests/unit/test_cdr.py`` checks both directions against rclpy's own serialization.

    decode_header(buf) -> (sec, nanosec, frame_id) of any stamped message
    decode_odometry(buf) -> (sec, nanosec, frame_id, child_frame_id, pose7, pose_cov36,
                             twist6, twist_cov36)
    encode_odometry(sec, nanosec, frame_id, child_frame_id, pose7, pose_cov36, twist6,
                    twist_cov36) -> bytes
    decode_wrench_stamped(buf) -> (sec, nanosec, frame_id, wrench6)
    encode_wrench_stamped(sec, nanosec, frame_id, wrench6) -> bytes
    decode_joint_state(buf) -> (sec, nanosec, frame_id, names, position, velocity, effort)
    encode_joint_state(sec, nanosec, frame_id, names, position, velocity, effort) -> bytes

pose7 = position x, y, z and orientation x, y, z, w; twist6 and wrench6 = linear / force x, y, z
and angular / torque x, y, z.
"""

import struct

HEADER_LE = b'\x00\x01\x00\x00'
#: the payload starts after the encapsulation header: alignment counts from there
_BASE = 4


class CdrError(ValueError):
    """A buffer that is not the plain-CDR form of the expected message: the text says why."""


def _structs(e, a8):
    return dict(
        e=e,
        a8=a8,  # the alignment of an 8-byte primitive
        stamp=struct.Struct(e + 'iI'),
        u32=struct.Struct(e + 'I'),
        pose=struct.Struct(e + '7d'),
        cov=struct.Struct(e + '36d'),
        six=struct.Struct(e + '6d'),
    )


#: encapsulation id -> the layout (byte order, alignment of 8-byte primitives)
_KINDS = {0x0000: ('>', 8), 0x0001: ('<', 8), 0x0006: ('>', 4), 0x0007: ('<', 4)}
_S = {k: _structs(*k) for k in _KINDS.values()}


def _layout(buf, need: int = 8, what: str = 'a stamp') -> dict:
    """The layout of ``buf``'s encapsulation; ``need`` bytes (``what``) must follow its header."""
    if len(buf) < _BASE + need:
        raise CdrError(f'{len(buf)} bytes: shorter than an encapsulation header and {what}')
    kind = (buf[0] << 8) | buf[1]
    if kind not in _KINDS:
        raise CdrError(
            f'encapsulation 0x{kind:04x} is not plain CDR (0x0000 / 0x0001, XCDR2 0x0006 / 0x0007)'
        )
    return _S[_KINDS[kind]]


def _align(o: int, a: int) -> int:
    return o + (-(o - _BASE) % a)


def _string(buf, o: int, s) -> tuple:
    o = _align(o, 4)
    (n,) = s['u32'].unpack_from(buf, o)
    o += 4
    if n == 0:  # some writers send an empty string as length 0
        return '', o
    end = o + n
    if end > len(buf):
        raise CdrError(f'a string of {n} bytes runs past the end ({len(buf)} bytes)')
    if buf[end - 1] != 0:
        raise CdrError('a string is not NUL-terminated')
    return bytes(buf[o : end - 1]).decode('utf-8'), end


def _count(buf, o: int, s, size: int) -> tuple:
    o = _align(o, 4)
    (n,) = s['u32'].unpack_from(buf, o)
    o += 4
    if n * size > len(buf) - o:
        raise CdrError(f'a sequence of {n} elements runs past the end ({len(buf)} bytes)')
    return n, o


def _doubles(buf, o: int, s) -> tuple:
    n, o = _count(buf, o, s, 8)
    if n == 0:
        return (), o
    o = _align(o, s['a8'])
    return struct.unpack_from(f'{s["e"]}{n}d', buf, o), o + 8 * n


def _header(buf) -> tuple:
    """-> (structs, sec, nanosec, frame_id, offset after the header)."""
    s = _layout(buf)
    sec, nsec = s['stamp'].unpack_from(buf, _BASE)
    frame, o = _string(buf, _BASE + 8, s)
    return s, sec, nsec, frame, o


def _decoding(fn):
    """struct and unicode failures of a decoder as CdrError (one kind of error for callers)."""

    def wrapped(buf, *args):
        try:
            return fn(buf, *args)
        except (struct.error, UnicodeDecodeError, IndexError) as e:
            raise CdrError(f'malformed {fn.__name__[7:]}: {e}') from None

    wrapped.__name__, wrapped.__doc__ = fn.__name__, fn.__doc__
    return wrapped


@_decoding
def decode_header(buf):
    """The std_msgs/Header every stamped message starts with -> (sec, nanosec, frame_id)."""
    return _header(buf)[1:4]


def _string_chunk(text: str) -> bytes:
    b = text.encode('utf-8')
    return _W['u32'].pack(len(b) + 1) + b + b'\x00'


class _Fixed:
    """The little-endian XCDR1 layout of an odometry with the given frame ids: the offsets of
    its two strings and one Struct for its 85 doubles, to read a buffer of that layout in one
    unpack after two compares (the padding between is not compared: rclpy leaves it
    uninitialized) and to write one in one pack."""

    def __init__(self, frame: str, child: str):
        self.frame, self.child = frame, child
        self.a = _string_chunk(frame)
        o = 8 + len(self.a)  # from the end of the encapsulation header
        self.pad1 = -o % 4
        self.b_at = _BASE + o + self.pad1
        self.b = _string_chunk(child)
        o += self.pad1 + len(self.b)
        self.pad2 = -o % 8
        self.d_at = _BASE + o + self.pad2
        self.size = self.d_at + 85 * 8
        self.doubles = struct.Struct('<85d')
        self.whole = struct.Struct(f'<4siI{len(self.a)}s{self.pad1}x{len(self.b)}s{self.pad2}x85d')

    def read(self, buf):
        """-> the 85 doubles, or None when buf is not of this layout."""
        if (
            len(buf) == self.size
            and buf[:4] == HEADER_LE
            and buf[12 : 12 + len(self.a)] == self.a
            and buf[self.b_at : self.b_at + len(self.b)] == self.b
        ):
            return self.doubles.unpack_from(buf, self.d_at)
        return None


_FIXED = {}  # (frame, child) -> _Fixed


def _fixed(frame: str, child: str) -> _Fixed:
    f = _FIXED.get((frame, child))
    if f is None:
        f = _Fixed(frame, child)
        if len(_FIXED) < 16:
            _FIXED[(frame, child)] = f
    return f


def decode_odometry_as(buf, frame: str, child: str):
    """decode_odometry for the expected frame ids: one unpack when the buffer has their
    little-endian layout (what every writer of the suite sends), decode_odometry otherwise.
    -> (sec, nanosec, frame_id, child_frame_id, 85 doubles: pose7, pose_cov36, twist6,
    twist_cov36)."""
    f = _fixed(frame, child)
    d = f.read(buf)
    if d is not None:
        sec, nsec = _W['stamp'].unpack_from(buf, _BASE)
        return sec, nsec, frame, child, d
    sec, nsec, fr, ch, pose, pcov, twist, tcov = decode_odometry(buf)
    return sec, nsec, fr, ch, pose + pcov + twist + tcov


def encode_odometry_values(sec, nsec, frame, child, values85) -> bytes:
    """encode_odometry of the 85 doubles in their order (pose7, pose_cov36, twist6,
    twist_cov36), in one pack."""
    f = _fixed(frame, child)
    return f.whole.pack(HEADER_LE, sec, nsec, f.a, f.b, *values85)


@_decoding
def decode_odometry(buf):
    """nav_msgs/Odometry -> (sec, nanosec, frame_id, child_frame_id, pose7, pose_cov36,
    twist6, twist_cov36)."""
    s, sec, nsec, frame, o = _header(buf)
    child, o = _string(buf, o, s)
    o = _align(o, s['a8'])
    pose = s['pose'].unpack_from(buf, o)
    pcov = s['cov'].unpack_from(buf, o + 56)
    twist = s['six'].unpack_from(buf, o + 344)
    tcov = s['cov'].unpack_from(buf, o + 392)
    return sec, nsec, frame, child, pose, pcov, twist, tcov


class _Seen:
    """The layouts of a message type's buffers decoded before, by size: a buffer of the same
    size whose bytes from the frame id's length to its trailing doubles (its "skeleton": the
    strings, the counts, the padding) equal a decoded one's has the same strings and counts,
    and its doubles at the same offset: one compare and one unpack instead of the walk. A
    writer that leaves its padding uninitialized (rclpy) differs there and takes the walk."""

    def __init__(self):
        self.by_size = {}

    def get(self, buf):
        m = self.by_size.get(len(buf))
        if m is not None and buf[:4] == HEADER_LE and buf[12 : m[0]] == m[1]:
            return m
        return None

    def add(self, buf, s, at: int, n: int, fields):
        """Remember buf's layout: n doubles at ``at`` end it, ``fields`` its decoded strings
        and counts (little-endian XCDR1 only)."""
        if s is _W and len(self.by_size) < 16 and at + 8 * n == len(buf):
            self.by_size[len(buf)] = (at, bytes(buf[12:at]), struct.Struct(f'<{n}d'), fields)


_SEEN_WRENCH = _Seen()


@_decoding
def decode_wrench_stamped(buf):
    """geometry_msgs/WrenchStamped -> (sec, nanosec, frame_id, wrench6)."""
    m = _SEEN_WRENCH.get(buf)
    if m is not None:
        sec, nsec = _W['stamp'].unpack_from(buf, _BASE)
        return sec, nsec, m[3], m[2].unpack_from(buf, m[0])
    s, sec, nsec, frame, o = _header(buf)
    at = _align(o, s['a8'])
    w6 = s['six'].unpack_from(buf, at)
    _SEEN_WRENCH.add(buf, s, at, 6, frame)
    return sec, nsec, frame, w6


#: the names of a joint state as they were last decoded, by their bytes (the thruster command's
#: six names are the same every frame: a look-up instead of six string decodes)
_NAMES_SEEN = {}


_SEEN_JOINTS = _Seen()  # (a thruster command: no positions, no velocities)


@_decoding
def decode_joint_state(buf):
    """sensor_msgs/JointState -> (sec, nanosec, frame_id, names, position, velocity, effort)."""
    m = _SEEN_JOINTS.get(buf)
    if m is not None:
        sec, nsec = _W['stamp'].unpack_from(buf, _BASE)
        frame, names = m[3]
        return sec, nsec, frame, list(names), (), (), m[2].unpack_from(buf, m[0])
    s, sec, nsec, frame, o = _header(buf)
    start = o = _align(o, 4)
    n, o = _count(buf, o, s, 4)  # a string is at least its length
    ends = []
    for _ in range(n):  # the lengths only, to find where the names end
        o = _align(o, 4)
        (k,) = s['u32'].unpack_from(buf, o)
        o += 4 + k
        ends.append(o)
    if o > len(buf):
        raise CdrError(f'the names run past the end ({len(buf)} bytes)')
    blob = bytes(buf[start:o])
    names = _NAMES_SEEN.get((s['e'], blob))
    if names is None:
        names, p = [], start + 4
        for _ in range(n):
            name, p = _string(buf, p, s)
            names.append(name)
        if len(_NAMES_SEEN) < 64:
            _NAMES_SEEN[(s['e'], blob)] = tuple(names)
    names = list(names)
    pos, o = _doubles(buf, o, s)
    vel, o = _doubles(buf, o, s)
    eff, o = _doubles(buf, o, s)
    if not pos and not vel and eff:
        _SEEN_JOINTS.add(buf, s, o - 8 * len(eff), len(eff), (frame, tuple(names)))
    return sec, nsec, frame, names, pos, vel, eff


# ------------------------------------------------------------------------------------------
# writing (little endian, as every middleware on x86 and ARM sends)
# ------------------------------------------------------------------------------------------
_W = _S[('<', 8)]


class _Writer:
    __slots__ = ('parts', 'n')

    def __init__(self, sec, nsec, frame):
        self.parts = [HEADER_LE, _W['stamp'].pack(sec, nsec)]
        self.n = 8
        self.string(frame)

    def pad(self, a):
        k = -self.n % a
        if k:
            self.parts.append(b'\x00' * k)
            self.n += k

    def string(self, text):
        b = text.encode('utf-8')
        self.pad(4)
        self.parts.append(_W['u32'].pack(len(b) + 1))
        self.parts.append(b + b'\x00')
        self.n += 5 + len(b)

    def raw(self, b, align=1):
        self.pad(align)
        self.parts.append(b)
        self.n += len(b)

    def doubles(self, values):
        self.raw(_W['u32'].pack(len(values)), 4)
        if len(values):
            self.raw(struct.pack(f'<{len(values)}d', *values), 8)

    def bytes(self):
        return b''.join(self.parts)


def encode_odometry(sec, nsec, frame, child, pose7, pcov36, twist6, tcov36) -> bytes:
    w = _Writer(sec, nsec, frame)
    w.string(child)
    w.raw(_W['pose'].pack(*pose7) + _W['cov'].pack(*pcov36), 8)
    w.raw(_W['six'].pack(*twist6) + _W['cov'].pack(*tcov36))
    return w.bytes()


def encode_wrench_stamped(sec, nsec, frame, wrench6) -> bytes:
    w = _Writer(sec, nsec, frame)
    w.raw(_W['six'].pack(*wrench6), 8)
    return w.bytes()


#: the encoded names section by names (it is the same wherever it starts: it starts 4-aligned)
_NAMES_BLOB = {}


def _names_blob(names) -> bytes:
    key = tuple(names)
    blob = _NAMES_BLOB.get(key)
    if blob is None:
        w = _Writer(0, 0, '')
        w.pad(4)
        n0 = w.n
        w.raw(_W['u32'].pack(len(key)))
        for name in key:
            w.string(name)
        blob = w.bytes()[len(HEADER_LE) + n0 :]
        if len(_NAMES_BLOB) < 64:
            _NAMES_BLOB[key] = blob
    return blob


def encode_joint_state(sec, nsec, frame, names, position, velocity, effort) -> bytes:
    w = _Writer(sec, nsec, frame)
    w.raw(_names_blob(names), 4)
    for seq in (position, velocity, effort):
        w.doubles(seq)
    return w.bytes()


# ------------------------------------------------------------------------------------------
# the stamped messages whose body is doubles only (after one alignment): the sensors
# ------------------------------------------------------------------------------------------
#: doubles after the header: geometry_msgs/TwistWithCovarianceStamped (twist6, covariance36),
#: PoseWithCovarianceStamped (pose7, covariance36), sensor_msgs/FluidPressure (fluid_pressure,
#: variance), sensor_msgs/Imu (orientation4, its covariance9, angular_velocity3, its
#: covariance9, linear_acceleration3, its covariance9)
N_TWIST_COV, N_POSE_COV, N_FLUID_PRESSURE, N_IMU = 42, 43, 2, 37

_DOUBLES = {}  # (frame, n) -> the Struct of the whole little-endian message


def _doubles_struct(frame: str, n: int) -> struct.Struct:
    s = _DOUBLES.get((frame, n))
    if s is None:
        b = frame.encode('utf-8')
        pad = -(8 + 4 + len(b) + 1) % 8
        s = struct.Struct(f'<4siII{len(b) + 1}s{pad}x{n}d')
        if len(_DOUBLES) < 64:
            _DOUBLES[(frame, n)] = s
    return s


def encode_stamped_doubles(sec, nsec, frame, values) -> bytes:
    """A stamped message whose fields after the header are ``len(values)`` doubles (the
    N_* layouts above, WrenchStamped's six) -> its XCDR1 little-endian bytes, in one pack."""
    b = frame.encode('utf-8')
    return _doubles_struct(frame, len(values)).pack(
        HEADER_LE, sec, nsec, len(b) + 1, b + b'\x00', *values
    )


@_decoding
def decode_stamped_doubles(buf, n: int = 0):
    """The reader of :func:`encode_stamped_doubles` (n doubles after the header; any plain CDR
    encapsulation) -> (sec, nanosec, frame_id, n doubles)."""
    s, sec, nsec, frame, o = _header(buf)
    o = _align(o, s['a8'])
    if o + 8 * n > len(buf):
        raise CdrError(f'{len(buf)} bytes: shorter than a header and {n} doubles')
    return sec, nsec, frame, struct.unpack_from(f'{s["e"]}{n}d', buf, o)


# ------------------------------------------------------------------------------------------
# diagnostic_msgs/DiagnosticStatus (dp/state) and std_msgs/Float64MultiArray (dp/estimates)
# ------------------------------------------------------------------------------------------
def _string_bytes(text: str, n: int) -> tuple:
    """(the CDR string at offset n (4-aligned first), the offset after it)."""
    b = text.encode('utf-8')
    pad = -n % 4
    return b'\x00' * pad + _W['u32'].pack(len(b) + 1) + b + b'\x00', n + pad + 5 + len(b)


_CHUNKS = {}  # text -> its chunk (the keys of dp/state: the same every time)


def _chunk(text: str, keep: bool = True) -> bytes:
    """The CDR string of text followed by the padding to the next 4-byte boundary (a string
    starts 4-aligned: such chunks follow one another without computing offsets); ``keep``:
    remember it (a key, not a value)."""
    c = _CHUNKS.get(text) if keep else None
    if c is None:
        b = text.encode('utf-8')
        n = len(b) + 1
        c = _W['u32'].pack(n) + b + b'\x00' * (1 + (-n % 4))
        if keep and len(_CHUNKS) < 512:
            _CHUNKS[text] = c
    return c


def encode_diagnostic_status(level: int, name: str, message: str, hardware_id: str, values):
    """DiagnosticStatus (level byte, name, message, hardware_id, values: (key, value) string
    pairs) -> its XCDR1 little-endian bytes."""
    chunk = _chunk
    parts = [HEADER_LE, bytes((level, 0, 0, 0)), chunk(name), chunk(message), chunk(hardware_id)]
    parts.append(_W['u32'].pack(len(values)))
    for k, v in values:
        parts.append(chunk(k))
        parts.append(chunk(v, False))
    out = b''.join(parts)
    if values:  # the message ends after the last NUL: no padding behind it
        pad = -(len(values[-1][1].encode('utf-8')) + 1) % 4
        return out[: len(out) - pad]
    return out


@_decoding
def decode_diagnostic_status(buf):
    """DiagnosticStatus -> (level, name, message, hardware_id, [(key, value)])."""
    s = _layout(buf, 1, 'a level')
    level = buf[_BASE]
    name, o = _string(buf, _BASE + 1, s)
    message, o = _string(buf, o, s)
    hw, o = _string(buf, o, s)
    n, o = _count(buf, o, s, 8)  # a key and a value are at least their two lengths
    texts = _strings(buf, o, 2 * n, s['u32'].unpack_from)
    return level, name, message, hw, list(zip(texts[0::2], texts[1::2]))


def _strings(buf, o: int, n: int, u32) -> list:
    """n CDR strings from offset o (the loop of _string, inline: dp/state has about 70)."""
    out = []
    size = len(buf)
    for _ in range(n):
        o += -(o - _BASE) % 4
        (k,) = u32(buf, o)
        o += 4
        if k == 0:
            out.append('')
            continue
        end = o + k
        if end > size:
            raise CdrError(f'a string of {k} bytes runs past the end ({size} bytes)')
        if buf[end - 1] != 0:
            raise CdrError('a string is not NUL-terminated')
        out.append(bytes(buf[o : end - 1]).decode('utf-8'))
        o = end
    return out


_F64_PREFIX = {}  # (label, size, stride, data_offset) -> the bytes up to the data's count


def encode_float64_multi_array(label: str, size: int, stride: int, data) -> bytes:
    """Float64MultiArray with one dimension (label, size, stride), data_offset 0 and ``data``
    -> its XCDR1 little-endian bytes."""
    key = (label, size, stride)
    pre = _F64_PREFIX.get(key)
    if pre is None:
        b, n = _string_bytes(label, 4)  # after the dimension count
        pre = _W['u32'].pack(1) + b
        pre += b'\x00' * (-n % 4) + struct.pack('<III', size, stride, 0)
        if len(_F64_PREFIX) < 64:
            _F64_PREFIX[key] = pre
    n = len(pre) + 4  # the data's count
    return b''.join(
        (HEADER_LE, pre, _W['u32'].pack(len(data)), b'\x00' * (-n % 8),
         struct.pack(f'<{len(data)}d', *data))
    )  # fmt: skip


@_decoding
def decode_float64_multi_array(buf):
    """Float64MultiArray -> ([(label, size, stride)], data_offset, data)."""
    s = _layout(buf, 4, 'a count')
    n, o = _count(buf, _BASE, s, 12)
    dims = []
    for _ in range(n):
        label, o = _string(buf, o, s)
        o = _align(o, 4)
        size, stride = struct.unpack_from(s['e'] + 'II', buf, o)
        o += 8
        dims.append((label, size, stride))
    o = _align(o, 4)
    (offset,) = s['u32'].unpack_from(buf, o)
    data, o = _doubles(buf, o + 4, s)
    return dims, offset, data


def encode_clock(sec, nsec) -> bytes:
    """rosgraph_msgs/Clock (one builtin_interfaces/Time) -> its XCDR1 little-endian bytes."""
    return HEADER_LE + _W['stamp'].pack(sec, nsec)
