"""MCAP recording of serialized ROS 2 messages as rosbag2 writes them. Pure: stdlib, mcap and
rov_msgs_py.msgdefs.

* **Message definitions** (:func:`full_definition`): schema encoding ``ros2msg``, rosbag2's
  concatenation of the type's ``.msg`` text and its dependencies, built by
  :func:`rov_msgs_py.msgdefs.message_definition` (the suite's one builder, shared with the
  Foxglove bridge; the ``.msg`` files come from ``share/<pkg>/msg/`` of AMENT_PREFIX_PATH and
  the venv, where the ROS 2 wheels install them).
* **Channels**: message encoding ``cdr``, schema name ``pkg/msg/Type``, metadata
  ``offered_qos_profiles`` (the publishers' QoS, rosbag2's YAML) and ``topic_type_hash`` (the
  RIHS01 hash of the type, from the ``.json`` next to the ``.msg``).
* **Writer** (:class:`McapRecorder`): the messages go through a bounded queue into a writer
  thread that owns the file (chunked, zstd or lz4 compressed, indexed, with a summary).
  ``push`` never blocks: with the queue full the message is dropped and counted (``dropped``).
  ``publish_time`` is the message's header stamp (or a Clock's ``clock``) read from the CDR
  bytes in the writer thread, else the log time.
"""

import collections
import json
import os
import re
import struct
import sys
import threading
import time
from typing import Dict, Iterable, List, Optional

from rov_msgs_py import msgdefs

SEPARATOR = msgdefs.SEPARATOR + '\n'
PRIMITIVES = msgdefs.PRIMITIVES
#: the first field's type when it carries a stamp that we copy into publish_time
STAMP_FIELDS = {'std_msgs/Header': 'header', 'builtin_interfaces/Time': 'time'}


DefinitionNotFound = msgdefs.MsgDefError


def split_type(type_name: str):
    """'pkg/msg/Type' or 'pkg/Type' -> (pkg, 'msg', Type)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f'not a ROS type name: {type_name!r}')


def share_dirs(prefixes: Optional[Iterable[str]] = None) -> List[str]:
    """The share/ directories to look for .msg files in: AMENT_PREFIX_PATH, then sys.prefix."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
        prefixes.append(sys.prefix)
    out = []
    for p in prefixes:
        d = os.path.join(p, 'share')
        if os.path.isdir(d) and d not in out:
            out.append(d)
    return out


def find_interface_file(type_name: str, ext: str, dirs: List[str]) -> str:
    pkg, ns, name = split_type(type_name)
    for d in dirs:
        f = os.path.join(d, pkg, ns, name + ext)
        if os.path.exists(f):
            return f
    raise DefinitionNotFound(f'{type_name}: no {ns}/{name}{ext} of {pkg} in {dirs}')


def full_definition(type_name: str) -> str:
    """rosbag2's ``ros2msg`` text of ``type_name`` (:func:`rov_msgs_py.msgdefs.message_definition`);
    raises DefinitionNotFound (msgdefs.MsgDefError) when a .msg file is missing."""
    return msgdefs.message_definition(type_name)


def first_field_type(type_name: str, definition: str) -> Optional[str]:
    """The (qualified) type of the first field of the top-level definition, or None."""
    top = definition.split('\n' + SEPARATOR, 1)[0]
    for line in top.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        t = line.split()[0]
        if '=' in line.split(None, 1)[-1] and '[' not in t:  # a constant, not a field
            continue
        base = re.split(r'[\[<]', t)[0]
        if '/' in base or base in PRIMITIVES or base == 'wstring':
            return base
        return f'{split_type(type_name)[0]}/{base}'
    return None


def type_hash(type_name: str, dirs=None) -> str:
    """The RIHS01 type hash from the interface's .json (Jazzy), '' when there is none."""
    try:
        f = find_interface_file(type_name, '.json', share_dirs() if dirs is None else dirs)
        with open(f, encoding='utf-8') as fh:
            doc = json.load(fh)
        pkg, ns, name = split_type(type_name)
        want = f'{pkg}/{ns}/{name}'
        for h in doc.get('type_hashes', []):
            if h.get('type_name') == want:
                return str(h.get('hash_string', ''))
    except (OSError, ValueError, DefinitionNotFound):
        pass
    return ''


def stamp_ns(data: bytes) -> Optional[int]:
    """A stamp (int32 sec, uint32 nanosec) at the start of a CDR payload, in ns; None if short."""
    if len(data) < 12:
        return None
    fmt = '<iI' if data[1] & 1 else '>iI'  # encapsulation CDR_LE (0x0001) / CDR_BE (0x0000)
    sec, nsec = struct.unpack_from(fmt, data, 4)
    return sec * 1_000_000_000 + nsec


