"""Scenarios (what the operator does and when) and station-keeping metrics. Pure: numpy only.

A scenario is a list of timed operator actions on sim time plus parameter overrides per node. The
operator node (`operator_node.py`) executes it through the standard interfaces (dp/enable service,
dp/setpoint topic, the sim's parameters), exactly as a user with `ros2 service call` would.

Metrics are computed on ground truth against the setpoint the controller reports as active, from
``metrics_from_s`` (DP engage + 20 s) to the end of the run.
"""

import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from rov_msgs_py.kinematics import ssa


# --------------------------------------------------------------------------------------------
# gain sets of the paper (Appendix B), as controller parameter overrides
# --------------------------------------------------------------------------------------------
def _gamma(overrides: Dict[int, float], base: float = 50.0) -> List[float]:
    g = [base] * 15
    for i1, v in overrides.items():  # 1-based as printed in the paper
        g[i1 - 1] = v
    return g


GAINS = {
    'field': dict(
        K1=[0.5, 0.5, 0.5, 10.0],
        K2=[30.0, 30.0, 30.0, 0.5],
        gamma=_gamma({4: 0.5, 8: 0.5, 12: 0.5}),
    ),
    'paper-4.1': dict(K1=[5.0, 5.0, 5.0, 1.0], K2=[30.0] * 4, gamma=_gamma({})),
    'paper-4.2': dict(K1=[0.5] * 4, K2=[30.0] * 4, gamma=_gamma({1: 1000.0, 5: 1000.0, 9: 300.0})),
}

#: the paper's law exactly (its 15 parameters, Psi_hat(0) from psi_hat_initial, reference at
#: rest on engage): pinned in the scenarios that reproduce the paper's results
PAPER_LAW = dict(disturbance_model='paper', gz_prior_from_vehicle=False, engage_brake_s=0.0)

#: Psi (eq. 28 order, rov_msgs_py.contract.PSI_LABELS) of the Appendix A model in the 50/50 N
#: current of the scenarios; the default vehicle file holds the same model (Vehicle.psi_true())
# fmt: off
APPENDIX_A_PSI = (144.0, 162.0, 450.0, 18.2,  # M = M_RB + M_A
                  250.0, 200.0, 175.0, 15.0,  # D_l
                  350.0, 350.0, 400.0, 75.0,  # D_n
                  98.1, 50.0, 50.0)           # g_z, tau_cN, tau_cE
# fmt: on
#: the Appendix A model with g_z and the current unknown (zero): the nominal-model prior
#: psi_hat_initial (scripts/reproduce.py's "-nominal" runs, Sec. 4.3.1 disturbance-adaptive)
NOMINAL_PSI = list(APPENDIX_A_PSI[:12]) + [0.0] * 3


#: the operator's actions of the flying modes (issue 26), each through a standard interface on
#: the graph (operator_node.py) and the same supervisor call headless (headless.py):
#:
#: - ``mode``: (mode, [depth_hold, heading_hold]): the controller's ``mode`` parameter (and the
#:   holds) set, one SetParameters call;
#: - ``param``: ((name, value), ...): controller parameters set (one call, set one by one as
#:   ``ros2 param set`` does);
#: - ``cmd_vel``: (u, v, w, r, duration_s): dp/cmd_vel (TwistStamped) on every ground truth for
#:   duration_s (None: until the next cmd_vel), then one zero (released);
#: - ``goto``: (N, E, D, yaw_deg): dp/goto (PoseStamped; the speed: ``param`` goto_speed);
#: - ``path``: ((N, E, D), ...): dp/path (nav_msgs/Path; path_speed, path_heading: ``param``);
#: - ``hold``: dp/hold (std_srvs/Trigger).
#:
#: A refused flying action is recorded (OperatorCore.outcomes) and not tried again: refusals are
#: what a geofence case measures.
FLIGHT_KINDS = ('mode', 'param', 'cmd_vel', 'goto', 'path', 'hold')
EVENT_KINDS = ('enable', 'disable', 'setpoint', 'current') + FLIGHT_KINDS


@dataclass
class Event:
    t: float  # sim time (s)
    kind: str  # one of EVENT_KINDS
    value: Optional[tuple] = None


