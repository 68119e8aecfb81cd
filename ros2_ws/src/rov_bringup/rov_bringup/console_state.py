"""The operator console's state: ROS messages in, JSON-ready dicts out. Pure (numpy and the
message types; no rclpy), so it is unit-tested without a graph and shared by the console node
(``console_node.py``) and the Foxglove live view (``foxglove_node.py``).

:class:`ConsoleState` keeps the newest estimate (with its N-E covariance), ground truth (sim
only), the controller's ``dp/state``, the last USBL fixes, the thruster commands, the gates and
the EKF's ``/diagnostics``; :meth:`ConsoleState.snapshot` is the ``state`` message of the
console's WebSocket protocol (``docs/console.md``), alarms included (:func:`alarms`), and the
numeric readout (:func:`readout`: estimate, setpoint and error of N, E, D and heading, formatted
with their units). The console's memory (history, event log) is ``console_history.py``.

The net cage (:class:`Cage`, ``rov_msgs_py.site.Cage``): the site configuration's cylinder
(centre, radius, depth, margin), the one the controller's geofence reads (the nodes' parameter
``site_file``, '' = the packaged config/site.yaml); :func:`cage_json` is the page's copy. The
active plan (goto goal, path, survey) is ``console_plan.PlanWatch``; in-position and the path
progress come from ``dp/state``.
"""

import math
import time
from collections import deque
from typing import Dict, List, Optional

import numpy as np

from rov_bringup.console_plan import PlanWatch, progress_of
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.site import Cage

__all__ = ['Cage', 'ConsoleState', 'alarms', 'cage_json', 'cov_ellipse', 'readout']

PROTOCOL_VERSION = 1
#: sensors of the EKF's diagnostics (rov_ekf.ekf.SENSORS), and the age (node s) beyond which
#: the console calls one stale: the USBL as the EKF's stale_timeout_s, the others 1 s (10+ Hz)
SENSOR_STALE_S = {'usbl': 5.0, 'depth': 1.0, 'compass': 1.0, 'dvl': 1.0}
#: |u| at or above this is a saturated thruster
SATURATION_U = 0.98
#: no thrusters/command for this long (sim s, on the estimate's clock): watchdog alarm
COMMAND_SILENCE_S = 1.0
#: the site file's cage unless told otherwise (a Cage() of the same values)
DEFAULT_CAGE = Cage()
#: USBL fixes kept (and sent) for the plan view
USBL_KEEP = 30


def cage_json(cage: Cage, site_file: str = '') -> dict:
    """The cage for the page: centre, radius, depth, margin and the allowed region's radius
    (radius - margin) and depth (depth - margin), and the site file it came from."""
    return {
        'center_n': cage.centre_n,
        'center_e': cage.centre_e,
        'radius_m': cage.radius_m,
        'depth_m': cage.depth_m,
        'margin_m': cage.margin_m,
        'inner_radius_m': cage.inner_radius_m,
        'max_depth_m': cage.max_depth_m,
        'site_file': site_file,
    }


def cov_ellipse(P_ne, n_sigma: float = 2.0) -> Dict[str, float]:
    """The n-sigma ellipse of a 2x2 N-E covariance: semi-axes a >= b (m) and the direction of
    the major axis, ``angle_deg`` clockwise from North (towards East, as a heading)."""
    P = np.asarray(P_ne, dtype=float).reshape(2, 2)
    P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(P)):
        return {'a': math.nan, 'b': math.nan, 'angle_deg': 0.0}
    w, v = np.linalg.eigh(P)
    w = np.clip(w, 0.0, None)
    major = v[:, 1]
    return {
        'a': float(n_sigma * math.sqrt(w[1])),
        'b': float(n_sigma * math.sqrt(w[0])),
        'angle_deg': float(math.degrees(math.atan2(major[1], major[0]))),
    }


def _pose(eta) -> Dict[str, float]:
    return {
        'n': float(eta[0]),
        'e': float(eta[1]),
        'd': float(eta[2]),
        'yaw_deg': float(math.degrees(eta[3])),
    }


