"""The launcher's live views: ``--foxglove [PORT]`` (Foxglove WebSocket server, foxglove_node.py)
and ``--console [PORT]`` (the operator console, console_node.py), added to the suite's executor.

The launcher (rov_bringup.launcher) calls :func:`add_arguments`, :func:`check` (on its
LaunchConfig) and :func:`start`; tests build the same nodes with :func:`make_console` /
:func:`make_foxglove`.
"""

import os
from typing import Optional

from rov_bringup.console_config import TOKEN_ENV, ConsoleConfigError, check_bind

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


def check(cfg) -> Optional[str]:
    """Why the live-view options of ``cfg`` (a LaunchConfig) cannot be used, else None; the
    console token defaults to the environment's."""
    for opt in ('foxglove', 'console'):
        port = getattr(cfg, opt)
        if port is not None and not 0 <= port <= 65535:
            return f'--{opt} PORT must be in 0..65535'
    if cfg.console is None and cfg.foxglove is None:
        return None
    if cfg.console is None and cfg.console_bind != '127.0.0.1':
        return '--console-bind goes with --console'
    if getattr(cfg, 'vehicle', 'sim') != 'sim':
        return (
            '--console / --foxglove run with the simulated suite; beside a bridge start '
            '.venv/lib/rov_bringup/console_node or foxglove_node'
        )
    cfg.console_token = cfg.console_token or os.environ.get(TOKEN_ENV) or None
    try:
        check_bind(cfg.console_bind, cfg.console_token)
    except ConsoleConfigError as err:
        return str(err)
    return None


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


def start(cfg, suite) -> list:
    """The nodes asked for by ``cfg`` (a LaunchConfig), added to ``suite`` (closed with it)."""
    nodes = []
    if cfg.foxglove is not None:
        nodes.append(('foxglove', make_foxglove(cfg.foxglove, '127.0.0.1')))
    if cfg.console is not None:
        nodes.append(('console', make_console(cfg.console, cfg.console_bind, cfg.console_token)))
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
