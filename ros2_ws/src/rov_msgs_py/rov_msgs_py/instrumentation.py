"""Benchmark instrumentation (scripts/bench_graph.py), off unless its environment variable
names a directory: ``StampLog`` (latency probes of the sim and the allocator) and
``CallbackTimes`` (each callback's wall time, per node). Pure: no rclpy."""

import json
import os
import time
from typing import Optional

#: environment variable naming a directory: the latency probes of the sim and the allocator
#: (StampLog) write there at shutdown (scripts/bench_graph.py)
STAMP_LOG_ENV = 'ROV_STAMP_LOG_DIR'
#: a directory: every LeanNode times its subscription and timer callbacks and writes
#: <dir>/<node name>.json when destroyed (CallbackTimes; scripts/bench_graph.py)
CALLBACK_TIMES_ENV = 'ROV_CALLBACK_TIMES_DIR'


class StampLog:
    """Latency probe: ``mark(stamp_ns)`` records (frame stamp, CLOCK_MONOTONIC ns) the first time
    a stamp is seen, when the environment variable ``ROV_STAMP_LOG_DIR`` names a directory
    (else it does nothing, at the cost of one attribute test). ``flush()`` (at node shutdown)
    writes ``<dir>/<name>.csv``. CLOCK_MONOTONIC is one clock for every process of the machine,
    so the sim's and the allocator's files of a --multiprocess run can be joined on the stamp."""

    MAX_ROWS = 2_000_000

    def __init__(self, name: str):
        d = os.environ.get(STAMP_LOG_ENV, '')
        self.path = os.path.join(d, f'{name}.csv') if d else None
        self.enabled = self.path is not None
        self._rows = []
        self._last = None

    def mark(self, stamp_ns: int):
        if not self.enabled or stamp_ns == self._last or len(self._rows) >= self.MAX_ROWS:
            return
        self._last = stamp_ns
        self._rows.append((stamp_ns, time.monotonic_ns()))

    def flush(self):
        if not self.enabled or not self._rows:
            return
        with open(self.path, 'w') as f:
            f.write('stamp_ns,monotonic_ns\n')
            f.writelines(f'{a},{b}\n' for a, b in self._rows)
        self._rows = []


class CallbackTimes:
    """Wall and CPU time of every call of a node's subscription and timer callbacks, written
    as ``<dir>/<node name>.json`` ({callback: [wall ns of each call]}) and
    ``<dir>/<node name>.cpu.json`` (the thread's CPU ns of each call: what a loaded machine's
    preemption does not inflate) by :meth:`dump`. A LeanNode creates one when
    ``ROV_CALLBACK_TIMES_DIR`` is set (:meth:`from_env`) and wraps its callbacks with
    :meth:`wrap`; without it the production callbacks carry nothing of this."""

    def __init__(self, directory: str):
        self.directory = directory
        self.times = {}
        self.cpu = {}

    @classmethod
    def from_env(cls) -> Optional['CallbackTimes']:
        d = os.environ.get(CALLBACK_TIMES_ENV)
        return cls(d) if d else None

    def wrap(self, callback, what: str, node):
        """``callback`` timed; like LeanNode's own wrapper it does nothing once ``node`` is
        destroyed (``node._destroyed``)."""
        times = self.times
        name = f'{what} {getattr(callback, "__qualname__", "").split(".")[-1]}'
        while name in times:
            name += "'"
        acc = times[name] = []
        cpu = self.cpu[name] = []
        clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns

        def live(*a):
            if node._destroyed:
                return None
            c0 = cpu_clock()
            t0 = clock()
            try:
                return callback(*a)
            finally:
                acc.append(clock() - t0)
                cpu.append(cpu_clock() - c0)

        return live

    def dump(self, node_name: str) -> None:
        if self.times:
            with open(os.path.join(self.directory, f'{node_name}.json'), 'w') as f:
                json.dump(self.times, f)
            with open(os.path.join(self.directory, f'{node_name}.cpu.json'), 'w') as f:
                json.dump(self.cpu, f)