def _num(v) -> Optional[float]:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def setpoint_of(dp_state: dict, key: str = 'setpoint') -> Optional[Dict[str, float]]:
    """``{'n', 'e', 'd', 'yaw_deg'}`` of the controller's ``setpoint_*`` (or ``reference_*``)
    keys of ``dp/state``, None unless all four are finite numbers."""
    vals = [_num(dp_state.get(f'{key}_{k}')) for k in ('n', 'e', 'd', 'yaw_deg')]
    if any(v is None for v in vals):
        return None
    return dict(zip(('n', 'e', 'd', 'yaw_deg'), vals))


#: the readout's rows: (key, label, unit); positions in m (NED), heading in deg
READOUT_ROWS = (('n', 'N', 'm'), ('e', 'E', 'm'), ('d', 'D', 'm'), ('yaw_deg', 'heading', 'deg'))
NO_VALUE = '\u2014'  # an em dash: no value (yet)


def heading_deg(yaw_deg: float) -> float:
    """A heading in [0, 360) deg (rounded to 0.1 deg first, so 359.96 shows as 0.0)."""
    return round(float(yaw_deg) % 360.0, 1) % 360.0


def angle_diff_deg(a: float, b: float) -> float:
    """a - b wrapped into [-180, 180) deg."""
    return (float(a) - float(b) + 180.0) % 360.0 - 180.0


def fmt_value(x: Optional[float], unit: str, signed: bool = False) -> str:
    """A number of the readout: m with 2 decimals (1 cm), deg with 1; NO_VALUE when unknown."""
    if x is None or not math.isfinite(x):
        return NO_VALUE
    nd = 1 if unit == 'deg' else 2
    v = round(float(x), nd) + 0.0  # no '-0.00'
    return f'{v:+.{nd}f}' if signed else f'{v:.{nd}f}'


def readout(est: Optional[dict], sp: Optional[dict]) -> dict:
    """The numeric readout: per row of READOUT_ROWS the estimate, the setpoint and the error
    (estimate - setpoint, the controller's sign; heading wrapped to +-180 deg) as text with the
    unit, plus the N-E distance to the setpoint. ``est`` / ``sp``: ``{'n', 'e', 'd', 'yaw_deg'}``
    or None. Computed from one estimate and one setpoint, so a row always adds up."""
    rows = []
    for key, label, unit in READOUT_ROWS:
        e = _num(est.get(key)) if est else None
        s = _num(sp.get(key)) if sp else None
        err = None
        if e is not None and s is not None:
            err = angle_diff_deg(e, s) if unit == 'deg' else e - s
        if unit == 'deg':
            e = heading_deg(e) if e is not None else None
            s = heading_deg(s) if s is not None else None
        rows.append(
            {
                'id': key,
                'label': label,
                'unit': unit,
                'est': fmt_value(e, unit),
                'sp': fmt_value(s, unit),
                'err': fmt_value(err, unit, signed=True),
            }
        )
    ne = None
    if rows[0]['err'] != NO_VALUE:
        ne = math.hypot(est['n'] - sp['n'], est['e'] - sp['e'])
    rows.append(
        {
            'id': 'ne',
            'label': 'N-E distance',
            'unit': 'm',
            'est': '',
            'sp': '',
            'err': fmt_value(ne, 'm'),
        }
    )
    return {'rows': rows}


def sensor_health(kv: Dict[str, str]) -> Dict[str, dict]:
    """The EKF's per-sensor keys (``<s>_age_s``, ``_rate_hz``, ``_accepted``, ``_gated``,
    ``_rejected``, ``_last_reason``) -> {sensor: {...}, stale}."""
    out = {}
    stuck = set((kv.get('stuck_sensors') or '').split())
    for s, lim in SENSOR_STALE_S.items():
        if f'{s}_age_s' not in kv:
            continue
        age = _num(kv.get(f'{s}_age_s'))
        out[s] = {
            'age_s': age,
            'rate_hz': _num(kv.get(f'{s}_rate_hz')),
            'accepted': int(_num(kv.get(f'{s}_accepted')) or 0),
            'gated': int(_num(kv.get(f'{s}_gated')) or 0),
            'rejected': int(_num(kv.get(f'{s}_rejected')) or 0),
            'last_reason': kv.get(f'{s}_last_reason', ''),
            'stale': age is None or age > lim,
            'stuck': s in stuck,
        }
    return out


