"""The console's bind rules, without its server: the launcher checks them at start-up
(rov_bringup/live.py) without importing aiohttp (console_server.py)."""

from typing import Optional

LOOPBACK = ('127.0.0.1', 'localhost', '::1')
TOKEN_ENV = 'ROV_CONSOLE_TOKEN'


class ConsoleConfigError(ValueError):
    """A refused configuration (e.g. a non-loopback bind without a token)."""


def check_bind(host: str, token: Optional[str]) -> None:
    """Loopback needs nothing; any other bind address needs a token of >= 16 characters."""
    if host in LOOPBACK:
        return
    if not token:
        raise ConsoleConfigError(
            f'the console binds {host}, not the loopback: it needs a token '
            f'(--console-token TOKEN or the environment variable {TOKEN_ENV}); refusing to start'
        )
    if len(token) < 16:
        raise ConsoleConfigError('the console token must have at least 16 characters')
