"""The console's web server alone (no ROS): the page and its assets, the token, the Origin check,
hello / state / reply messages, and that only validated commands reach the ROS side."""

import asyncio
import json

import pytest

from rov_bringup import commands
from rov_bringup.console_server import ConsoleConfigError, ConsoleServer

TOKEN = 'correct-horse-battery-staple'


@pytest.fixture
def server():
    got = []

    def on_command(cmd, reply):
        got.append(cmd)
        reply(True, f'did {cmd.describe()}')

    srv = ConsoleServer('127.0.0.1', 0, TOKEN, on_command, hello=lambda: {'cage': {'r': 1}})
    srv.start()
    srv.got = got
    yield srv
    srv.stop()


def _run(coro):
    return asyncio.run(asyncio.wait_for(coro, 30.0))


def test_refuses_a_public_bind_without_token():
    with pytest.raises(ConsoleConfigError, match='needs a token'):
        ConsoleServer('0.0.0.0', 0, None)


def test_page_assets_and_token(server):
    import aiohttp

    base = f'http://127.0.0.1:{server.port}'

    async def main():
        async with aiohttp.ClientSession() as s:
            async with s.get(f'{base}/') as r:
                assert r.status == 401
            async with s.get(f'{base}/?token=wrong') as r:
                assert r.status == 401
            async with s.get(f'{base}/?token={TOKEN}') as r:
                assert r.status == 200 and 'ROV DP console' in await r.text()
            for asset in ('console.js', 'console.css', 'vendor/uplot/uPlot.iife.min.js'):
                async with s.get(f'{base}/static/{asset}') as r:
                    assert r.status == 200, asset
            async with s.get(f'{base}/static/../console_server.py') as r:
                assert r.status in (403, 404)
            with pytest.raises(aiohttp.WSServerHandshakeError) as e:
                await s.ws_connect(f'{base}/ws')
            assert e.value.status == 401
            with pytest.raises(aiohttp.WSServerHandshakeError) as e:
                await s.ws_connect(f'{base}/ws?token={TOKEN}', origin='http://evil.example')
            assert e.value.status == 403

    _run(main())
    assert server.url == f'http://127.0.0.1:{server.port}/?token={TOKEN}'


def test_commands_hello_and_state(server):
    import aiohttp

    async def main():
        async with aiohttp.ClientSession() as s:
            url = f'http://127.0.0.1:{server.port}/ws?token={TOKEN}'
            async with s.ws_connect(url, origin=f'http://127.0.0.1:{server.port}') as ws:
                hello = await ws.receive_json()
                assert hello == {'cage': {'r': 1}, 'type': 'hello'}
                await ws.send_str(json.dumps({'id': 1, 'cmd': 'dp', 'on': True}))
                await ws.send_str(json.dumps({'id': 2, 'cmd': 'setpoint', 'n': 0, 'e': 0}))
                await ws.send_str('{not json')
                await ws.send_str(json.dumps({'id': 3, 'cmd': 'hold'}))
                replies = [await ws.receive_json() for _ in range(4)]
                by_id = {r['id']: r for r in replies}
                assert by_id[1]['ok'] and by_id[1]['message'] == 'did dp on'
                assert not by_id[2]['ok'] and 'setpoint rejected' in by_id[2]['message']
                assert by_id[None]['message'] == 'not JSON'
                assert by_id[3]['ok']
                for i in range(50):  # a burst: the page gets the newest, never a backlog
                    server.publish({'type': 'state', 'seq': i, 'x': float('nan')})
                seqs = []
                while not seqs or seqs[-1] != 49:
                    m = await ws.receive_json()
                    seqs.append(m['seq'])
                    assert m['x'] is None  # NaN -> null
                assert seqs == sorted(seqs)

    _run(main())
    assert [c.kind for c in server.got] == ['dp', 'hold']
    assert isinstance(server.got[0], commands.Command)
    assert server.n_refused == 1


def test_history_on_connect_events_never_coalesced_refusals_logged():
    import aiohttp

    refused = []
    srv = ConsoleServer(
        '127.0.0.1',
        0,
        None,
        lambda cmd, reply: reply(True, 'ok'),
        hello=lambda: {'version': 1},
        history=lambda: {'rows': [[1.0, 2.0]], 'events': [{'seq': 1, 'text': 'DP on'}]},
        on_refused=lambda what, why: refused.append((what, why)),
    ).start()

    async def main():
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(f'http://127.0.0.1:{srv.port}/ws') as ws:
                assert (await ws.receive_json())['type'] == 'hello'
                hist = await ws.receive_json()
                assert hist['type'] == 'history' and hist['rows'] == [[1.0, 2.0]]
                assert hist['events'][0]['text'] == 'DP on'
                for i in range(30):  # a burst of events: every one arrives, in order
                    srv.publish_event({'seq': i, 'text': f'e{i}', 'x': float('inf')})
                    srv.publish({'type': 'state', 'seq': i})
                events = []
                while len(events) < 30:
                    m = await ws.receive_json()
                    if m['type'] == 'event':
                        assert m['x'] is None
                        events.append(m['seq'])
                assert events == list(range(30))
                await ws.send_str(json.dumps({'id': 5, 'cmd': 'setpoint', 'n': 0, 'e': 0}))
                while (m := await ws.receive_json())['type'] != 'reply':
                    pass
                assert not m['ok']

    try:
        _run(main())
    finally:
        srv.stop()
    assert refused and refused[0][0] == 'setpoint' and 'setpoint rejected' in refused[0][1]