class ConsoleState:
    """What the console shows, fed message by message (``on_*``); :meth:`snapshot` -> dict."""

    def __init__(
        self, cage: Cage = DEFAULT_CAGE, ekf_name: str = f'{c.DEFAULT_NAMESPACE}/{c.NODE_EKF}'
    ):
        self.cage = cage
        self.ekf_name = ekf_name
        self.plans = PlanWatch(ekf_name.rsplit('/', 1)[0] + '/' + c.NODE_CONTROLLER)
        self.est = None  # (t, eta, P_ne)
        self.truth = None  # (t, eta)
        self.dp_state: Dict[str, object] = {}
        self.dp_enabled: Optional[bool] = None
        self.thrusters_enabled: Optional[bool] = None
        self.thrust: Optional[List[float]] = None
        self.thrust_t: Optional[float] = None
        self.usbl = deque(maxlen=USBL_KEEP)  # (t, n, e, d)
        self.ekf: Optional[dict] = None  # level, message, kv
        self._gated_seen: Dict[str, int] = {}
        self.gated_new: Dict[str, int] = {}  # gated since the diagnostics before
        self.seq = 0
        self.bad_messages = 0

    # ------------------------------------------------------------------ inputs
    def on_odometry(self, m) -> bool:
        try:
            t, eta, _nu, P8 = cv.odometry_from_msg(m)
        except cv.MessageError:
            self.bad_messages += 1
            return False
        self.est = (t, eta, P8[:2, :2].copy())
        return True

    def on_truth(self, m) -> bool:
        try:
            t, eta, _nu, _P = cv.odometry_from_msg(m)
        except cv.MessageError:
            self.bad_messages += 1
            return False
        self.truth = (t, eta)
        return True

    def on_dp_state(self, m):
        self.dp_state = cv.dp_state_from_msg(m)
        self.dp_state['level'] = m.level[0] if isinstance(m.level, bytes) else int(m.level)

    def on_usbl(self, m):
        try:
            t, pos, _R = cv.usbl_from_msg(m)
        except cv.MessageError:
            self.bad_messages += 1
            return
        self.usbl.append((t, float(pos[0]), float(pos[1]), float(pos[2])))

    def on_thrusters(self, m):
        try:
            t, u = cv.thruster_command_from_msg(m)
        except cv.MessageError:
            self.bad_messages += 1
            return
        self.thrust = [float(x) for x in u]
        self.thrust_t = t

    def on_dp_enabled(self, m):
        self.dp_enabled = bool(m.data)

    def on_thrusters_enabled(self, m):
        self.thrusters_enabled = bool(m.data)

    def on_diagnostics(self, arr):
        for st in arr.status:
            if st.name != self.ekf_name:
                continue
            kv = {v.key: v.value for v in st.values}
            level = st.level[0] if isinstance(st.level, bytes) else int(st.level)
            self.ekf = {'level': level, 'message': st.message, 'kv': kv}
            health = sensor_health(kv)
            self.gated_new = {}
            for s, h in health.items():
                before = self._gated_seen.get(s)
                if before is not None and h['gated'] > before:
                    self.gated_new[s] = h['gated'] - before
                self._gated_seen[s] = h['gated']

    # ------------------------------------------------------------------ output
    def snapshot(self, t_wall: Optional[float] = None) -> dict:
        """The ``state`` message: ``t_wall`` is the wall time (time.time()) at which the newest
        estimate reached the console (the page's latency reference)."""
        self.seq += 1
        st = self.dp_state
        out = {
            'type': 'state',
            'seq': self.seq,
            't_wall': float(time.time() if t_wall is None else t_wall),
            'sim_t': self.est[0] if self.est else None,
            'mode': st.get('mode', 'unknown'),
            'controller': st.get('controller'),
            'dp_enabled': self.dp_enabled,
            'thrusters_enabled': self.thrusters_enabled,
            'est': None,
            'truth': _pose(self.truth[1]) if self.truth else None,
            'setpoint': None,
            'reference': None,
            'error': None,
            'thrusters': self.thrust,
            'usbl': [{'t': t, 'n': n, 'e': e, 'd': d} for t, n, e, d in self.usbl],
            'ekf': None,
            'alarms': alarms(self),
        }
        if self.est:
            _t, eta, P = self.est
            est = _pose(eta)
            est['ellipse'] = cov_ellipse(P)
            est['sigma_n'] = float(math.sqrt(max(P[0, 0], 0.0)))
            est['sigma_e'] = float(math.sqrt(max(P[1, 1], 0.0)))
            out['est'] = est
        for key in ('setpoint', 'reference'):
            out[key] = setpoint_of(st, key)
        out['readout'] = readout(out['est'], out['setpoint'])
        out['in_position'] = st.get('in_position') == 1.0
        out['progress'] = progress_of(st)
        sp = out['setpoint']
        out['plan'] = self.plans.plan(out['mode'], [sp['n'], sp['e'], sp['d']] if sp else None)
        out['holds'] = None
        if 'depth_hold' in st:
            out['holds'] = {'depth': st.get('depth_hold') == 1.0}
            out['holds']['heading'] = st.get('heading_hold') == 1.0
        err = {k: _num(st.get(f'error_{k}')) for k in ('n', 'e', 'd', 'yaw_deg', 'ne')}
        if any(v is not None for v in err.values()):
            out['error'] = err
        if self.ekf:
            kv = self.ekf['kv']
            out['ekf'] = {
                'level': self.ekf['level'],
                'message': self.ekf['message'],
                'initialized': kv.get('initialized') == 'True',
                'sigma_h_m': _num(kv.get('sigma_h_m')),
                'sigma_d_m': _num(kv.get('sigma_d_m')),
                'sigma_psi_deg': _num(kv.get('sigma_psi_deg')),
                'position_alarm': kv.get('position_alarm') == 'True',
                'sensors': sensor_health(kv),
            }
        return out