# the QoS policies as rosbag2 (Jazzy) writes offered_qos_profiles
_INF_SEC, _INF_NSEC = 9223372036, 854775807


def qos_yaml(profiles: List[dict]) -> str:
    """``offered_qos_profiles`` YAML of a list of dicts with history ('keep_last' /
    'keep_all'), depth, reliability ('reliable' / 'best_effort'), durability ('volatile' /
    'transient_local'), liveliness ('automatic'); deadline, lifespan and lease infinite."""
    if not profiles:
        return '[]'
    lines = []
    for p in profiles:
        lines += [
            f'- history: {p.get("history", "keep_last")}',
            f'  depth: {int(p.get("depth", 0))}',
            f'  reliability: {p.get("reliability", "reliable")}',
            f'  durability: {p.get("durability", "volatile")}',
        ]
        for k in ('deadline', 'lifespan'):
            lines += [f'  {k}:', f'    sec: {_INF_SEC}', f'    nsec: {_INF_NSEC}']
        lines += [f'  liveliness: {p.get("liveliness", "automatic")}']
        lines += ['  liveliness_lease_duration:', f'    sec: {_INF_SEC}', f'    nsec: {_INF_NSEC}']
        lines += ['  avoid_ros_namespace_conventions: false']
    return '\n'.join(lines)


class McapRecorder:
    """An MCAP file written by its own thread from a bounded queue.

    ``add_channel`` (any thread) registers a topic; ``push(channel, log_time_ns, data)`` (the
    subscription callbacks) appends to the queue and never waits: when ``queue_size`` messages
    are already waiting the message is dropped and counted. ``close()`` drains the queue,
    writes the summary and closes the file. ``stats()`` has the counters."""

    def __init__(
        self,
        path: str,
        queue_size: int = 20000,
        compression: str = 'zstd',
        chunk_size: int = 1 << 20,
        profile: str = 'ros2',
        library: str = 'rov-dp recorder',
        metadata: Optional[Dict[str, Dict[str, str]]] = None,
        poll_s: float = 0.05,
        threaded: bool = True,
    ):
        from mcap.writer import CompressionType, Writer

        comp = {
            'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4,
            'none': CompressionType.NONE,
        }
        if compression not in comp:
            raise ValueError(f'compression {compression!r}: one of {", ".join(comp)}')
        if queue_size < 1:
            raise ValueError('queue_size must be >= 1')
        self.path = path
        self.queue_size = int(queue_size)
        self.compression = compression
        self._file = open(path, 'wb')
        self._w = Writer(self._file, chunk_size=int(chunk_size), compression=comp[compression])
        self._w.start(profile=profile, library=library)
        for name, data in (metadata or {}).items():
            self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        self._lock = threading.Lock()  # the Writer: channel registration vs the writer thread
        self._q = collections.deque()
        self._schemas: Dict[str, int] = {}
        self._stamped: Dict[int, bool] = {}
        self._seq: Dict[int, int] = {}
        self.channels: Dict[int, str] = {}
        self.received = 0
        self.dropped = 0
        self.written = 0
        self.bytes = 0
        self.queue_max = 0
        self.thread_cpu_s = 0.0  # CPU time of the writer thread (time.thread_time)
        self._poll_s = float(poll_s)
        self._stop = False
        self._wake = threading.Event()
        self.closed = False
        self.error = None
        # threaded: a writer thread empties the queue every poll_s (or when kick()ed); else the
        # producer's own thread calls write_queued() (one thread less to wake: each wake-up of
        # a thread takes the GIL from the control loop)
        self._thread = None
        if threaded:
            self._thread = threading.Thread(target=self._run, name='mcap-writer', daemon=True)
            self._thread.start()

    # -------------------------------------------------------------- any thread
    def add_channel(
        self,
        topic: str,
        type_name: str,
        definition: str,
        metadata: Optional[Dict[str, str]] = None,
        stamped: Optional[bool] = None,
    ) -> int:
        """Register a topic (schema ``type_name`` = 'pkg/msg/Type', ``ros2msg``); its id.
        ``stamped``: publish_time from the stamp the message starts with (True) or the log
        time (False); None: True when its first field is a Header or a Time
        (``STAMP_FIELDS``)."""
        with self._lock:
            sid = self._schemas.get(type_name)
            if sid is None:
                sid = self._w.register_schema(type_name, 'ros2msg', definition.encode('utf-8'))
                self._schemas[type_name] = sid
            cid = self._w.register_channel(topic, 'cdr', sid, dict(metadata or {}))
            if stamped is None:
                stamped = first_field_type(type_name, definition) in STAMP_FIELDS
            self._stamped[cid] = bool(stamped)
            self._seq[cid] = 0
            self.channels[cid] = topic
        return cid

    def add_metadata(self, name: str, data: Dict[str, str]):
        """A metadata record (e.g. facts known only at the end of a run)."""
        with self._lock:
            if not self.closed:
                self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def push(self, channel: int, log_time_ns: int, data: bytes) -> bool:
        """Queue one serialized message; False (counted in ``dropped``) when the queue is full
        or the recorder is closed. Never blocks."""
        self.received += 1
        q = self._q
        n = len(q)
        if n >= self.queue_size or self._stop:
            self.dropped += 1
            return False
        q.append((channel, log_time_ns, data))
        if n >= self.queue_max:
            self.queue_max = n + 1
        return True

    def kick(self):
        """Wake the writer thread (after a batch of push())."""
        self._wake.set()

    def stats(self) -> dict:
        return dict(
            received=self.received,
            written=self.written,
            dropped=self.dropped,
            queued=len(self._q),
            queue_max=self.queue_max,
            queue_size=self.queue_size,
            channels=len(self.channels),
            writer_cpu_s=round(self.thread_cpu_s, 4),
            bytes=self.bytes,
        )

    def close(self, timeout_s: float = 30.0):
        """Write what is queued, the summary, and close the file (idempotent)."""
        if self.closed:
            return
        self._stop = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        with self._lock:
            self._drain()
            self._w.finish()
        self._file.close()
        self.closed = True

    # -------------------------------------------------------------- writer thread
    def write_queued(self):
        """Write what is queued (``threaded=False``: the producer's thread, not the loop's)."""
        try:
            with self._lock:
                self._drain()
        except Exception as e:  # noqa: BLE001 - kept for stats(); the recording stops
            self.error = e
            self._stop = True

    def _drain(self):
        q, w = self._q, self._w
        while q:
            cid, log_t, data = q.popleft()
            pub_t = stamp_ns(data) if self._stamped.get(cid) else None
            seq = self._seq[cid] = self._seq[cid] + 1
            w.add_message(cid, int(log_t), data, int(log_t if pub_t is None else pub_t), seq)
            self.written += 1
            self.bytes += len(data)

    def _run(self):
        try:
            while not self._stop:
                if self._q:
                    with self._lock:
                        self._drain()
                self.thread_cpu_s = time.thread_time()
                # batches: few wake-ups (each one takes the GIL from the control loop's thread)
                self._wake.wait(self._poll_s)
                self._wake.clear()
        except Exception as e:  # noqa: BLE001 - kept for stats(); the recording stops
            self.error = e
            self._stop = True


