"""rov_bridge: the hardware bridge of a physical Argus-style ROV (docs/bridge.md).

``bridge_node`` is the ROS node (it takes the sim node's place), over the pure ``core``
(``BridgeCore``: what the node decides about data) and ``bridge_params`` (its parameters). Every
module but the node is ROS-free (stdlib, numpy and the protocol libraries): the protocols nmea
(XOR-checksummed NMEA 0183 incl. Kongsberg $PSIMSSB), waterlinked (DVL A50 JSON and serial
wrz/wrp), imc (LSTS IMC framing, SetThrusterActuation), pwm (Basic ESC microseconds) and bar30
(MS5837-30BA compensation and depth); frames (mountings), inputs (decoders), output (thruster
encoders), safety (arming, watchdog), transport (links), endpoints (device ends), logfile and
replay (record / replay).
"""

import math
import re
from typing import Optional


class ParseError(ValueError):
    """A device message could not be parsed; the message says why."""


#: a plain decimal number in ASCII (what the devices send): no blanks, no '_' digit separators,
#: no non-ASCII digits - all of which Python's float() would take
_DECIMAL = re.compile(r'[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?')


def parse_float(text: str, name: str, blank_ok: bool = False) -> Optional[float]:
    """A numeric text field: finite float, None for an empty field when ``blank_ok``; anything
    else (also a non-str) raises ParseError naming the field."""
    if not isinstance(text, str):
        raise ParseError('field %s is not text: %r' % (name, text))
    if text == '':
        if blank_ok:
            return None
        raise ParseError('field %s is empty' % name)
    try:
        v = float(text)
    except ValueError:
        raise ParseError('field %s is not numeric: %r' % (name, text[:40])) from None
    if not math.isfinite(v):
        raise ParseError('field %s is not finite: %r' % (name, text[:40]))
    if not _DECIMAL.fullmatch(text):
        raise ParseError('field %s is not a plain decimal number: %r' % (name, text[:40]))
    return v