def flight_params(ev: Event) -> list:
    """[(name, value)] of the controller parameters a ``mode`` or ``param`` event sets, in the
    order they are set (the holds before the mode: the mode starts with them)."""
    if ev.kind == 'mode':
        v = tuple(ev.value)
        pairs = []
        if len(v) > 1:
            pairs = [('depth_hold', bool(v[1])), ('heading_hold', bool(v[2]))]
        return pairs + [('mode', str(v[0]))]
    return [(str(k), list(x) if isinstance(x, (list, tuple)) else x) for k, x in ev.value]


@dataclass
class Scenario:
    name: str
    description: str
    duration_s: Optional[float]  # sim-seconds a run lasts; None = until stopped
    noise: str = 'field'
    feedback: str = 'ekf'  # 'ekf' (odometry/filtered) or 'truth'
    engage_at_s: float = 5.0
    events: List[Event] = field(default_factory=list)
    params: Dict[str, Dict[str, object]] = field(default_factory=dict)  # node -> overrides
    checkpoints_s: List[float] = field(default_factory=list)  # report the N-E error here

    @property
    def metrics_from_s(self) -> float:
        return self.engage_at_s + 20.0

    def all_events(self) -> List[Event]:
        ev = [Event(self.engage_at_s, 'enable')] + list(self.events)
        return sorted(ev, key=lambda e: e.t)


def _station_keeping() -> Scenario:
    return Scenario(
        name='station-keeping',
        description='Station keeping in a 50/50 N current: DP engaged at t = 5 s at the current '
        "position estimate (bumpless), field noise, EKF in the loop, the controller's default "
        'parameters (config/controller.yaml: field-trial K1, K2 and Gamma except g_z, extended '
        'disturbance model, braking engage, g_z prior of the vehicle file).',
        duration_s=None,
    )


def _paper_4_1() -> Scenario:
    g = dict(GAINS['paper-4.1'])
    g.update(ref_omega=[0.2, 0.2, 0.2, 0.5], ref_zeta=[1.0] * 4, setpoint=[0.0, 0.0, 5.0, 0.0])
    return Scenario(
        name='paper-4.1',
        description='Sec. 4.1: hold [0, 0, 5, 0] for 50 s, move 5 m N, 5 m E, 5 m down and to '
        '90 deg, hold 100 s, return; full state feedback, no noise, 4.1 gains.',
        duration_s=300.0,
        noise='none',
        feedback='truth',
        engage_at_s=0.05,
        events=[
            Event(50.0, 'setpoint', (5.0, 5.0, 10.0, 90.0)),
            Event(150.0, 'setpoint', (0.0, 0.0, 5.0, 0.0)),
        ],
        params={'dp_controller': g},
    )


def _config_path(name: str) -> str:
    src = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config', name)
    if os.path.exists(src):
        return src
    try:  # colcon install: share/rov_dp_controller/config
        from rov_msgs_py.paths import find_config

        return find_config('rov_dp_controller', name)
    except Exception:  # noqa: BLE001 - fall back to the source path
        return src


def pe_paper_4_2(t: float) -> float:
    """Sec. 4.2 PE reference in North: two square pulses of 8 m, periods 40 s and 20 s."""
    return 8.0 * ((t % 40.0) < 20.0) + 8.0 * ((t % 20.0) < 10.0)


def pe_field(t: float) -> float:
    """Sec. 4.4.6 field PE reference in North: two square pulses of amplitude 8 m and bias -4 m,
    period 20 s / width 10 s and period 10 s / width 5 s."""
    return (-4.0 + 8.0 * ((t % 20.0) < 10.0)) + (-4.0 + 8.0 * ((t % 10.0) < 5.0))


def _pe_events(fn, t0, t1, step, base):
    ev = []
    t = t0
    while t < t1 - 1e-9:
        ev.append(Event(round(t, 6), 'setpoint', (base[0] + fn(t - t0), base[1], base[2], base[3])))
        t += step
    return ev


