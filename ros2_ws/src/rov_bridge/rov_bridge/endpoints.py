"""Device ends of the bridge's links, for the fake ROV, log replay and tests (stdlib only).

* :class:`TcpLineServer` - a TCP server that sends lines to its clients (the Water Linked DVL).
* :class:`UdpLineSender` - sends lines as UDP datagrams (NMEA broadcast).
* :class:`PtyPort` - a pseudo-terminal pair: the bridge opens the slave path like a serial
  device (optionally through a stable symlink, as ``/dev/serial/by-id/...``), the fake device
  holds the master. :meth:`PtyPort.drop` closes it (the USB adapter pulled out),
  :meth:`PtyPort.restore` makes a new pair behind the same symlink (plugged back in).
"""

import os
import select
import socket
import threading
import time
import tty
from typing import List, Optional

__all__ = ['TcpLineServer', 'UdpLineSender', 'PtyPort']


class TcpLineServer:
    """Accepts any number of clients on (host, port) and sends each line to all of them."""

    def __init__(self, host: str = '127.0.0.1', port: int = 0):
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind((host, port))
        self._srv.listen(4)
        self._srv.settimeout(0.1)
        self.host, self.port = self._srv.getsockname()[:2]
        self.clients: List[socket.socket] = []
        self.accepted = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True, name='fake-tcp')
        self._thread.start()

    @property
    def url(self) -> str:
        return 'tcp://%s:%d' % (self.host, self.port)

    def _accept(self):
        while not self._stop.is_set():
            try:
                c, _ = self._srv.accept()
            except (socket.timeout, OSError):
                continue
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self.clients.append(c)
                self.accepted += 1

    def send_line(self, line: str) -> int:
        data = (line.rstrip('\r\n') + '\r\n').encode()
        with self._lock:
            alive = []
            for c in self.clients:
                try:
                    c.sendall(data)
                    alive.append(c)
                except OSError:
                    c.close()
            self.clients = alive
            return len(alive)

    def drop_clients(self):
        with self._lock:
            for c in self.clients:
                try:
                    c.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                c.close()
            self.clients = []

    def close(self):
        # Stop accepting first: a client the accept thread takes after drop_clients() would
        # stay open (its peer 'up') with no server left to close it. Connections still in the
        # listen backlog are reset when the listening socket closes.
        self._stop.set()
        self._thread.join(1.0)
        self._srv.close()
        self.drop_clients()


class UdpLineSender:
    def __init__(self, host: str, port: int):
        self.addr = (host, int(port))
        self._s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send_line(self, line: str) -> int:
        self._s.sendto((line.rstrip('\r\n') + '\r\n').encode(), self.addr)
        return 1

    def close(self):
        self._s.close()


class PtyPort:
    """A pty pair; the bridge opens :attr:`path` (the symlink if one was asked for)."""

    def __init__(self, link_path: Optional[str] = None):
        self.link_path = link_path
        self.master = self.slave = None
        self._open()

    def _open(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        self.slave_path = os.ttyname(self.slave)
        if self.link_path:
            tmp = self.link_path + '.tmp%d' % os.getpid()
            if os.path.lexists(tmp):
                os.unlink(tmp)
            os.symlink(self.slave_path, tmp)
            os.replace(tmp, self.link_path)  # atomic re-point

    @property
    def path(self) -> str:
        return self.link_path or self.slave_path

    @property
    def is_open(self) -> bool:
        return self.master is not None

    def read(self, timeout: float = 0.0) -> bytes:
        if self.master is None:
            if timeout > 0:
                time.sleep(timeout)
            return b''
        try:
            r, _, _ = select.select([self.master], [], [], max(0.0, timeout))
            if not r:
                return b''
            return os.read(self.master, 65536)
        except OSError:
            return b''

    def send_line(self, line: str) -> int:
        if self.master is None:
            return 0
        try:
            os.write(self.master, (line.rstrip('\r\n') + '\r\n').encode())
            return 1
        except OSError:
            return 0

    def drop(self):
        """Close both ends (the device disappears; the symlink dangles)."""
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None

    def restore(self):
        if self.master is None:
            self._open()

    def close(self):
        self.drop()
        if self.link_path and os.path.islink(self.link_path):
            os.unlink(self.link_path)


# ---------------------------------------------------------------------------- encodings