def alarms(s: ConsoleState) -> List[dict]:
    """Active alarms: [{'id', 'level' ('warn' | 'error'), 'text'}], from the EKF's diagnostics
    (stale / stuck sensors, gated fixes, position alarm, unhealthy filter), dp/state (odometry
    watchdog 'stale', anti-windup, the controller's reason) and the thruster commands
    (saturation, silence while DP is on)."""
    out = []
    if s.ekf:
        kv = s.ekf['kv']
        for name, h in sensor_health(kv).items():
            if h['stuck']:
                out.append(dict(id=f'stuck_{name}', level='warn', text=f'{name} stuck (rejected)'))
            elif h['stale']:
                age = 'never' if h['age_s'] is None else f'{h["age_s"]:.1f} s'
                out.append(dict(id=f'stale_{name}', level='warn', text=f'{name} stale ({age})'))
        for name, n in s.gated_new.items():
            out.append(
                dict(id=f'gated_{name}', level='warn', text=f'{name}: {n} fix(es) gated out')
            )
        if kv.get('position_alarm') == 'True':
            why = kv.get('position_alarm_reason', '')
            out.append(dict(id='position_alarm', level='error', text=f'position alarm: {why}'))
        if s.ekf['level'] >= 2 and kv.get('position_alarm') != 'True':
            out.append(dict(id='ekf_error', level='error', text=f'EKF: {s.ekf["message"]}'))
    st = s.dp_state
    if st.get('mode') == 'stale':
        out.append(
            dict(id='watchdog_odometry', level='error', text='watchdog: odometry stale, no thrust')
        )
    aw = _num(st.get('anti_windup_dofs'))
    if aw:
        dofs = [c.DOF_LABELS[i] for i in range(4) if int(aw) & (1 << i)]
        out.append(dict(id='anti_windup', level='warn', text=f'wrench limited in {",".join(dofs)}'))
    if s.thrust is not None:
        sat = [i + 1 for i, u in enumerate(s.thrust) if abs(u) >= SATURATION_U]
        if sat:
            out.append(
                dict(
                    id='saturation',
                    level='warn',
                    text='thruster saturation: ' + ', '.join(f'T{i}' for i in sat),
                )
            )
    if s.dp_enabled and s.est is not None:
        if s.thrust_t is None or s.est[0] - s.thrust_t > COMMAND_SILENCE_S:
            out.append(
                dict(
                    id='watchdog_thrusters',
                    level='error',
                    text='watchdog: no thruster commands while DP is on',
                )
            )
    if s.thrusters_enabled is False:
        out.append(dict(id='thrusters_disabled', level='warn', text='thrusters disabled (gate)'))
    return out
