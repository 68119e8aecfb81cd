"""Process supervision of the ``--multiprocess`` suite: respawn with backoff (no ROS here).

The policy (docs/architecture.md, "When a node dies"):

* A node process that exits (crash, ``kill -9``, OOM) is reported at once (``poll``), and the
  launcher takes its safe action through the ROS interfaces (thrusters gate off, DP off).
* It is started again after a backoff: ``backoff_s`` doubling per consecutive death up to
  ``backoff_max_s``; a node that ran ``stable_s`` resets its backoff.
* More than ``max_restarts`` deaths of one node within ``window_s`` give up: ``poll`` reports
  ``'gave_up'`` and the launcher stops the suite (thrust is already zero).

Wall time only (``time.monotonic``): a crash loop must back off in real time whatever the sim's
speed.
"""

import subprocess
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Tuple


@dataclass
class RespawnPolicy:
    respawn: bool = True
    backoff_s: float = 0.5
    backoff_max_s: float = 8.0
    stable_s: float = 30.0
    max_restarts: int = 5
    window_s: float = 120.0

    def delay(self, consecutive: int) -> float:
        """Backoff before restart number ``consecutive`` (1 = the first after a death)."""
        return min(self.backoff_max_s, self.backoff_s * 2.0 ** max(0, consecutive - 1))


@dataclass
class Child:
    name: str
    cmd: List[str]
    proc: Optional[subprocess.Popen] = None
    started_at: float = 0.0
    consecutive: int = 0  # deaths since the node last ran stable_s
    deaths: List[float] = field(default_factory=list)  # monotonic times, within window_s
    restart_at: Optional[float] = None  # pending restart
    gave_up: bool = False


class Supervisor:
    """Start, watch and respawn child processes.

    ``poll()`` returns a list of events ``(kind, name, detail)``: ``('died', name, returncode)``,
    ``('respawned', name, pid)``, ``('gave_up', name, deaths_in_window)``.
    """

    def __init__(
        self,
        specs: Sequence[Tuple[str, List[str]]],
        policy: RespawnPolicy = None,
        popen: Callable[[List[str]], subprocess.Popen] = subprocess.Popen,
        clock: Callable[[], float] = time.monotonic,
        respawned: Optional[Sequence[str]] = None,
    ):
        """``respawned``: the names restarted on death (default all); the others give up."""
        self.policy = policy or RespawnPolicy()
        self.respawned = set(respawned) if respawned is not None else {n for n, _ in specs}
        self._popen = popen
        self._clock = clock
        self.children = {name: Child(name, list(cmd)) for name, cmd in specs}

    def start(self):
        for ch in self.children.values():
            self._spawn(ch)

    def _spawn(self, ch: Child):
        ch.proc = self._popen(ch.cmd)
        ch.started_at = self._clock()
        ch.restart_at = None

    def pid(self, name: str) -> Optional[int]:
        ch = self.children[name]
        return ch.proc.pid if ch.proc is not None and ch.proc.poll() is None else None

    def alive(self, name: str) -> bool:
        return self.pid(name) is not None

    def poll(self) -> List[tuple]:
        now = self._clock()
        events = []
        p = self.policy
        for ch in self.children.values():
            if ch.gave_up:
                continue
            if ch.proc is not None and ch.proc.poll() is not None:
                rc = ch.proc.returncode
                ch.proc = None
                if now - ch.started_at >= p.stable_s:
                    ch.consecutive = 0
                ch.consecutive += 1
                ch.deaths = [t for t in ch.deaths if now - t <= p.window_s] + [now]
                events.append(('died', ch.name, rc))
                if (
                    not p.respawn
                    or ch.name not in self.respawned
                    or len(ch.deaths) > p.max_restarts
                ):
                    ch.gave_up = True
                    events.append(('gave_up', ch.name, len(ch.deaths)))
                    continue
                ch.restart_at = now + p.delay(ch.consecutive)
            if ch.proc is None and ch.restart_at is not None and now >= ch.restart_at:
                self._spawn(ch)
                events.append(('respawned', ch.name, ch.proc.pid))
        return events

    def procs(self) -> List[Tuple[str, subprocess.Popen]]:
        """(name, Popen) of the running children (for suite.stop_children)."""
        return [(ch.name, ch.proc) for ch in self.children.values() if ch.proc is not None]
