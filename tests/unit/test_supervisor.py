"""rov_bringup.supervisor: respawn with backoff, reset after a stable run, give up on a crash loop
(real child processes, an injected clock)."""

import subprocess
import sys

from rov_bringup.supervisor import RespawnPolicy, Supervisor

SLEEP = [sys.executable, '-c', 'import time; time.sleep(60)']


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _kill(sup, name):
    p = sup.children[name].proc
    p.kill()
    p.wait()


def test_backoff_doubles_and_caps():
    pol = RespawnPolicy(backoff_s=0.5, backoff_max_s=4.0)
    assert [pol.delay(k) for k in (1, 2, 3, 4, 5)] == [0.5, 1.0, 2.0, 4.0, 4.0]


def test_dead_child_is_respawned_after_its_backoff_and_others_untouched():
    clk = Clock()
    sup = Supervisor([('a', SLEEP), ('b', SLEEP)], RespawnPolicy(backoff_s=0.5), clock=clk)
    sup.start()
    try:
        pid_b = sup.pid('b')
        _kill(sup, 'a')
        assert sup.poll() == [('died', 'a', -9)]
        assert not sup.alive('a')
        clk.t = 0.49
        assert sup.poll() == []
        clk.t = 0.5
        ev = sup.poll()
        assert [e[:2] for e in ev] == [('respawned', 'a')] and sup.alive('a')
        assert sup.pid('b') == pid_b
        # a second quick death: twice the backoff
        _kill(sup, 'a')
        clk.t = 1.0
        assert sup.poll() == [('died', 'a', -9)]
        clk.t = 1.99
        assert sup.poll() == []
        clk.t = 2.0
        assert [e[:2] for e in sup.poll()] == [('respawned', 'a')]
        # after a stable run the backoff starts again at 0.5 s
        clk.t = 40.0
        _kill(sup, 'a')
        assert sup.poll() == [('died', 'a', -9)]
        clk.t = 40.5
        assert [e[:2] for e in sup.poll()] == [('respawned', 'a')]
    finally:
        for _n, p in sup.procs():
            p.kill()


def test_crash_loop_gives_up_and_unlisted_children_are_not_respawned():
    clk = Clock()
    crash = [sys.executable, '-c', 'raise SystemExit(3)']
    sup = Supervisor(
        [('loop', crash), ('vehicle', crash)],
        RespawnPolicy(backoff_s=0.1, max_restarts=2, window_s=100.0),
        clock=clk,
        respawned=['loop'],
    )
    sup.start()
    events = []
    for _ in range(200):
        for p in [ch.proc for ch in sup.children.values() if ch.proc is not None]:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        clk.t += 1.0
        events += sup.poll()
        if all(ch.gave_up for ch in sup.children.values()):
            break
    assert ('gave_up', 'vehicle', 1) in events
    died = [e for e in events if e[:2] == ('died', 'loop')]
    assert len(died) == 3 and all(e[2] == 3 for e in died)
    assert ('gave_up', 'loop', 3) in events
    assert sup.procs() == []
