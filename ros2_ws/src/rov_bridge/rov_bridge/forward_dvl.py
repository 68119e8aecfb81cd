"""A forward-mounted Water Linked A50 (issue 28; pure): its JSON velocity reports ->
the four beam ranges of sensors/dvl_forward/range_<i> and the velocity relative to the net in
its own frame (sensors/dvl_forward/twist, frame ``dvl_forward``: the A50's axes, z = the
boresight, as rov_msgs_py.dvl_forward defines them).

Beam i is the report's ``transducers`` entry with ``id`` i (the parser, rov_bridge.waterlinked,
keeps their finite fields). Per beam (REP 117 for sensor_msgs/Range):

=====================================================  ============================
transducer entry                                       range
=====================================================  ============================
``beam_valid`` true, 0 < distance <= ``max_range_m``   the distance (m)
``beam_valid`` true, distance > ``max_range_m``        +inf (beyond the range)
``beam_valid`` false, distance <= 0 (the A50's -1)     +inf (no echo: nothing in range)
``beam_valid`` false with a distance, or missing,      nan (invalid)
a missing or non-finite distance, an unknown id
=====================================================  ============================

The velocity is passed on when ``velocity_valid`` is true and ``status`` is 0 (else None),
with the report's covariance. The beams' geometry for the estimator is the vehicle file's
``dvl_forward`` section: its ``beam_azimuths_deg`` must follow the unit's transducer order.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from rov_bridge import waterlinked
from rov_bridge.inputs import Rejected, address_of

N_BEAMS = 4


@dataclass
class ForwardDvlMeasurement:
    ranges: np.ndarray  # (4,) m, +inf, nan
    velocity: Optional[np.ndarray]  # (3,) the A50's frame, None when not valid
    cov: Optional[np.ndarray]  # 3x3
    device_time: Optional[float]  # Unix s


def beam_ranges(transducers, max_range_m: float) -> np.ndarray:
    """The report's transducer entries -> ranges[4] (the table of the module docstring)."""
    out = np.full(N_BEAMS, math.nan)
    for e in transducers:
        i = e.get('id')
        if not isinstance(i, int) or not 0 <= i < N_BEAMS:
            continue
        d = e.get('distance')
        valid = e.get('beam_valid')
        if d is None or not math.isfinite(d):
            continue
        if valid is True and d > 0.0:
            out[i] = d if d <= max_range_m else math.inf
        elif valid is False and d <= 0.0:
            out[i] = math.inf
    return out


class ForwardDvlDecoder:
    def __init__(self, max_range_m: float = 50.0):
        if not (math.isfinite(max_range_m) and max_range_m > 0.0):
            raise ValueError('dvl_forward max_range_m must be > 0')
        self.max_range_m = float(max_range_m)

    def claims(self, line) -> bool:
        return address_of(line) == '{'

    def decode(self, line) -> Optional[ForwardDvlMeasurement]:
        rep = waterlinked.parse_json(line)
        if isinstance(rep, waterlinked.PositionReport):
            return None  # dead reckoning: nothing for the net
        if isinstance(rep, waterlinked.WaterVelocityReport):
            raise Rejected('forward DVL water-tracking report (no net ranges)')
        if not rep.transducers:
            raise Rejected('forward DVL report without transducers (no beam ranges)')
        ranges = beam_ranges(rep.transducers, self.max_range_m)
        ok = rep.valid and rep.status == 0
        tov = rep.time_of_validity
        return ForwardDvlMeasurement(
            ranges,
            rep.velocity if ok else None,
            rep.covariance if ok else None,
            None if tov is None or tov <= 0 else tov * 1e-6,
        )