def _paper_4_2_pe() -> Scenario:
    g = dict(GAINS['paper-4.2'])
    # "unconstrained" as the paper: the controller's largest accepted clip (MAX_WRENCH_MAX,
    # 1e5 N / N m), 13x the peak |X| of this run (7.8 kN in the 8 m steps at omega 1, its trace)
    big = [1.0e5, 1.0e5, 1.0e5, 1.0e5]
    # composite adaptation (laws/adaptive_backstepping.py): the gradient law alone needs ~800 s
    # to get within 2-6 %; scripts/reproduce also runs it with composite_gain 0
    g.update(
        ref_omega=[1.0] * 4,
        ref_zeta=[1.0] * 4,
        setpoint=[0.0, 0.0, 5.0, 0.0],
        max_wrench=list(big),
        composite_gain=5.0,
    )
    veh = _config_path('argus_mini_unconstrained.yaml')
    return Scenario(
        name='paper-4.2-pe',
        description='Sec. 4.2: PE reference in North (square pulses 8 m, periods 40/20 s), '
        'reference omega 1, 4.2 gains plus composite adaptation (gain 5), full state '
        'feedback, no noise, control plant model with unconstrained actuators (as the '
        'paper), 900 s.',
        duration_s=900.0,
        noise='none',
        feedback='truth',
        engage_at_s=0.05,
        events=_pe_events(pe_paper_4_2, 1.0, 900.0, 10.0, (0.0, 0.0, 5.0, 0.0)),
        params={
            'dp_controller': g,
            'sim': {'vehicle_file': veh},
            'thrust_allocator': {'vehicle_file': veh, 'slew_rate': 1000.0, 'max_wrench': list(big)},
        },
    )


def _field_1() -> Scenario:
    s = _station_keeping()
    s.name = 'field-1'
    s.description = (
        'Field trial Scenario 1 (Table 2): station keeping in a 50/50 N current: DP engaged at '
        't = 5 s at the current position estimate (bumpless), field noise, EKF in the loop, '
        "field-trial gains, the paper's law; 300 s."
    )
    s.duration_s = 300.0
    s.params = {'dp_controller': dict(GAINS['field'])}
    return s


FIELD_2_SP1 = (6.5, 9.8, 13.2, 49.3)
FIELD_2_SP2 = (5.5, 9.0, 13.4, 44.7)


def _field_2() -> Scenario:
    return Scenario(
        name='field-2',
        description='Field trial Scenario 2 (Sec. 4.4.4): start near [6.5, 9.8, 13.2, 49.3 deg], '
        'setpoint there at 10 s, then [5.5, 9.0, 13.4, 44.7 deg] at 100 s; field '
        'noise, EKF, field gains, 200 s.',
        duration_s=200.0,
        events=[Event(10.0, 'setpoint', FIELD_2_SP1), Event(100.0, 'setpoint', FIELD_2_SP2)],
        params={
            'dp_controller': dict(GAINS['field']),
            'sim': {'initial_pose': [6.3, 9.6, 13.0, 47.0]},
        },
    )


def _field_3_pe() -> Scenario:
    return Scenario(
        name='field-3-pe',
        description='Field trial Sec. 4.4.6: field PE reference in North (pulses 8 m, bias -4 m, '
        '20/10 s and 10/5 s) with field noise, EKF, field gains, 300 s.',
        duration_s=300.0,
        events=_pe_events(pe_field, 20.0, 300.0, 5.0, (0.0, 0.0, 5.0, 0.0)),
        params={'dp_controller': dict(GAINS['field'], setpoint=[0.0, 0.0, 5.0, 0.0])},
    )


def _saturation() -> Scenario:
    return Scenario(
        name='saturation',
        description='Station keeping; the current rises to [150, 150, 0, 0] N at 60 s for 30 s '
        '(beyond what the thrusters deliver), then back to [50, 50]; field noise, '
        'EKF, field gains, 180 s. Checkpoint: N-E error 30 s after the drop.',
        duration_s=180.0,
        events=[
            Event(60.0, 'current', (150.0, 150.0, 0.0, 0.0)),
            Event(90.0, 'current', (50.0, 50.0, 0.0, 0.0)),
        ],
        params={'dp_controller': dict(GAINS['field'])},
        checkpoints_s=[90.0, 120.0],
    )


#: dvl-gate: the current after the step, [N, E] force (N) of a current 0.2 m/s stronger in North
#: than the default 50/50 N one (about 0.15 m/s per axis on the Appendix A damping: 250 u +
#: 350 u|u| = 50 N at u = 0.15; at u = 0.35 it is 130 N)
DVL_GATE_CURRENT = (130.0, 50.0, 0.0, 0.0)


