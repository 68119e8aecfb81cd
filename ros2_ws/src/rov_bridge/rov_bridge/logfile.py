"""The bridge's raw-data log (recorded by the bridge with ``record_file``, played back by
``rov_bridge.replay``): a text file, one received line per line::

    # rov_bridge log v1
    <t_s> <channel> <payload>

* ``t_s``: seconds (decimal) from the start of the recording, non-decreasing.
* ``channel``: the input it arrived on: ``dvl``, ``usbl``, ``compass`` or ``depth`` (for a link
  shared by several inputs, the first of them in that order).
* ``payload``: the raw line as received without its line ending, or ``hex:<hex digits>`` when
  it is not printable ASCII (binary frames, line noise).

Lines starting with ``#`` and blank lines are comments. Pure module.
"""

import math
from dataclasses import dataclass
from typing import Iterable, Iterator, List, TextIO, Union

from rov_bridge import ParseError

__all__ = ['HEADER', 'CHANNELS', 'Record', 'format_record', 'parse_record', 'read_log', 'LogWriter']

HEADER = '# rov_bridge log v1'
CHANNELS = ('dvl', 'usbl', 'compass', 'depth')


@dataclass(frozen=True)
class Record:
    t: float
    channel: str
    payload: bytes  # without the line ending


def _printable(b: bytes) -> bool:
    return all(0x20 <= c <= 0x7E for c in b)


def format_record(t: float, channel: str, payload: Union[bytes, str]) -> str:
    if isinstance(payload, str):
        payload = payload.encode('utf-8', errors='replace')
    payload = bytes(payload)
    if _printable(payload.rstrip(b'\r\n')):
        payload = payload.rstrip(b'\r\n')  # a text line with its line ending
    if not channel or any(ch.isspace() for ch in channel):
        raise ValueError('channel name must be one word, got %r' % channel)
    text = (
        payload.decode('ascii')
        if _printable(payload) and not payload.startswith(b'hex:')
        else 'hex:' + payload.hex()
    )
    return '%.6f %s %s\n' % (float(t), channel, text)


def parse_record(line: str, lineno: int = 0) -> Record:
    if not isinstance(line, str):
        raise ParseError('log line %d: not text (%s)' % (lineno, type(line).__name__))
    parts = line.rstrip('\r\n').split(' ', 2)
    if len(parts) < 2:
        raise ParseError('log line %d: need "<t_s> <channel> <payload>"' % lineno)
    try:
        t = float(parts[0])
    except ValueError:
        raise ParseError('log line %d: time %r is not a number' % (lineno, parts[0])) from None
    if not math.isfinite(t) or t < 0:
        raise ParseError('log line %d: time %r must be finite and >= 0' % (lineno, parts[0]))
    text = parts[2] if len(parts) == 3 else ''
    if text.startswith('hex:'):
        try:
            payload = bytes.fromhex(text[4:])
        except ValueError:
            raise ParseError('log line %d: bad hex payload' % lineno) from None
    else:
        payload = text.encode('ascii', errors='replace')
    return Record(t, parts[1], payload)


def read_log(lines: Iterable[str]) -> Iterator[Record]:
    """Records of a log (an open file or a list of lines); raises ParseError with the line
    number for a malformed line or time going backwards."""
    last = -math.inf
    for i, line in enumerate(lines, 1):
        if not line.strip() or line.startswith('#'):
            continue
        r = parse_record(line, i)
        if r.t < last:
            raise ParseError('log line %d: time goes backwards (%.6f after %.6f)' % (i, r.t, last))
        last = r.t
        yield r


class LogWriter:
    """Appends records to a text stream (the node owns the file and flushes it)."""

    def __init__(self, stream: TextIO, t0: float):
        self.stream = stream
        self.t0 = float(t0)
        self.count = 0
        self._last = 0.0
        stream.write(HEADER + '\n# t_s channel payload\n')

    def write(self, t: float, channel: str, payload: bytes) -> None:
        """``t``: arrival time (same clock as ``t0``); kept non-decreasing (lines of different
        links are drained link by link, so their arrival times interleave)."""
        self._last = max(self._last, t - self.t0)
        self.stream.write(format_record(self._last, channel, payload))
        self.count += 1

    def lines(self) -> List[str]:  # pragma: no cover - convenience for StringIO streams
        return self.stream.getvalue().splitlines()
