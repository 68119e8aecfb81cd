"""FlightLog: what a mission run keeps per frame, fed by operator_core.OperatorCore in receive
order on both engines (pure: numpy only)."""

import math

import numpy as np

NAN = float('nan')
#: dp/state keys kept per ground truth (the newest dp/state at that truth)
STATE_KEYS = (
    'setpoint_n',
    'setpoint_e',
    'setpoint_d',
    'setpoint_yaw_deg',
    'reference_n',
    'reference_e',
    'reference_d',
    'reference_yaw_deg',
    'in_position',
    'leg',
    'along_track_m',
    'cross_track_m',
    'estimate_n',
    'estimate_e',
    'estimate_yaw_deg',
)


class FlightLog:
    """Rows per ground truth: t, eta [4], nu [4] (body), then STATE_KEYS of the newest dp/state
    (NaN when absent) and its mode; per dp/wrench: stamp time and [X, Y, Z, N]."""

    def __init__(self):
        self.truth = []
        self.modes = []
        self.wrench = []

    def on_truth(self, t, eta, nu, st):
        row = [float(t)] + [float(x) for x in eta] + [float(x) for x in nu]
        for k in STATE_KEYS:
            v = st.get(k)
            row.append(float(v) if isinstance(v, (int, float)) else NAN)
        self.truth.append(row)
        self.modes.append(str(st.get('mode', '')))

    def on_command(self, t, u):
        pass

    def on_wrench(self, t, tau):
        self.wrench.append([float(t)] + [float(x) for x in tau])

    def arrays(self) -> dict:
        """{'t', 'eta' (n x 4), 'nu' (n x 4), 'mode' (n,), key: (n,) for STATE_KEYS, 'sp'
        (n x 4, yaw rad), 'ref' (n x 4, yaw rad), 'wt', 'tau'}."""
        a = np.array(self.truth, dtype=float).reshape(-1, 9 + len(STATE_KEYS))
        out = {'t': a[:, 0], 'eta': a[:, 1:5], 'nu': a[:, 5:9], 'mode': np.array(self.modes)}
        for i, k in enumerate(STATE_KEYS):
            out[k] = a[:, 9 + i]
        sp = a[:, 9:13].copy()
        sp[:, 3] = np.radians(sp[:, 3])
        ref = a[:, 13:17].copy()
        ref[:, 3] = np.radians(ref[:, 3])
        out['sp'], out['ref'] = sp, ref
        est = a[:, 9 + len(STATE_KEYS) - 3 : 9 + len(STATE_KEYS)].copy()
        est[:, 2] = np.radians(est[:, 2])
        out['est'] = est  # the controller's N, E, yaw (dp/state at its rate)
        w = np.array(self.wrench, dtype=float).reshape(-1, 5)
        out['wt'], out['tau'] = w[:, 0], w[:, 1:5]
        return out

    def digest(self) -> list:
        """Every row and wrench (for the twin = graph comparison)."""
        return [self.truth, self.modes, self.wrench]


def heading_deg_error(psi, psi0):
    """Wrapped heading error (deg)."""
    d = np.asarray(psi, dtype=float) - psi0
    return np.degrees((d + math.pi) % (2.0 * math.pi) - math.pi)
