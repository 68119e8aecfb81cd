"""I/O transports of the bridge: TCP client, UDP listener, serial port (pyserial), each with one
reader thread that reconnects with backoff and hands complete lines to the node through a
queue. The node's executor never blocks on I/O: it drains :meth:`Link.poll` from a timer, and
writes (thruster frames) go straight to the OS with a short write timeout.

Transport strings (the ``<input>.transport`` parameters):

==========================  ==================================================================
``tcp://HOST:PORT``         TCP client (Water Linked DVL: port 16171); reconnects with backoff,
                            and also when no byte arrived for ``idle_timeout_s``
``udp://BIND_HOST:PORT``    UDP listener (NMEA broadcast, e.g. port 10110); one or more lines
                            per datagram; port 0 = any free port (``bound_port``)
``/dev/ttyUSB0``            serial port at ``baud`` 8N1 (pyserial); a pty slave path works the
``serial:///dev/ttyUSB0``   same; pyserial URLs (``rfc2217://``, ``socket://``, ``loop://``)
                            are passed to ``serial.serial_for_url``
``''`` or ``none``          not connected
==========================  ==================================================================

Events (``poll()``): ``('line', bytes, t)``, ``('up', '', t)``, ``('down', reason, t)`` with
``t`` = time.monotonic() of arrival. ``greeting`` (a callable returning bytes) is written on
every (re)open *before* the link reports up and before any other write can get through: the
thruster link uses it to send zeros first thing after a link loss.

:meth:`Link.set_deadline` is the second line of the thruster watchdog: a thread of the link
writes the greeting (zeros) itself when the deadline passes without being moved, so zero
reaches the thrusters on time even when the node's executor is stalled.
"""

import errno
import queue
import select
import socket
import threading
import time
from typing import Callable, List, Optional, Tuple

from rov_bridge.safety import Backoff

__all__ = ['parse_transport', 'LineSplitter', 'Link', 'TransportSpec', 'KINDS']

KINDS = ('none', 'tcp', 'udp', 'serial')
MAX_LINE = 8192
READ_TIMEOUT_S = 0.1


class TransportSpec(tuple):
    """(kind, host_or_path, port)."""

    @property
    def kind(self):
        return self[0]

    @property
    def target(self):
        return self[1]

    @property
    def port(self):
        return self[2]


def parse_transport(text: str) -> TransportSpec:
    t = (text or '').strip()
    if t in ('', 'none'):
        return TransportSpec(('none', '', 0))
    for scheme in ('tcp', 'udp'):
        if t.startswith(scheme + '://'):
            rest = t[len(scheme) + 3 :]
            host, sep, port = rest.rpartition(':')
            if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
                raise ValueError('transport %r: need %s://HOST:PORT' % (text, scheme))
            if scheme == 'tcp' and (not host or int(port) == 0):
                raise ValueError('transport %r: TCP needs a host and a port > 0' % text)
            return TransportSpec((scheme, host or '0.0.0.0', int(port)))
    if t.startswith('serial://'):
        t = t[len('serial://') :]
    if '://' not in t and not t.startswith('/'):
        raise ValueError(
            'transport %r: expected tcp://, udp://, a device path or a pyserial URL' % text
        )
    return TransportSpec(('serial', t, 0))


class LineSplitter:
    """Bytes -> complete lines (without CR/LF); an over-long line is dropped and counted."""

    def __init__(self, max_line: int = MAX_LINE):
        self.max_line = int(max_line)
        self._buf = bytearray()
        self.overflows = 0
        self._discarding = False

    def feed(self, data: bytes) -> List[bytes]:
        out = []
        self._buf += data
        while True:
            i = self._buf.find(b'\n')
            if i < 0:
                break
            line = bytes(self._buf[:i]).rstrip(b'\r')
            del self._buf[: i + 1]
            if self._discarding:
                self._discarding = False
                continue
            if line:
                out.append(line)
        if len(self._buf) > self.max_line:
            self._buf.clear()
            self.overflows += 1
            self._discarding = True
        return out

    def reset(self):
        self._buf.clear()
        self._discarding = False


