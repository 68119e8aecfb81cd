"""rov_bridge: pure protocol modules (stdlib + numpy, no ROS) for a physical Argus-style ROV.

Modules: nmea (XOR-checksummed NMEA 0183 incl. Kongsberg $PSIMSSB), waterlinked (DVL A50 JSON and
serial wrz/wrp), imc (LSTS IMC framing, SetThrusterActuation), pwm (Basic ESC microseconds),
bar30 (MS5837-30BA compensation and depth).
"""


class ParseError(ValueError):
    """A device message could not be parsed; the message says why."""
