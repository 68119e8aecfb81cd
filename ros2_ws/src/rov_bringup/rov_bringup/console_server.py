"""The operator console's web server: aiohttp on its own thread and asyncio loop. No rclpy.

Serves the page (``static/console/``) and one WebSocket, ``/ws``, with JSON text messages
(protocol in docs/console.md). The ROS side (``console_node.py``) talks to it only through
thread-safe calls: :meth:`ConsoleServer.publish` (a state message to every page; a page that is
still sending the previous one gets only the newest, so a slow browser never queues up or slows
the suite) and the ``reply`` callable handed to ``on_command`` (its answer to one page). Commands
from a page are parsed and validated here with ``commands.parse`` (the checks of rovctl) and only
valid ones reach ``on_command``, which must not block (it is called on the server's thread);
a refused one goes to ``on_refused`` (the event log). A page that connects gets ``hello`` and
then ``history()`` (what happened before it was opened); :meth:`ConsoleServer.publish_event`
sends an event to every page, never coalesced (events are rare; a state message may be dropped
for a newer one, an event must not).

Security: bound to 127.0.0.1 unless told otherwise; any other address needs a token (the caller
refuses to start without one, :func:`check_bind`), then every page load and WebSocket must carry
``?token=...`` (compared in constant time). A WebSocket whose ``Origin`` is not the page's own
host is refused (no cross-site WebSocket hijacking from another page in the operator's browser).
"""

import asyncio
import hmac
import json
import math
import os
import threading
from typing import Callable, Optional
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from rov_bringup import commands
from rov_bringup.console_config import (  # noqa: F401 - re-exported
    LOOPBACK,
    TOKEN_ENV,
    ConsoleConfigError,
    check_bind,
)

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'static', 'console')


