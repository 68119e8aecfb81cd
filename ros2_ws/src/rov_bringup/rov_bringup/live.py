"""The launcher's live views: ``--foxglove [PORT]`` (Foxglove WebSocket server, foxglove_node.py)
and ``--console [PORT]`` (the operator console, console_node.py), added to the suite's executor.

``scripts/launch.py`` calls :func:`add_arguments`, :func:`check_arguments` and :func:`start`;
tests build the same nodes with :func:`make_console` / :func:`make_foxglove`.
"""

import os

from rov_bringup.console_server import TOKEN_ENV, ConsoleConfigError, check_bind

FOXGLOVE_PORT = 8765
CONSOLE_PORT = 8080


def add_arguments(ap):
    ap.add_argument(
        '--foxglove',
        metavar='PORT',
        nargs='?',
        type=int,
        const=FOXGLOVE_PORT,
        default=None,
        help=f'live view: a Foxglove WebSocket server on PORT (default {FOXGLOVE_PORT}) with '
        'every topic and a 3D scene (docs/console.md)',
    )
    ap.add_argument(
        '--console',
        metavar='PORT',
        nargs='?',
        type=int,
        const=CONSOLE_PORT,
        default=None,
        help=f'the operator console, a web page on http://127.0.0.1:PORT/ (default {CONSOLE_PORT})',
    )
    ap.add_argument(
        '--console-bind',
        metavar='ADDR',
        default='127.0.0.1',
        help='bind address of the console (default 127.0.0.1); any other address needs '
        '--console-token. The Foxglove server always binds 127.0.0.1 (its protocol has no '
        'authentication: tunnel it, e.g. ssh -L)',
    )
    ap.add_argument(
        '--console-token',
        metavar='TOKEN',
        default=None,
        help=f'access token of the console (>= 16 characters; default: ${TOKEN_ENV}); the page '
        'is then http://HOST:PORT/?token=TOKEN',
    )


def check_arguments(ap, a):
    for opt in ('foxglove', 'console'):
        port = getattr(a, opt)
        if port is not None and not 0 <= port <= 65535:
            ap.error(f'--{opt} PORT must be in 0..65535')
    if a.console is None and a.foxglove is None:
        return
    if a.console is None and a.console_bind != '127.0.0.1':
        ap.error('--console-bind goes with --console')
    if getattr(a, 'vehicle', 'sim') != 'sim':
        ap.error(
            '--console / --foxglove run with the simulated suite; beside a bridge start '
            '.venv/lib/rov_bringup/console_node or foxglove_node'
        )
    a.console_token = a.console_token or os.environ.get(TOKEN_ENV) or None
    try:
        check_bind(a.console_bind, a.console_token)
    except ConsoleConfigError as err:
        ap.error(str(err))


def make_console(port=CONSOLE_PORT, bind='127.0.0.1', token=None, **params):
    from rclpy.parameter import Parameter

    from rov_bringup.console_node import ConsoleNode

    values = dict(port=int(port), bind=bind, token=token or '', **params)
    return ConsoleNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def make_foxglove(port=FOXGLOVE_PORT, bind='127.0.0.1', **params):
    from rclpy.parameter import Parameter

    from rov_bringup.foxglove_node import FoxgloveNode

    values = dict(port=int(port), bind=bind, **params)
    return FoxgloveNode(parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def start(a, suite) -> list:
    """The nodes asked for by ``a`` (parsed options), added to ``suite`` (closed with it)."""
    nodes = []
    if a.foxglove is not None:
        nodes.append(('foxglove', make_foxglove(a.foxglove, '127.0.0.1')))
    if a.console is not None:
        nodes.append(('console', make_console(a.console, a.console_bind, a.console_token)))
    for name, n in nodes:
        suite.nodes[name] = n
        suite.add_node(n)
        if name == 'console':
            print(f'[launch] operator console: {n.server.url}', flush=True)
        else:
            print(
                f'[launch] Foxglove: Open connection -> ws://localhost:{n.port} '
                '(layout: ros2_ws/src/rov_bringup/config/foxglove_layout.json)',
                flush=True,
            )
    return [n for _name, n in nodes]
