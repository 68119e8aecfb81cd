"""The filter's vocabulary (pure): sensor ids and their tie-break rank, the state layout, the
rows each sensor measures.

State ``x = [N, E, D, psi, u, v, w, r]`` (+ 2 optional extra states): NED position (m), heading
(rad, kept wrapped to (-pi, pi]) and body-frame velocities (m/s, rad/s).
"""

import numpy as np

from rov_msgs_py.contract import SENSOR_FUSION_ORDER

# sensor ids (also the tie-break rank for equal stamps: position first, then velocity, ...;
# the contract's SENSOR_FUSION_ORDER, in which the simulator publishes a frame's measurements)
USBL = 'usbl'
DVL = 'dvl'
DEPTH = 'depth'
COMPASS = 'compass'  # measures the heading psi
SENSORS = tuple(SENSOR_FUSION_ORDER)
assert set(SENSORS) == {USBL, DVL, DEPTH, COMPASS}
RANK = {s: i for i, s in enumerate(SENSORS)}
DIM = {USBL: 3, DVL: 3, DEPTH: 1, COMPASS: 1}

N_STATES = 8
IX_N, IX_E, IX_D, IX_PSI, IX_U, IX_V, IX_W, IX_R = range(N_STATES)
IX_X1, IX_X2 = 8, 9  # the optional extra states
STATE_LABELS = ('N', 'E', 'D', 'psi', 'u', 'v', 'w', 'r')
#: the state each sensor component measures
ROWS = {USBL: (IX_N, IX_E, IX_D), DVL: (IX_U, IX_V, IX_W), DEPTH: (IX_D,), COMPASS: (IX_PSI,)}

EXTRA_NONE = 'none'
EXTRA_BIAS = 'ned_velocity_bias'
EXTRA_CURRENT = 'current_force'
EXTRA_DVL_BIAS = 'dvl_bias'
EXTRA_STATES = (EXTRA_NONE, EXTRA_BIAS, EXTRA_CURRENT, EXTRA_DVL_BIAS)
EXTRA_LABELS = {
    EXTRA_NONE: (),
    EXTRA_BIAS: ('b_N', 'b_E'),
    EXTRA_CURRENT: ('X_N', 'X_E'),
    EXTRA_DVL_BIAS: ('b_u', 'b_v'),
}

#: two stamps closer than this are the same stamp (duplicate detection), seconds
STAMP_TOL = 1e-7


def n_states(extra_states: str) -> int:
    return N_STATES + (0 if extra_states == EXTRA_NONE else 2)


def measurement_matrices(extra_states: str):
    """{sensor: H} over all of a sensor's components (linear measurements)."""
    n = n_states(extra_states)
    Hs = {s: np.eye(n)[list(ROWS[s])] for s in SENSORS}
    if extra_states == EXTRA_DVL_BIAS:  # the DVL measures nu + [b_u, b_v, 0]
        Hs[DVL][0, IX_X1] = Hs[DVL][1, IX_X2] = 1.0
    return Hs
