"""The operator console's memory: what happened before the page was opened. Pure (no rclpy).

* :class:`History`: the vehicle's recent past, one row per ``HISTORY_DT_S`` of sim time for the
  last ``HISTORY_S`` sim-seconds (estimate N, E, D, heading, setpoint depth, the controller's
  errors, DP on); it seeds the page's track, plots and depth view when a page connects.
* :class:`EventLog`: the last ``EVENTS_KEEP`` events (mode changes, DP on / off, thrusters
  armed / disarmed, alarms raised and cleared, new setpoints, the page's commands and their
  answers, refusals with their reasons, warnings the suite's nodes logged), rate-limited so that
  one repeating message cannot flush the others out.
* :class:`ConsoleMemory`: both, and the watcher that turns the console state
  (``console_state.ConsoleState``) into events by comparing it with what it saw before.

The console node feeds it on the executor thread; the web server reads it on its own thread when
a page connects (``history_message``), so both containers are guarded by a lock.
"""

import math
import re
import threading
import time
from collections import deque
from typing import Callable, Dict, List, Optional

from rov_bringup.console_state import _num, alarms, setpoint_of

#: sim-seconds of history kept, and its sampling period (sim s): 5 min at 5 Hz = 1500 rows
HISTORY_S = 300.0
HISTORY_DT_S = 0.2
#: the columns of a history row (SI units and degrees, NED; None = unknown)
HISTORY_FIELDS = ('t', 'n', 'e', 'd', 'yaw_deg', 'sp_d', 'err_ne', 'err_d', 'err_yaw_deg', 'dp')
#: events kept (and sent to a page when it connects)
EVENTS_KEEP = 200
#: the same event (same kind, same text up to its numbers) at most once per this many wall s
RATE_LIMIT_S = 2.0
#: an alarm counts as cleared once it has been absent for this many sim-seconds (a gated fix
#: or a one-frame saturation does not make a raise / clear pair every second)
ALARM_CLEAR_S = 2.0
#: alarms that are one-off by nature (fixes gated since the diagnostics before): logged when
#: raised, at most once per TRANSIENT_REPEAT_S (wall) each, never "cleared"
TRANSIENT_ALARMS = ('gated_',)
TRANSIENT_REPEAT_S = 30.0
#: a setpoint that moved less than this is the same setpoint (m, deg)
SETPOINT_EPS_M = 0.005
SETPOINT_EPS_DEG = 0.05
#: history rows: time and positions rounded to 1 mm / 0.01 deg (a smaller hello message)
_ROUND = 3

LEVELS = ('info', 'warn', 'error')
_NUMBER = re.compile(r'[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?')


def _r(x, nd=_ROUND):
    if x is None:
        return None
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


class History:
    """Rows of ``HISTORY_FIELDS``, at most one per ``dt_s`` of sim time, the last ``keep_s``."""

    def __init__(self, keep_s: float = HISTORY_S, dt_s: float = HISTORY_DT_S):
        self.keep_s, self.dt_s = float(keep_s), float(dt_s)
        self._rows = deque()
        self._lock = threading.Lock()

    def due(self, t: float) -> bool:
        """Would a row at sim time ``t`` be kept (a period after the last, or time went back)?"""
        if not self._rows:
            return True
        last = self._rows[-1][0]
        return t < last - 1.0 or t - last >= self.dt_s * 0.999

    def add(self, row) -> bool:
        """Add ``row`` (a sequence in the order of HISTORY_FIELDS) if it is due; sim time going
        back by more than a second (a restarted sim) starts a new history."""
        t = float(row[0])
        if not math.isfinite(t) or not self.due(t):
            return False
        with self._lock:
            if self._rows and t < self._rows[-1][0] - 1.0:
                self._rows.clear()
            self._rows.append(tuple(_r(v) for v in row))
            while self._rows and self._rows[0][0] < t - self.keep_s:
                self._rows.popleft()
        return True

    def rows(self) -> List[list]:
        with self._lock:
            return [list(r) for r in self._rows]

    def __len__(self):
        return len(self._rows)