def _dvl_gate() -> Scenario:
    return Scenario(
        name='dvl-gate',
        description='An ordinary manoeuvre for the EKF: station keeping, DP off at 60 s (the '
        'vehicle drifts with the current and rises), the current 0.2 m/s stronger in North at '
        '70 s, DP on again at 90 s (hold where it is); field noise, EKF in the loop, the '
        "controller's defaults, 150 s (scripts/dvl_gate.py counts the DVL rejections).",
        duration_s=150.0,
        events=[
            Event(60.0, 'disable'),
            Event(70.0, 'current', DVL_GATE_CURRENT),
            Event(90.0, 'enable'),
        ],
    )


def _pin_paper_law(s: Scenario) -> Scenario:
    s.params.setdefault('dp_controller', {})
    s.params['dp_controller'] = dict(PAPER_LAW, **s.params['dp_controller'])
    return s


#: station-keeping and dvl-gate run the controller's defaults (extended disturbance model, braking
#: engage); every other scenario reproduces the paper (or an earlier result) with its law pinned
SCENARIOS = {
    s.name: s if s.name in ('station-keeping', 'dvl-gate') else _pin_paper_law(s)
    for s in (
        _station_keeping(),
        _paper_4_1(),
        _paper_4_2_pe(),
        _field_1(),
        _field_2(),
        _field_3_pe(),
        _saturation(),
        _dvl_gate(),
    )
}


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise KeyError(f'unknown scenario "{name}"; known: {", ".join(sorted(SCENARIOS))}')
    return SCENARIOS[name]


def run_duration(scenario: Scenario, duration_s: Optional[float] = None) -> float:
    """Sim-seconds a run of `scenario` lasts: `duration_s` when given (0 = until stopped), else
    the scenario's own length (station-keeping: until stopped, 0)."""
    if duration_s is not None:
        return float(duration_s)
    return float(scenario.duration_s or 0.0)


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
#: the EKF's per-sensor /diagnostics counts a report keeps (rov_ekf/core.py)
EKF_REPORT_KEYS = (
    'accepted',
    'gated',
    'rejected',
    'rejected_longest',
    'rejected_longest_s',
    'pair_recoveries',
)
EKF_SENSORS = ('usbl', 'dvl', 'depth', 'compass')


def ekf_sensor_report(values: Dict[str, str]) -> Dict[str, dict]:
    """{sensor: {accepted, gated, rejected, rejected_longest (samples in a row),
    rejected_longest_s}} from the key/values of the EKF's diagnostics status."""
    out = {}
    for sensor in EKF_SENSORS:
        d = {}
        for k in EKF_REPORT_KEYS:
            v = values.get(f'{sensor}_{k}')
            if v is None:
                continue
            try:
                d[k] = float(v) if k.endswith('_s') else int(v)
            except ValueError:
                continue
        if d:
            out[sensor] = d
    return out


class _Rows:
    """Float64 rows of one width, appended one at a time: the newest ``CHUNK`` rows in memory,
    the older ones in an anonymous temporary file, so that a run of any length holds a bounded
    amount of memory; ``array()`` gives every row back bit for bit (float64 in, float64 out)."""

    CHUNK = 4096

    def __init__(self, width: int):
        self.width = int(width)
        self._rows = []  # the newest rows (a list per row: appending one costs no numpy call)
        self._file = None
        self._n_file = 0

    @property
    def _n_buf(self) -> int:
        return len(self._rows)

    def __len__(self) -> int:
        return self._n_file + len(self._rows)

    def append(self, row):
        self._rows.append(row)
        if len(self._rows) == self.CHUNK:
            if self._file is None:
                self._file = tempfile.TemporaryFile(prefix='rov_recorder_')
            self._file.seek(0, os.SEEK_END)
            self._file.write(self._chunk().tobytes())
            self._n_file += len(self._rows)
            self._rows = []

    def _chunk(self) -> np.ndarray:
        return np.array(self._rows, dtype=float).reshape(-1, self.width)

    def array(self) -> np.ndarray:
        """All rows, oldest first: an (n, width) C-contiguous float64 array (a copy)."""
        head = np.empty((0, self.width))
        if self._n_file:
            self._file.seek(0)
            head = np.frombuffer(self._file.read(), dtype=float).reshape(-1, self.width)
        return np.concatenate([head, self._chunk()])

    def column(self, i, j=None) -> np.ndarray:
        """Column i (1-D), or columns i..j-1 (2-D), as a C-contiguous array."""
        a = self.array()
        return np.ascontiguousarray(a[:, i] if j is None else a[:, i:j])

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None
            self._n_file = 0
        self._rows = []


