"""rov_bridge: pure protocol modules (stdlib + numpy, no ROS) for a physical Argus-style ROV.

Modules: nmea (XOR-checksummed NMEA 0183 incl. Kongsberg $PSIMSSB), waterlinked (DVL A50 JSON and
serial wrz/wrp), imc (LSTS IMC framing, SetThrusterActuation), pwm (Basic ESC microseconds),
bar30 (MS5837-30BA compensation and depth).
"""
import math
from typing import Optional


class ParseError(ValueError):
    """A device message could not be parsed; the message says why."""


def parse_float(text: str, name: str, blank_ok: bool = False) -> Optional[float]:
    """A numeric text field: finite float, None for an empty field when ``blank_ok``; anything
    else raises ParseError naming the field."""
    if text == '':
        if blank_ok:
            return None
        raise ParseError('field %s is empty' % name)
    try:
        v = float(text)
    except ValueError:
        raise ParseError('field %s is not numeric: %r' % (name, text)) from None
    if not math.isfinite(v):
        raise ParseError('field %s is not finite: %r' % (name, text))
    return v