class EventLog:
    """The last ``keep`` events, ``{'seq', 't_wall', 'sim_t', 'kind', 'level', 'text'}``; seq
    grows by one per event kept (a page merges the history and the live events by seq)."""

    def __init__(self, keep: int = EVENTS_KEEP, rate_limit_s: float = RATE_LIMIT_S):
        self.rate_limit_s = float(rate_limit_s)
        self._events = deque(maxlen=int(keep))
        self._lock = threading.Lock()
        self._last: Dict[str, float] = {}  # key -> wall time of its last kept event
        self._suppressed: Dict[str, int] = {}
        self.seq = 0
        self.n_suppressed = 0

    @staticmethod
    def key(kind: str, text: str) -> str:
        return f'{kind}:{_NUMBER.sub("#", text)}'

    def add(
        self,
        kind: str,
        level: str,
        text: str,
        sim_t: Optional[float] = None,
        t_wall: Optional[float] = None,
        key: Optional[str] = None,
        rate_limit_s: Optional[float] = None,
    ) -> Optional[dict]:
        """The event kept, or None when it repeats one of the last ``rate_limit_s`` (counted,
        and the next one kept says how many were left out)."""
        if level not in LEVELS:
            raise ValueError(f'event level {level!r} is not one of {LEVELS}')
        t_wall = float(time.time() if t_wall is None else t_wall)
        key = key or self.key(kind, text)
        with self._lock:
            last = self._last.get(key)
            limit = self.rate_limit_s if rate_limit_s is None else float(rate_limit_s)
            if last is not None and 0.0 <= t_wall - last < limit:
                self._suppressed[key] = self._suppressed.get(key, 0) + 1
                self.n_suppressed += 1
                return None
            self._last[key] = t_wall
            n = self._suppressed.pop(key, 0)
            if n:
                text = f'{text} (+{n} like it left out)'
            self.seq += 1
            ev = {
                'seq': self.seq,
                't_wall': t_wall,
                'sim_t': _r(sim_t),
                'kind': kind,
                'level': level,
                'text': text,
            }
            self._events.append(ev)
            if len(self._last) > 4 * self._events.maxlen:  # bounded, like the events
                old = sorted(self._last, key=self._last.get)[: len(self._last) // 2]
                for k in old:
                    self._last.pop(k, None)
                    self._suppressed.pop(k, None)
            return dict(ev)

    def events(self) -> List[dict]:
        with self._lock:
            return [dict(e) for e in self._events]

    def __len__(self):
        return len(self._events)


def _fmt_sp(sp: dict) -> str:
    return (
        f'N {sp["n"]:.2f} m, E {sp["e"]:.2f} m, D {sp["d"]:.2f} m, '
        f'heading {sp["yaw_deg"] % 360.0:.1f} deg'
    )


class ConsoleMemory:
    """History + event log + the watcher. ``on_event`` (optional) gets every event kept, e.g. to
    send it to the pages at once."""

    def __init__(
        self,
        history: Optional[History] = None,
        log: Optional[EventLog] = None,
        on_event: Optional[Callable[[dict], None]] = None,
        alarm_clear_s: float = ALARM_CLEAR_S,
    ):
        self.history = history or History()
        self.log = log or EventLog()
        self.on_event = on_event
        self.alarm_clear_s = float(alarm_clear_s)
        self._seen: Dict[str, object] = {}  # what the watcher saw last
        self._alarms: Dict[str, dict] = {}  # id -> alarm, raised and not yet cleared
        self._absent_since: Dict[str, float] = {}  # id -> sim time it went missing

    # ------------------------------------------------------------------ events
    def event(
        self, kind, level, text, sim_t=None, t_wall=None, key=None, rate_limit_s=None
    ) -> Optional[dict]:
        ev = self.log.add(kind, level, text, sim_t, t_wall, key=key, rate_limit_s=rate_limit_s)
        if ev is not None and self.on_event is not None:
            self.on_event(ev)
        return ev

    def command(self, describe: str, ok: bool, message: str, sim_t=None, t_wall=None):
        """The answer to one of the page's commands (or its refusal before any request)."""
        if ok:
            return self.event('command', 'info', f'{describe}: {message}', sim_t, t_wall)
        kind = 'rejected' if 'rejected' in message else 'refused'
        text = message if message.startswith(describe) else f'{describe}: {message}'
        return self.event(kind, 'warn', text, sim_t, t_wall)

    def log_message(self, node: str, level: str, text: str, sim_t=None, t_wall=None):
        """A warning or error one of the suite's nodes logged (``/rosout``)."""
        kind = 'rejected' if 'rejected' in text else 'log'
        return self.event(kind, level, f'{node}: {text}', sim_t, t_wall)

    def observe(self, st, t_wall=None, with_alarms: bool = True) -> List[dict]:
        """Compare the console state ``st`` with what was seen before: DP on / off, thrusters
        armed / disarmed, the controller's mode (and its reason), a new setpoint and (when
        ``with_alarms``) alarms raised and cleared. -> the events kept."""
        out = []
        sim_t = st.est[0] if st.est else None

        def ev(kind, level, text, key=None):
            e = self.event(kind, level, text, sim_t, t_wall, key=key)
            if e is not None:
                out.append(e)

        seen = self._seen
        if st.dp_enabled is not None and st.dp_enabled != seen.get('dp_enabled'):
            ev('dp', 'info', 'DP on' if st.dp_enabled else 'DP off', key=f'dp:{st.dp_enabled}')
            seen['dp_enabled'] = st.dp_enabled
        if st.thrusters_enabled is not None and st.thrusters_enabled != seen.get('armed'):
            on = st.thrusters_enabled
            ev(
                'armed',
                'warn' if on else 'info',
                'thrusters armed (thrusters/enabled true)'
                if on
                else 'thrusters disarmed (thrusters/enabled false)',
                key=f'armed:{on}',
            )
            seen['armed'] = on
        mode = st.dp_state.get('mode')
        if mode is not None and mode != seen.get('mode'):
            before = seen.get('mode')
            why = st.dp_state.get('reason') or ''
            text = f'{before} -> {mode}' if before else f'{mode}'
            ev('mode', 'error' if mode == 'stale' else 'info', text + (f': {why}' if why else ''))
            seen['mode'] = mode
        sp = setpoint_of(st.dp_state)
        if sp is not None:
            old = seen.get('setpoint')
            moved = old is None or (
                max(abs(sp[k] - old[k]) for k in ('n', 'e', 'd')) > SETPOINT_EPS_M
                or abs((sp['yaw_deg'] - old['yaw_deg'] + 180.0) % 360.0 - 180.0) > SETPOINT_EPS_DEG
            )
            if moved:
                ev('setpoint', 'info', _fmt_sp(sp), key=f'sp:{seen.get("n_sp", 0)}')
                seen['setpoint'] = sp
                seen['n_sp'] = seen.get('n_sp', 0) + 1
        if with_alarms:
            out += self._watch_alarms(alarms(st), sim_t, t_wall)
        return out

    def _watch_alarms(self, active: List[dict], sim_t, t_wall) -> List[dict]:
        out = []
        now = sim_t if sim_t is not None else float(time.time() if t_wall is None else t_wall)
        ids = set()
        for a in active:
            ids.add(a['id'])
            self._absent_since.pop(a['id'], None)
            if a['id'].startswith(TRANSIENT_ALARMS):
                e = self.event('alarm', a['level'], a['text'], sim_t, t_wall,
                               key=f'a+{a["id"]}', rate_limit_s=TRANSIENT_REPEAT_S)  # fmt: skip
                out += [e] if e is not None else []
            elif a['id'] not in self._alarms:
                self._alarms[a['id']] = a
                e = self.event('alarm', a['level'], a['text'], sim_t, t_wall, key=f'a+{a["id"]}')
                if e is not None:
                    out.append(e)
        for aid in [i for i in self._alarms if i not in ids]:
            t0 = self._absent_since.setdefault(aid, now)
            if now < t0 or now - t0 >= self.alarm_clear_s:
                a = self._alarms.pop(aid)
                self._absent_since.pop(aid, None)
                e = self.event('cleared', 'info', a['text'], sim_t, t_wall,
                               key=f'a-{aid}')  # fmt: skip
                if e is not None:
                    out.append(e)
        return out

    # ------------------------------------------------------------------ history
    def sample(self, st, t_wall=None) -> bool:
        """One history row from the newest estimate, if one is due (``HISTORY_DT_S``); then the
        alarms are watched too (at the history's rate, not at every estimate). -> sampled."""
        if not st.est:
            return False
        t, eta, _P = st.est
        if not self.history.due(t):
            return False
        ds = st.dp_state
        dp = ds.get('mode') == 'dp'
        sp = setpoint_of(ds)
        err = [ds.get(k) if dp else None for k in ('error_ne', 'error_d', 'error_yaw_deg')]
        row = (
            t,
            eta[0],
            eta[1],
            eta[2],
            math.degrees(eta[3]),
            sp['d'] if sp else None,
            *[_num(x) for x in err],
            1 if dp else 0,
        )
        self.history.add(row)
        self.observe(st, t_wall, with_alarms=True)
        return True

    def history_message(self) -> dict:
        """The ``history`` message a page gets when it connects."""
        return {
            'type': 'history',
            'fields': list(HISTORY_FIELDS),
            'dt_s': self.history.dt_s,
            'keep_s': self.history.keep_s,
            'rows': self.history.rows(),
            'events': self.log.events(),
        }