class Recorder:
    """Collects ground truth, the active setpoint and thruster commands; computes the report.

    The samples are kept as float64 rows in :class:`_Rows` (bounded memory: older rows go to a
    temporary file), and the report computes the same numpy expressions on the same float64
    values as when they were Python lists: every metric is bit-identical."""

    def __init__(self):
        self.truth = _Rows(9)  # t, eta[4], setpoint[4] (DP on only)
        self.cmds = _Rows(3)  # t, max |u|, saturated (1.0 / 0.0)
        self.ref = _Rows(5)  # t, eta - eta_d [4]: the error against the reference model
        self.psi_min = None
        self.psi_max = None
        self.psi_n = 0

    def add_reference_error(self, t: float, eta, eta_d):
        """One sample of eta - eta_d (reference-model output, heading wrapped)."""
        e = np.asarray(eta, dtype=float) - np.asarray(eta_d, dtype=float)
        e[3] = ssa(e[3])
        self.ref.append([float(t), *e])

    def add_estimates(self, psi):
        p = np.asarray(psi, dtype=float)
        self.psi_min = p.copy() if self.psi_min is None else np.minimum(self.psi_min, p)
        self.psi_max = p.copy() if self.psi_max is None else np.maximum(self.psi_max, p)
        self.psi_n += 1

    def reference_metrics(self) -> dict:
        """l2 = sqrt(int e^2 dt) and iae = int |e| dt per DOF [N, E, D, psi(rad)] over the run
        (rectangle rule on the samples; the sample spacing is the dt)."""
        if len(self.ref) < 2:
            return dict(l2=None, iae=None, ref_samples=len(self.ref))
        t = self.ref.column(0)
        e = self.ref.column(1, 5)
        dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
        dt = np.clip(dt, 0.0, 1.0)
        return dict(
            l2=[float(x) for x in np.sqrt(np.sum(e**2 * dt[:, None], axis=0))],
            iae=[float(x) for x in np.sum(np.abs(e) * dt[:, None], axis=0)],
            ref_samples=int(len(t)),
        )

    def ne_error_at(self, t_check: float):
        if not len(self.truth):
            return None
        a = self.truth.array()
        t = a[:, 0]
        i = int(np.argmin(np.abs(t - t_check)))
        if abs(t[i] - t_check) > 1.0:
            return None
        return float(math.hypot(a[i, 1] - a[i, 5], a[i, 2] - a[i, 6]))

    def add_truth(self, t: float, eta, setpoint):
        """setpoint: [N, E, D, psi(rad)] active in DP, or None when DP is off."""
        if setpoint is None:
            return
        self.truth.append(
            [
                float(t),
                *np.asarray(eta, dtype=float).tolist(),
                *np.asarray(setpoint, float).tolist(),
            ]
        )

    def add_command(self, t: float, u6, saturation_level: float = 0.999):
        # the largest |u| of finite commands (decoded ones are): Python's max is exact as np.max
        a = max(map(abs, np.asarray(u6, dtype=float).tolist())) if len(u6) else 0.0
        self.cmds.append([float(t), a, 1.0 if a >= saturation_level else 0.0])

    def report(self, metrics_from_s: float) -> dict:
        t = self.truth.column(0)
        sel = t >= metrics_from_s
        out = dict(metrics_from_s=float(metrics_from_s), samples=int(np.sum(sel)))
        if not np.any(sel):
            out.update(
                ne_mean_m=None, ne_std_m=None, ne_max_m=None, down_rms_m=None, heading_rms_deg=None
            )
        else:
            eta = self.truth.column(1, 5)[sel]
            sp = self.truth.column(5, 9)[sel]
            ne = np.hypot(eta[:, 0] - sp[:, 0], eta[:, 1] - sp[:, 1])
            dd = eta[:, 2] - sp[:, 2]
            dpsi = np.degrees(ssa(eta[:, 3] - sp[:, 3]))
            out.update(
                ne_mean_m=float(np.mean(ne)),
                ne_std_m=float(np.std(ne)),
                ne_max_m=float(np.max(ne)),
                down_rms_m=float(np.sqrt(np.mean(dd**2))),
                heading_rms_deg=float(np.sqrt(np.mean(dpsi**2))),
            )
        ct = self.cmds.column(0)
        csel = ct >= metrics_from_s
        out['thrust_saturation_fraction'] = (
            float(np.mean(self.cmds.column(2)[csel])) if np.any(csel) else 0.0
        )
        out['thrust_absmax'] = float(np.max(self.cmds.column(1)[csel])) if np.any(csel) else 0.0
        out.update(self.reference_metrics())
        return out

    def close(self):
        """Drop the samples (and their temporary files)."""
        for rows in (self.truth, self.cmds, self.ref):
            rows.close()


