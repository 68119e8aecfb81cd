"""Replay a recorded bridge log to a bridge as if the devices were live (no ROS).

    .venv/bin/python -m rov_bridge.replay LOG --config BRIDGE_YAML [--speed X] [--loop]
    scripts/bridge_replay LOG --config BRIDGE_YAML ...

The log is the format of rov_bridge.logfile (what the bridge's ``record_file`` writes; a sample
built from the genuine protocol samples is tests/data/bridge_sample.log). Each record goes to
the device end of the transport the bridge is configured with for its channel: a TCP server on
a ``tcp://`` port (the bridge connects to it as to the DVL), UDP datagrams to a ``udp://`` port,
and for a serial device path a pty whose slave is symlinked at that path (only where no real
device exists). Timing: the recorded times divided by ``--speed`` (0 = as fast as possible).
"""

import argparse
import os
import sys
import threading
import time
from typing import Dict, Iterable, List

from rov_bridge.endpoints import PtyPort, TcpLineServer, UdpLineSender
from rov_bridge.logfile import Record, read_log
from rov_bridge.transport import parse_transport

__all__ = ['flatten_params', 'load_bridge_transports', 'open_sinks', 'Replayer', 'main']


def flatten_params(d, prefix=''):
    """A nested ``ros__parameters`` dict -> {dotted name: value} (``{'dvl': {'baud': 9600}}``
    -> ``{'dvl.baud': 9600}``), as ROS 2 names the parameters of a YAML file."""
    out = {}
    for k, v in d.items():
        key = f'{prefix}.{k}' if prefix else str(k)
        if isinstance(v, dict):
            out.update(flatten_params(v, key))
        else:
            out[key] = v
    return out


def load_bridge_transports(path: str) -> Dict[str, str]:
    """input name -> transport string from a bridge parameter YAML (``/**/bridge`` section)."""
    import yaml

    with open(path) as f:
        doc = yaml.safe_load(f) or {}
    params = {}
    for key, sec in doc.items():
        if str(key).rstrip('/').endswith('bridge') and isinstance(sec, dict):
            params.update(flatten_params(sec.get('ros__parameters', {}) or {}))
    return {
        name: str(params.get(f'{name}.transport', '') or '')
        for name in ('dvl', 'usbl', 'compass', 'depth')
    }


def open_sinks(transports: Dict[str, str], channels: Iterable[str]):
    """Device ends for the channels of a log: channel -> sink (shared per transport)."""
    by_transport, out = {}, {}
    for ch in channels:
        tr = transports.get(ch, '')
        if not tr:
            raise ValueError(f'channel {ch!r} of the log has no transport in the bridge config')
        if tr not in by_transport:
            spec = parse_transport(tr)
            if spec.kind == 'tcp':
                by_transport[tr] = TcpLineServer(spec.target, spec.port)
            elif spec.kind == 'udp':
                host = '127.0.0.1' if spec.target in ('0.0.0.0', '') else spec.target
                by_transport[tr] = UdpLineSender(host, spec.port)
            elif spec.kind == 'serial':
                path = spec.target
                if os.path.exists(path) and not os.path.islink(path):
                    raise ValueError(
                        f'{path} is a real device: replay onto a pty needs a '
                        'path that does not exist (or a symlink)'
                    )
                by_transport[tr] = PtyPort(path)
            else:
                raise ValueError(f'channel {ch!r}: transport {tr!r} cannot be replayed')
        out[ch] = by_transport[tr]
    return out, list(by_transport.values())


class Replayer:
    """Plays records onto sinks (objects with ``send_line(str)``) with the recorded timing."""

    def __init__(self, records: List[Record], sinks: Dict[str, object], speed: float = 1.0):
        self.records = list(records)
        self.sinks = sinks
        self.speed = float(speed)
        self.sent = 0
        self.skipped = 0
        self._stop = threading.Event()

    def stop(self):
        self._stop.set()

    def run(self, loops: int = 1) -> int:
        for _ in range(max(1, loops)):
            t0 = time.monotonic()
            r0 = self.records[0].t if self.records else 0.0
            for r in self.records:
                if self._stop.is_set():
                    return self.sent
                if self.speed > 0:
                    delay = t0 + (r.t - r0) / self.speed - time.monotonic()
                    if delay > 0 and self._stop.wait(delay):
                        return self.sent
                sink = self.sinks.get(r.channel)
                if sink is None:
                    self.skipped += 1
                    continue
                sink.send_line(r.payload.decode('ascii', errors='replace'))
                self.sent += 1
        return self.sent


def _wait_for_tcp_clients(sinks, timeout: float) -> bool:
    servers = [s for s in sinks if isinstance(s, TcpLineServer)]
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if all(s.clients for s in servers):
            return True
        time.sleep(0.05)
    return not servers


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='bridge_replay', description=__doc__.split('\n\n')[0])
    ap.add_argument('log', help='recorded log (rov_bridge.logfile format)')
    ap.add_argument('--config', required=True, help='the bridge parameter YAML to feed')
    ap.add_argument('--speed', type=float, default=1.0, help='x real time; 0 = no waiting')
    ap.add_argument('--loop', type=int, default=1, help='play the log this many times')
    ap.add_argument(
        '--wait',
        type=float,
        default=10.0,
        help='seconds to wait for the bridge to connect to the TCP ports',
    )
    ap.add_argument(
        '--delay',
        type=float,
        default=1.0,
        help='seconds between opening the device ends and the first record (time '
        'for the bridge to open a pty)',
    )
    a = ap.parse_args(argv)
    if a.speed < 0:
        ap.error('--speed must be >= 0')
    with open(a.log) as f:
        records = list(read_log(f))
    channels = sorted({r.channel for r in records})
    sinks, ends = open_sinks(load_bridge_transports(a.config), channels)
    try:
        for ch in channels:
            s = sinks[ch]
            where = getattr(s, 'url', None) or getattr(s, 'path', None) or 'udp://%s:%d' % s.addr
            print(f'[replay] {ch}: {where}', flush=True)
        if not _wait_for_tcp_clients(ends, a.wait):
            print('[replay] warning: no bridge connected to the TCP port(s) yet', flush=True)
        time.sleep(max(0.0, a.delay))
        rp = Replayer(records, sinks, a.speed)
        n = rp.run(a.loop)
        time.sleep(0.2)  # let the last lines drain
        print(f'[replay] {n} lines sent ({len(records)} records x {a.loop})', flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        for e in ends:
            e.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