class ReceiveOrder:
    """Puts the messages taken from several subscriptions into one receive order and gives
    each its log time.

    ``feed(items, horizon_ns)`` takes a batch of ``(received_ns, channel, data, pub_seq)`` (the
    middleware's receive timestamp and the publisher's sequence number, or None) taken at
    ``horizon_ns``: the items received before the horizon come back sorted by receive time as
    ``(log_time_ns, channel, data)``; later ones (received while the batch was being taken)
    wait for the next batch, so that batch boundaries never reorder. With ``clock_channel``
    set, log time is the newest ``/clock`` received before the message (its stamp: the sim
    time a node saw when it got the message; 0 before the first), else the receive time.
    ``lost`` counts the gaps in the publication sequence numbers of the channels in
    ``single_publisher`` (a history that overran before it was taken)."""

    def __init__(self, clock_channel: Optional[int] = None):
        self.clock_channel = clock_channel
        self.sim_ns = 0
        self.lost = 0
        self.single_publisher = set()
        self._last_seq: Dict[int, int] = {}
        self._carry: list = []

    def feed(self, items, horizon_ns: int) -> list:
        items = self._carry + list(items)
        items.sort(key=lambda it: it[0])
        n = len(items)
        while n and items[n - 1][0] > horizon_ns:
            n -= 1
        self._carry = items[n:]
        out = []
        clock = self.clock_channel
        for recv, ch, data, seq in items[:n]:
            if seq is not None and ch in self.single_publisher:
                last = self._last_seq.get(ch)
                if last is not None and seq > last + 1:
                    self.lost += seq - last - 1
                self._last_seq[ch] = seq
            if clock is None:
                out.append((recv, ch, data))
                continue
            if ch == clock:
                t = stamp_ns(data)
                if t is not None:
                    self.sim_ns = t
            out.append((self.sim_ns, ch, data))
        return out

    def flush(self) -> list:
        """The carried-over items (at the end of a recording)."""
        return self.feed([], 1 << 62)