class RunMetrics:
    """What the --report measures, fed message by message (pure: converted values in).

    The operator node calls it from its subscriptions during a run and ``scripts/plot.py``
    from the messages of an MCAP recording, in the order they were received, so that both get
    the same numbers from one implementation:

    * ``on_state(st)``: a ``dp/state`` dict (``convert.dp_state_from_msg``); in DP with a
      reference, the error of the truth of the same stamp against the reference model
      (``Recorder.add_reference_error``);
    * ``on_truth(t, eta)``: ground truth [N, E, D, psi]; paired with the setpoint of the newest
      ``dp/state`` while it says DP (``Recorder.add_truth``); returns that setpoint (or None);
    * ``on_command(t, u)``: thruster commands while in DP; ``on_estimates(psi)``: the adaptive
      estimates (range while in DP, and the last value);
    * ``report(metrics_from_s, checkpoints_s)``: ``Recorder.report`` plus the N-E error at the
      checkpoints and the estimates.
    """

    TRUTH_KEPT = 200  # recent truth poses by stamp, for the reference-error pairing

    def __init__(self):
        import collections

        self.recorder = Recorder()
        self.dp_state = {}
        self.psi_hat = None
        self._truth_by_t = collections.OrderedDict()  # stamp (s, rounded 1e-6) -> eta
        self._sp_of = None  # the dp/state of the cached active setpoint _sp
        self._sp = None

    def on_state(self, st: dict):
        self.dp_state = st
        if st.get('mode') == 'dp' and 'reference_n' in st and isinstance(st.get('time'), float):
            eta = self._truth_by_t.get(round(st['time'], 6))
            if eta is not None:
                ref = [
                    st['reference_n'],
                    st['reference_e'],
                    st['reference_d'],
                    math.radians(st['reference_yaw_deg']),
                ]
                self.recorder.add_reference_error(st['time'], eta, ref)

    def active_setpoint(self):
        """[N, E, D, psi(rad)] of the newest dp/state while in DP, else None (one array per
        dp/state: not to be changed by the caller)."""
        st = self.dp_state
        if st is self._sp_of:
            return self._sp
        self._sp_of, self._sp = st, None
        if st.get('mode') != 'dp':
            return None
        try:
            self._sp = np.array(
                [
                    st['setpoint_n'],
                    st['setpoint_e'],
                    st['setpoint_d'],
                    math.radians(st['setpoint_yaw_deg']),
                ],
                dtype=float,
            )
        except (KeyError, TypeError):
            pass
        return self._sp

    def on_truth(self, t: float, eta):
        self._truth_by_t[round(t, 6)] = np.array(eta, dtype=float)
        while len(self._truth_by_t) > self.TRUTH_KEPT:
            self._truth_by_t.popitem(last=False)
        sp = self.active_setpoint()
        self.recorder.add_truth(t, eta, sp)
        return sp

    def on_command(self, t: float, u):
        if self.dp_state.get('mode') == 'dp':
            self.recorder.add_command(t, u)

    def on_estimates(self, psi):
        self.psi_hat = [float(v) for v in psi]
        if self.dp_state.get('mode') == 'dp':
            self.recorder.add_estimates(self.psi_hat)

    def report(self, metrics_from_s: float, checkpoints_s=()) -> dict:
        rec = self.recorder
        r = rec.report(metrics_from_s)
        r['checkpoints'] = {f'{tc:g}': rec.ne_error_at(tc) for tc in checkpoints_s}
        r['psi_hat'] = None if self.psi_hat is None else list(self.psi_hat)
        r['psi_hat_range'] = dict(
            messages=rec.psi_n,
            min=None if rec.psi_min is None else [float(v) for v in rec.psi_min],
            max=None if rec.psi_max is None else [float(v) for v in rec.psi_max],
        )
        return r

    def close(self):
        self.recorder.close()