class ConsoleServer:
    """aiohttp app on a thread; ``start()`` returns once it listens (``self.port`` is the bound
    port, also for port 0)."""

    def __init__(
        self,
        host: str = '127.0.0.1',
        port: int = 8080,
        token: Optional[str] = None,
        on_command: Optional[Callable] = None,
        hello: Optional[Callable[[], dict]] = None,
        static_dir: str = STATIC_DIR,
        history: Optional[Callable[[], dict]] = None,
        on_refused: Optional[Callable[[str, str], None]] = None,
    ):
        check_bind(host, token)
        self.host, self.port, self.token = host, int(port), token or None
        self.on_command = on_command or (lambda cmd, reply: reply(False, 'no command handler'))
        self.hello = hello or (lambda: {})
        self.history = history
        self.on_refused = on_refused or (lambda what, why: None)
        self.static_dir = static_dir
        self.loop: Optional[asyncio.AbstractEventLoop] = None
        self._clients = {}  # ws -> {'busy': bool, 'pending': str | None}
        self._thread: Optional[threading.Thread] = None
        self._ready = threading.Event()
        self._error: Optional[BaseException] = None
        self._runner = None
        self.n_commands = 0
        self.n_refused = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 10.0) -> 'ConsoleServer':
        self._thread = threading.Thread(target=self._run, name='console-http', daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise RuntimeError('the console web server did not start')
        if self._error is not None:
            raise self._error
        return self

    def _run(self):
        self.loop = asyncio.new_event_loop()
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._serve())
        except BaseException as err:  # noqa: BLE001 - reported to start()
            self._error = err
            self._ready.set()
            return
        self._ready.set()
        self.loop.run_forever()
        self.loop.run_until_complete(self._cleanup())
        self.loop.close()

    async def _serve(self):
        app = web.Application()
        app.router.add_get('/', self._index)
        app.router.add_get('/ws', self._ws)
        app.router.add_static('/static/', self.static_dir, show_index=False)
        self._runner = web.AppRunner(app, access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        sock = site._server.sockets[0]  # the bound port (port 0 -> ephemeral)
        self.port = sock.getsockname()[1]

    async def _cleanup(self):
        for ws in list(self._clients):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    def stop(self):
        if self.loop is not None and self.loop.is_running():
            self.loop.call_soon_threadsafe(self.loop.stop)
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    @property
    def url(self) -> str:
        host = self.host if self.host not in ('0.0.0.0', '::') else '127.0.0.1'
        q = f'?token={self.token}' if self.token else ''
        return f'http://{host}:{self.port}/{q}'

    @property
    def n_clients(self) -> int:
        return len(self._clients)

    # ------------------------------------------------------------------ thread-safe API
    def publish(self, msg: dict):
        """Send ``msg`` (JSON-able) to every connected page; callable from any thread."""
        if not self._clients or self.loop is None:
            return
        text = json.dumps(finite(msg), allow_nan=False, default=_json_default)
        self.loop.call_soon_threadsafe(self._broadcast, text)

    def publish_ordered(self, msg: dict):
        """Send ``msg`` (with its own ``type``) to every page, in order, never replaced by a
        newer message (the coverage map); callable from any thread."""
        if not self._clients or self.loop is None:
            return
        self.loop.call_soon_threadsafe(self._send_all, finite(msg))

    def publish_event(self, event: dict):
        """Send one ``event`` message to every page, in order, never replaced by a newer
        message (unlike :meth:`publish`); callable from any thread."""
        if not self._clients or self.loop is None:
            return
        msg = finite(dict(event, type='event'))
        self.loop.call_soon_threadsafe(self._send_all, msg)

    # ------------------------------------------------------------------ handlers
    def _authorized(self, request) -> bool:
        if self.token is None:
            return True
        got = request.query.get('token', '')
        return hmac.compare_digest(got.encode(), self.token.encode())

    async def _index(self, request):
        if not self._authorized(request):
            raise web.HTTPUnauthorized(text='console: a valid ?token= is required\n')
        return web.FileResponse(os.path.join(self.static_dir, 'index.html'))

    async def _ws(self, request):
        if not self._authorized(request):
            raise web.HTTPUnauthorized(text='console: a valid ?token= is required\n')
        origin = request.headers.get('Origin')
        if origin and urlsplit(origin).netloc != request.host:
            raise web.HTTPForbidden(text='console: cross-origin WebSocket refused\n')
        ws = web.WebSocketResponse(heartbeat=20.0, max_msg_size=64 * 1024)
        await ws.prepare(request)
        self._clients[ws] = {'busy': False, 'pending': None}
        try:
            await ws.send_str(json.dumps(dict(self.hello(), type='hello'), default=_json_default))
            if self.history is not None:
                hist = finite(dict(self.history(), type='history'))
                await ws.send_str(json.dumps(hist, allow_nan=False, default=_json_default))
            async for m in ws:
                if m.type == WSMsgType.TEXT:
                    self._on_text(ws, m.data)
                elif m.type == WSMsgType.ERROR:
                    break
        finally:
            self._clients.pop(ws, None)
        return ws

    def _on_text(self, ws, data: str):
        try:
            obj = json.loads(data)
        except ValueError:
            self._send(ws, {'type': 'reply', 'id': None, 'ok': False, 'message': 'not JSON'})
            return
        if not isinstance(obj, dict):
            obj = {'cmd': obj}
        mid = obj.get('id')
        if obj.get('type') == 'ping':  # latency probe of the page: echo
            self._send(ws, {'type': 'pong', 'id': mid, 't': obj.get('t')})
            return
        try:
            cmd = commands.parse(obj)
        except commands.CommandError as err:
            self.n_refused += 1
            self._send(ws, {'type': 'reply', 'id': mid, 'ok': False, 'message': str(err)})
            what = obj.get('cmd') if isinstance(obj.get('cmd'), str) else 'command'
            self.on_refused(str(what)[:40], str(err))
            return
        self.n_commands += 1

        def reply(ok: bool, message: str):  # any thread
            msg = {'type': 'reply', 'id': mid, 'cmd': cmd.describe(), 'ok': bool(ok)}
            msg['message'] = message
            self.loop.call_soon_threadsafe(self._send, ws, msg)

        self.on_command(cmd, reply)

    # ------------------------------------------------------------------ sending (loop thread)
    def _send(self, ws, msg: dict):
        if ws in self._clients and not ws.closed:
            self.loop.create_task(_safe_send(ws, json.dumps(msg, default=_json_default)))

    def _send_all(self, msg: dict):
        for ws in list(self._clients):
            self._send(ws, msg)

    def _broadcast(self, text: str):
        for ws, st in list(self._clients.items()):
            if st['busy']:
                st['pending'] = text  # only the newest waits
            else:
                st['busy'] = True
                self.loop.create_task(self._pump(ws, st, text))

    async def _pump(self, ws, st, text):
        try:
            while text is not None and not ws.closed:
                await ws.send_str(text)
                text, st['pending'] = st['pending'], None
        except (ConnectionError, RuntimeError):
            pass
        finally:
            st['busy'] = False


async def _safe_send(ws, text: str):
    try:
        await ws.send_str(text)
    except (ConnectionError, RuntimeError):
        pass


def finite(obj):
    """``obj`` with every non-finite float replaced by None (JSON has no NaN / inf)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f'not JSON serializable: {type(o).__name__}')
