"""The console node's pilot streams on a real graph (no browser, no sim): a WebSocket client
plays the page. A jog stream that stops without its zero (a closed page, a dead browser) gets
one zero velocity on dp/cmd_vel from the node (the deadman, JOG_DEADMAN_S) and nothing after;
a released jog is a zero at once; a gamepad message is a sensor_msgs/Joy in the joy node's
layout; a jog beyond the limits is refused with the reason and publishes nothing."""

import asyncio
import json
import threading
import time

import pytest
from rclpy.executors import SingleThreadedExecutor

from rov_bringup import console_browser as cb
from rov_bringup.console_node import JOG_DEADMAN_S
from rov_msgs_py import contract as c

pytestmark = pytest.mark.usefixtures('rclpy_default')


class Page(threading.Thread):
    """A WebSocket client on its own thread and loop: ``script`` is a list of (delay_s, msg)."""

    def __init__(self, port, script):
        super().__init__(daemon=True)
        self.port, self.script = port, script
        self.replies, self.error, self.sent_at = [], None, []
        self.done = threading.Event()

    def run(self):
        try:
            asyncio.run(self._main())
        except Exception as err:  # noqa: BLE001 - reported by the test
            self.error = err
        finally:
            self.done.set()

    async def _main(self):
        import aiohttp

        base = f'127.0.0.1:{self.port}'
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(f'http://{base}/ws', origin=f'http://{base}') as ws:
                for delay, msg in self.script:
                    await asyncio.sleep(delay)
                    await ws.send_str(json.dumps(msg))
                    self.sent_at.append(time.monotonic())
                t_end = time.monotonic() + 2.0
                while time.monotonic() < t_end:
                    try:
                        m = await ws.receive_json(timeout=0.2)
                    except (asyncio.TimeoutError, TypeError):
                        continue
                    if m.get('type') == 'reply':
                        self.replies.append(m)


@pytest.fixture
def graph():
    from rclpy.parameter import Parameter

    from rov_bringup.console_node import ConsoleNode

    console = ConsoleNode(
        namespace=c.DEFAULT_NAMESPACE, parameter_overrides=[Parameter('port', value=0)]
    )
    probe = cb.make_probe()
    ex = SingleThreadedExecutor()
    ex.add_node(console)
    ex.add_node(probe)
    yield console, probe, ex
    ex.shutdown()
    probe.destroy_node()
    console.destroy_node()


def _spin_until(ex, pred, timeout_s):
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end and not pred():
        ex.spin_once(timeout_sec=0.02)
    return pred()


def test_jog_deadman_release_joy_and_refusal(graph):
    console, probe, ex = graph
    matched = lambda: all(console._pubs[k].get_subscription_count() for k in ('jog', 'joy'))  # noqa: E731
    assert _spin_until(ex, matched, 30.0), 'the probe never matched the console publishers'
    surge = {'cmd': 'jog', 'u': 0.3}
    script = [(0.2, surge)] + [(0.1, surge)] * 4  # 0.5 s of a held key, then silence
    page = Page(console.server.port, script)
    page.start()
    assert _spin_until(ex, lambda: len(page.sent_at) == len(script), 30.0), page.error
    t_last = page.sent_at[-1]
    # the deadman: one zero JOG_DEADMAN_S after the last jog (wall), then nothing
    assert _spin_until(ex, lambda: probe.cmd_vel and probe.cmd_vel[-1][1] == [0.0] * 4, 10.0)
    t_zero = probe.cmd_vel[-1][0]
    moving = [v for _t, v in probe.cmd_vel if v != [0.0] * 4]
    assert len(moving) == len(script) and all(v == pytest.approx([0.3, 0, 0, 0]) for v in moving)
    assert t_zero - t_last >= JOG_DEADMAN_S - 0.05, t_zero - t_last
    n = len(probe.cmd_vel)
    _spin_until(ex, lambda: False, 1.0)
    assert len(probe.cmd_vel) == n, probe.cmd_vel[n:]  # one zero, not a stream of them
    assert any('no key from the page' in e['text'] for e in console.memory.log.events())
    assert page.done.wait(10.0) and page.error is None

    # released keys: zero at once, no deadman after; a gamepad; a refused jog
    probe.cmd_vel.clear()
    pad_axes, pad_buttons = [0.0, -0.5, 0.0, 0.0], [0.0] * 4 + [1.0] + [0.0] * 12  # LB held
    script = [
        (0.2, {'cmd': 'jog', 'v': -0.2}),
        (0.1, {'cmd': 'jog'}),
        (0.1, {'cmd': 'joy', 'mapping': 'standard', 'axes': pad_axes, 'buttons': pad_buttons}),
        (0.1, {'id': 9, 'cmd': 'jog', 'u': 9.0}),
    ]
    page = Page(console.server.port, script)
    page.start()
    assert _spin_until(ex, lambda: page.done.is_set(), 30.0) and page.error is None, page.error
    _spin_until(ex, lambda: False, 0.5)
    assert [v for _t, v in probe.cmd_vel] == [[0.0, -0.2, 0.0, 0.0], [0.0] * 4], probe.cmd_vel
    _t, axes, buttons = probe.joy[-1]
    assert len(axes) == 6 and axes[1] == pytest.approx(0.5) and buttons[9] == 1, (axes, buttons)
    r = [m for m in page.replies if m.get('id') == 9]
    assert r and not r[0]['ok'] and 'jog beyond 2 m/s' in r[0]['message'], page.replies