class Link:
    """One transport with its reader thread (see the module docstring)."""

    def __init__(
        self,
        name: str,
        transport: str,
        baud: int = 115200,
        lines: bool = True,
        greeting: Optional[Callable[[], bytes]] = None,
        idle_timeout_s: float = 0.0,
        backoff: Optional[Backoff] = None,
        write_timeout_s: float = 0.05,
        connect_timeout_s: float = 2.0,
    ):
        self.name = name
        self.transport = transport
        self.spec = parse_transport(transport)
        self.baud = int(baud)
        self.lines = bool(lines)
        self.greeting = greeting
        self.idle_timeout_s = float(idle_timeout_s)
        self.backoff = backoff or Backoff()
        self.write_timeout_s = float(write_timeout_s)
        self.connect_timeout_s = float(connect_timeout_s)
        self.state = 'closed' if self.spec.kind == 'none' else 'connecting'
        self.last_error = ''
        self.reconnects = 0  # successful opens after the first
        self.opens = 0
        self.bytes_in = 0
        self.lines_in = 0
        self.bytes_out = 0
        self.write_errors = 0
        self.last_rx = None  # monotonic time of the last byte
        self.bound_port = None  # UDP: the port actually bound
        self._splitter = LineSplitter()
        self._q: 'queue.SimpleQueue[Tuple[str, object, float]]' = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._conn = None
        self._broken = ''
        self._stop = threading.Event()
        self._bound = threading.Event()
        self._thread = None
        self._wd_cond = threading.Condition()
        self._deadline = None
        self._wd_thread = None
        self.deadline_writes = 0  # zeros written by the deadline thread

    # ---------------------------------------------------------------- lifecycle
    @property
    def enabled(self) -> bool:
        return self.spec.kind != 'none'

    @property
    def up(self) -> bool:
        return self.state == 'up'

    def start(self) -> 'Link':
        if self.enabled and self._thread is None:
            self._thread = threading.Thread(
                target=self._run, name='rov_bridge-' + self.name, daemon=True
            )
            self._thread.start()
            if self.spec.kind == 'udp':
                self._bound.wait(2.0)
        return self

    def set_deadline(self, t_deadline: Optional[float]) -> None:
        """Write the greeting (zeros) at ``t_deadline`` (time.monotonic()) unless moved or
        cleared (None) before; see the module docstring."""
        with self._wd_cond:
            self._deadline = t_deadline
            if self._wd_thread is None and t_deadline is not None:
                self._wd_thread = threading.Thread(
                    target=self._deadline_run, daemon=True, name='rov_bridge-wd-' + self.name
                )
                self._wd_thread.start()
            self._wd_cond.notify()

    def _deadline_run(self):
        while not self._stop.is_set():
            with self._wd_cond:
                if self._deadline is None:
                    self._wd_cond.wait(0.5)
                    continue
                dt = self._deadline - time.monotonic()
                if dt > 0:
                    self._wd_cond.wait(dt)
                    continue
                self._deadline = None
            if self.greeting is not None and self.write(self.greeting()):
                self.deadline_writes += 1

    def close(self, timeout: float = 2.0) -> None:
        self._stop.set()
        with self._wd_cond:
            self._wd_cond.notify()
        with self._lock:
            self._close_conn()
            if self.enabled:
                self.state = 'closed'
        if self._thread is not None:
            self._thread.join(timeout)

    def poll(self, max_events: int = 10000) -> List[Tuple[str, object, float]]:
        out = []
        try:
            while len(out) < max_events:
                out.append(self._q.get_nowait())
        except queue.Empty:
            pass
        return out

    # ---------------------------------------------------------------- writing
    def write(self, data: bytes) -> bool:
        """Write now (from the node's thread); False when the link is not up or the write failed
        (the reader thread then reconnects)."""
        with self._lock:
            if self.state != 'up' or self._conn is None:
                return False
            try:
                self._raw_write(data)
                return True
            except Exception as e:  # noqa: BLE001 - any failure of the OS or pyserial
                self.write_errors += 1
                self._fail('write failed: %s' % e)
                return False

    def _raw_write(self, data: bytes) -> None:
        kind, conn = self.spec.kind, self._conn
        if kind == 'tcp':
            conn.settimeout(self.write_timeout_s)
            conn.sendall(data)
        elif kind == 'serial':
            n = conn.write(data)
            if n is not None and n != len(data):
                raise IOError('short write %d of %d bytes' % (n, len(data)))
        else:
            raise IOError('cannot write to a UDP listener')
        self.bytes_out += len(data)

    def _fail(self, reason: str) -> None:
        """Mark the connection broken (lock held): the reader thread reconnects."""
        self._broken = reason
        self.state = 'down'
        self.last_error = reason

    def _close_conn(self):
        c, self._conn = self._conn, None
        if c is not None:
            try:
                c.close()
            except Exception:  # noqa: BLE001
                pass

    # ---------------------------------------------------------------- reader thread
    def _open(self):
        kind, target, port = self.spec
        if kind == 'tcp':
            s = socket.create_connection((target, port), timeout=self.connect_timeout_s)
            if s.getsockname() == s.getpeername():
                # TCP self-connect: retrying a local port with no listener can pick that port
                # as the source and "connect" to itself (simultaneous open); not a device
                s.close()
                raise ConnectionRefusedError('self-connect (no listener on the port)')
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            s.setblocking(False)
            return s
        if kind == 'udp':
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((target, port))
            s.setblocking(False)
            self.bound_port = s.getsockname()[1]
            self._bound.set()
            return s
        import serial

        p = serial.serial_for_url(
            target, baudrate=self.baud, timeout=READ_TIMEOUT_S, write_timeout=self.write_timeout_s
        )
        try:
            p.reset_input_buffer()
        except Exception:  # noqa: BLE001 - not every URL handler supports it
            pass
        return p

    def _read(self, conn) -> bytes:
        kind = self.spec.kind
        if kind in ('tcp', 'udp'):
            r, _, _ = select.select([conn], [], [], READ_TIMEOUT_S)
            if not r:
                return b''
            try:
                data = conn.recv(65536) if kind == 'tcp' else conn.recvfrom(65536)[0]
            except (BlockingIOError, InterruptedError):
                return b''
            if kind == 'tcp' and not data:
                raise ConnectionError('closed by the peer')
            return data
        return conn.read(max(1, conn.in_waiting))

    def _push(self, kind, payload, t=None):
        self._q.put((kind, payload, time.monotonic() if t is None else t))

    def _run(self):
        first = True
        while not self._stop.is_set():
            try:
                conn = self._open()
            except Exception as e:  # noqa: BLE001
                reason = 'cannot open %s: %s' % (self.transport, e)
                if first or self.state != 'down' or reason != self.last_error:
                    self._push('down', reason)
                with self._lock:
                    self.state, self.last_error = 'down', reason
                first = False
                self._stop.wait(self.backoff.next_delay())
                continue
            first = False
            with self._lock:
                if self._stop.is_set():
                    try:
                        conn.close()
                    except Exception:  # noqa: BLE001
                        pass
                    break
                self._conn = conn
                self._broken = ''
                self._splitter.reset()
                greeting_error = None
                if self.greeting is not None:
                    try:
                        self._raw_write(self.greeting())
                    except Exception as e:  # noqa: BLE001
                        greeting_error = 'write failed: %s' % e
                if greeting_error is None:
                    self.state = 'up'
                    self.opens += 1
                    if self.opens > 1:
                        self.reconnects += 1
                else:
                    self._fail(greeting_error)
            if greeting_error is None:
                self._push('up', '')
                self.backoff.reset()
                self.last_rx = time.monotonic()
                reason = self._serve(conn)
            else:
                reason = greeting_error
            with self._lock:
                if self._conn is conn:
                    self._close_conn()
                if self._stop.is_set():
                    break
                self.state, self.last_error = 'down', reason
            self._push('down', reason)
            self._stop.wait(self.backoff.next_delay())

    def _serve(self, conn) -> str:
        """Read until the connection fails; returns the reason."""
        while not self._stop.is_set():
            if self._broken:
                return self._broken
            try:
                data = self._read(conn)
            except Exception as e:  # noqa: BLE001
                if self._stop.is_set():
                    return 'closed'
                if self._broken:
                    return self._broken
                if isinstance(e, OSError) and e.errno == errno.EIO:
                    return 'device hung up (EIO)'
                return 'read failed: %s' % (e,)
            now = time.monotonic()
            if data:
                self.bytes_in += len(data)
                self.last_rx = now
                if self.lines:
                    for line in self._splitter.feed(data):
                        self.lines_in += 1
                        self._push('line', line, now)
                else:
                    self._push('data', data, now)
            elif (
                self.spec.kind == 'tcp'
                and self.idle_timeout_s > 0
                and now - self.last_rx > self.idle_timeout_s
            ):
                return 'no data for %.1f s (idle timeout)' % self.idle_timeout_s
        return 'closed'

    @property
    def overflows(self) -> int:
        return self._splitter.overflows
