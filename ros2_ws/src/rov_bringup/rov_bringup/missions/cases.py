"""The must-show cases of issue 26 (case names and metric keys as the issue gives them): each a
scenario of flying actions (mission.FLIGHT_KINDS, DP engaged at 5 s on the vehicle), its metrics
on ground truth (metrics.py) and the limits they must meet. Field noise and the default current
(50 / 50 N, about 0.15 m/s per axis) unless a case says otherwise."""

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List

import numpy as np

from rov_bringup import mission
from rov_bringup.missions import metrics as mt

E = mission.Event
#: Appendix A damping (mission.APPENDIX_A_PSI): linear and quadratic, surge and sway
_DL, _DN = (250.0, 200.0), (350.0, 350.0)


def current_force(speed, towards_deg) -> list:
    """current_force_ned [N, E, 0, 0] (N) that loads the vehicle at heading 0 like a current of
    ``speed`` m/s towards ``towards_deg`` (the Appendix A damping, per axis)."""
    a = math.radians(towards_deg)
    v = (speed * math.cos(a), speed * math.sin(a))
    return [_DL[i] * v[i] + _DN[i] * v[i] * abs(v[i]) for i in range(2)] + [0.0, 0.0]


@dataclass
class Case:
    name: str
    description: str
    duration_s: float
    events: List[mission.Event]
    measure: Callable[[dict], dict]
    limits: Dict[str, float]  # metric -> upper limit (<=); a bool metric must be True
    sim: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    note: str = ''  # what limits the case where it is not met (missions.md)

    def scenario(self) -> mission.Scenario:
        return mission.Scenario(
            name=f'mission-{self.name}',
            description=self.description,
            duration_s=self.duration_s,
            events=list(self.events),
            params={'sim': dict(self.sim), 'dp_controller': dict(self.controller)},
        )

    def within(self, key: str, v) -> bool:
        """The metric key's value v within its limit."""
        lim = self.limits[key]
        if isinstance(lim, bool):
            return v is lim
        return isinstance(v, (int, float)) and math.isfinite(v) and v <= lim

    def judge(self, m: dict) -> bool:
        return all(self.within(k, m.get(k)) for k in self.limits)


def _idx(d, t0):
    return int(np.searchsorted(d['t'], t0))


def _held_errors(d, t0):
    """The largest depth and heading errors (truth) to what the controller holds there (the
    reference of dp/state: the depth and heading captured at the switch) from t0 on."""
    t, eta, ref = d['t'], d['eta'], d['ref']
    sel = (t >= t0) & np.isfinite(ref[:, 2])
    nav = sel & np.isfinite(d['est'][:, 2])
    return dict(
        depth_err_max_m=float(np.max(np.abs(eta[sel, 2] - ref[sel, 2]))),
        heading_err_max_deg=mt.heading_deviation_deg(t[sel], eta[sel, 3] - ref[sel, 3], 0, psi0=0),
        # the controller's heading (the EKF's, dp/state) to the truth over the same window
        heading_estimate_error_max_deg=mt.heading_deviation_deg(
            t[nav], d['est'][nav, 2] - eta[nav, 3], 0, psi0=0
        ),
    )


# ------------------------------------------------------------------ assisted-release
AR_STICK, AR_RELEASE = 20.0, 30.0


def _assisted_release(d):
    t, eta = d['t'], d['eta']
    i = _idx(d, AR_RELEASE)
    direction = (math.cos(eta[i, 3]), math.sin(eta[i, 3]))
    stop, rebound = mt.stop_and_rebound(t, eta, AR_RELEASE, direction)
    return dict(
        stop_distance_m=stop,
        rebound_m=rebound,
        **_held_errors(d, AR_STICK),
        speed_at_release_mps=mt.peak_speed(d['nu'][i : i + 1]),
    )


# ------------------------------------------------------------------ hold-while-moving
HM_HOLD = 30.0


def _hold_while_moving(d):
    t, eta = d['t'], d['eta']
    i = _idx(d, HM_HOLD)
    v = mt.ned_velocity(eta[i : i + 1], d['nu'][i : i + 1])[0]
    j = i + int(np.argmax(d['mode'][i:] == 'dp'))  # the first dp/state after the hold
    stop = d['sp'][j]
    err = np.hypot(eta[:, 0] - stop[0], eta[:, 1] - stop[1])
    est = d['est']
    err_est = np.hypot(est[:, 0] - stop[0], est[:, 1] - stop[1])
    return dict(
        overshoot_m=mt.overshoot(t, eta, stop, v, HM_HOLD),
        settle_s=mt.settle_time(t, err, 0.05, HM_HOLD),
        # the same on the controller's estimate (dp/state): what the control settles
        settle_on_estimate_s=mt.settle_time(t, np.nan_to_num(err_est, nan=1.0), 0.05, HM_HOLD),
        estimate_error_max_m=float(
            np.nanmax(np.hypot(*(eta[t >= HM_HOLD, :2] - est[t >= HM_HOLD, :2]).T))
        ),
        speed_at_hold_mps=float(np.hypot(*v)),
        stop_point=[float(x) for x in stop[:3]],
    )


# ------------------------------------------------------------------ goto-speed-limit
GOTO_T, GOTO_GOAL = 11.0, (10.0, 0.0, 5.0, 0.0)


def _goto_speed_limit(d):
    t, eta = d['t'], d['eta']
    i = _idx(d, GOTO_T)
    goal = np.array(GOTO_GOAL[:2])
    direction = goal - eta[i, :2]
    return dict(
        peak_speed_mps=mt.peak_speed(d['nu'], t >= GOTO_T),
        overshoot_m=mt.overshoot(t, eta, goal, direction, GOTO_T),
        final_error_m=float(np.hypot(*(eta[-1, :2] - goal))),
    )


# ------------------------------------------------------------------ survey-lawnmower
SV = dict(
    survey_pattern='lawnmower',
    survey_origin=[0.0, 0.0],
    survey_length_m=10.0,
    survey_width_m=3.0,
    survey_line_heading_deg=0.0,
    survey_spacing_m=1.0,
    survey_depth_m=5.0,
    survey_speed=0.25,
    survey_heading='fixed',
)
SV_T = 10.0


def _survey_lines():
    from rov_dp_controller.guidance import lawnmower

    s = lawnmower(
        SV['survey_origin'],
        SV['survey_length_m'],
        SV['survey_width_m'],
        SV['survey_line_heading_deg'],
        SV['survey_spacing_m'],
        SV['survey_depth_m'],
        SV['survey_speed'],
        SV['survey_heading'],
    )
    wp = s.waypoints
    return [(2 * k + 1, wp[2 * k], wp[2 * k + 1]) for k in range(len(wp) // 2)]


def _survey(d):
    eta, nu, leg, mode = d['eta'], d['nu'], d['leg'], d['mode']
    xt, ve, he = [], [], []
    lines = _survey_lines()
    for k, a, b in lines:
        sel = (mode == 'survey') & (leg == k)
        if not np.any(sel):
            return dict(lines_flown=0, cross_track_rms_m=None)
        x, v, h = mt.line_following(eta[sel], nu[sel], a, b, SV['survey_speed'], 0.0)
        xt.append(x), ve.append(v), he.append(h)
    xt, ve, he = np.concatenate(xt), np.concatenate(ve), np.concatenate(he)
    return dict(
        cross_track_rms_m=mt.rms(xt),
        cross_track_max_m=float(np.max(np.abs(xt))),
        speed_err_rms_frac=mt.rms(ve),
        heading_rms_deg=mt.rms(he),
        lines_flown=len(lines),
    )


# ------------------------------------------------------------------ manual with holds
MH_MODE, MH_STICK, MH_RELEASE = 10.0, 12.0, 32.0


def _manual_holds(d):
    eta = d['eta']
    i = _idx(d, MH_STICK)
    return dict(
        **_held_errors(d, MH_MODE + 0.5),
        distance_flown_m=float(np.hypot(*(eta[_idx(d, MH_RELEASE), :2] - eta[i, :2]))),
    )


# ------------------------------------------------------------------ geofence
GF_OUT = [  # the out-of-cage commands: (event, what the refusal names)
    E(8.0, 'param', (('setpoint', [30.0, 0.0, 5.0, 0.0]),)),
    E(9.0, 'param', (('setpoint', [0.0, 0.0, 19.5, 0.0]),)),
    E(10.0, 'setpoint', (0.0, 24.0, 5.0, 0.0)),
    E(11.0, 'goto', (0.0, -24.0, 5.0, 0.0)),
    E(12.0, 'path', ((19.0, 5.0, 5.0), (30.0, 5.0, 5.0))),
    E(13.0, 'param', tuple(dict(SV, survey_origin=[20.0, 0.0]).items()) + (('mode', 'survey'),)),
]
GF_LOG = {'setpoint': 'setpoint rejected', 'goto': 'goto refused', 'path': 'path refused'}


def _geofence(d):
    from rov_msgs_py.site import load_site

    cage = load_site().cage
    logs = [text for _lvl, text in d['controller_log']]
    answers = {(o[0], o[1]): o for o in d['outcomes']}
    refused = 0
    reasons = []
    for ev in GF_OUT:
        if ev.kind in GF_LOG:  # a message: the controller's warning says why
            hit = [x for x in logs if x.startswith(GF_LOG[ev.kind]) and 'cage' in x]
            ok = len(hit) > 0
            why = hit[0] if hit else ''
            if hit:
                logs.remove(hit[0])
        else:  # a parameter set: refused in its answer
            o = answers.get((ev.t, ev.kind))
            ok = o is not None and not o[2] and 'cage' in o[3]
            why = o[3] if o else ''
        refused += int(ok)
        reasons.append(why)
    return dict(
        cage_excursion_m=mt.cage_excursion(
            d['eta'], cage.inner_radius_m, cage.max_depth_m, (cage.centre_n, cage.centre_e)
        ),
        max_radius_m=float(np.max(np.hypot(d['eta'][:, 0], d['eta'][:, 1]))),
        out_of_cage_commands=len(GF_OUT),
        refused_with_reason=refused,
        all_refused=refused == len(GF_OUT),
        reasons=reasons,
    )


# ------------------------------------------------------------------ mode-switch-bumpless
SWITCH_MODES = ('manual', 'assisted', 'dp', 'goto', 'path', 'survey')
SW_T0, SW_DT = 10.0, 6.0


def switch_sequence(modes=SWITCH_MODES) -> list:
    """A walk through every ordered pair of modes once (an Euler circuit of the complete
    directed graph, Hierholzer), starting and ending at the first."""
    edges = {m: [n for n in modes if n != m] for m in modes}
    stack, path = [modes[0]], []
    while stack:
        v = stack[-1]
        if edges[v]:
            stack.append(edges[v].pop(0))
        else:
            path.append(stack.pop())
    return path[::-1]


def _switch_event(t, mode, k):
    if mode == 'goto':
        return [E(t, 'goto', (1.0 + 0.5 * (k % 3), 0.5 * (k % 2), 5.0, 10.0 * (k % 2)))]
    if mode == 'path':
        return [E(t, 'path', ((0.5, 1.5, 5.0), (1.5, 1.5, 5.2)))]
    if mode == 'survey':
        p = dict(SV, survey_length_m=2.0, survey_width_m=1.0, survey_origin=[0.5, -1.0])
        return [E(t, 'param', tuple(p.items()) + (('mode', 'survey'),))]
    return [E(t, 'mode', (mode,))]


def _switch_events():
    ev = [E(SW_T0 - 2.0, 'param', (('depth_hold', True), ('heading_hold', True)))]
    for k, m in enumerate(switch_sequence()):
        ev += _switch_event(SW_T0 + k * SW_DT, m, k)
    return ev


def switch_times():
    return [5.0] + [SW_T0 + k * SW_DT for k in range(len(switch_sequence()))]


def _bumpless(d):
    from rov_msgs_py.vehicle import load_vehicle

    v = load_vehicle()
    fmax = mt.max_thrust_per_dof(v.B, v.f_min, v.f_max)
    all_steps = mt.thrust_steps(d['wt'], d['tau'], switch_times(), fmax)
    seq = ['off', 'dp'] + switch_sequence()
    pairs = [f'{a}->{b}' for a, b in zip(seq[:-1], seq[1:])]
    # the engage (off -> dp at 5 s) is the station keeping's own, which applies the trim at
    # once (g_z: the net buoyancy); it is reported, not judged
    steps = all_steps[1:]
    worst = int(np.nanargmax(steps))
    return dict(
        thrust_step_max_frac=float(np.nanmax(steps)),
        worst_switch=pairs[1 + worst],
        switches=len(steps),
        engage_step_frac=float(all_steps[0]),
        steps=[[p, round(s, 4)] for p, s in zip(pairs, all_steps)],
    )


HEADING_NOTE = (
    'the heading error is on ground truth: the compass through the EKF (field noise) is off the '
    'truth by heading_estimate_error_max_deg over the same window, of the size of the limit '
    '(the station-reference row: plain station keeping); on 6dof a vehicle moving '
    'obliquely through the water also feels the added-mass (Munk) moment of the 6-DOF plant, '
    "which the paper's 4-DOF model has not: the flying feed-forward learns its coefficient "
    'from zero while flying (supervisor.MUNK_GAIN, a normalised gradient), and the heading is '
    'at its largest while it learns (the first seconds of the stick): a prior at the added '
    'masses of the vehicle file would be wrong on paper4dof, whose plant has no such moment'
)


def _station_reference(d):
    t, eta, ref = d['t'], d['eta'], d['ref']
    sel = t >= 25.0
    e = eta[sel] - ref[sel]
    return dict(
        ne_err_max_m=float(np.max(np.hypot(e[:, 0], e[:, 1]))),
        **_held_errors(d, 25.0),
        estimate_error_max_m=float(np.nanmax(np.hypot(*(eta[sel, :2] - d['est'][sel, :2]).T))),
    )


CASES = {
    c.name: c
    for c in (
        Case(
            'assisted-release',
            'assisted at 15 s; cmd_vel surge 0.3 m/s from 20 s for 10 s, then released',
            60.0,
            [E(15.0, 'mode', ('assisted',)), E(AR_STICK, 'cmd_vel', (0.3, 0.0, 0.0, 0.0, 10.0))],
            _assisted_release,
            dict(
                stop_distance_m=0.5, rebound_m=0.05, depth_err_max_m=0.05, heading_err_max_deg=1.5
            ),
        ),
        Case(
            'hold-while-moving',
            'goto 10 m N at 0.3 m/s from 11 s; dp/hold at 30 s in the cruise',
            70.0,
            [
                E(10.0, 'param', (('goto_speed', 0.3),)),
                E(GOTO_T, 'goto', (20.0, 0.0, 5.0, 0.0)),
                E(HM_HOLD, 'hold'),
            ],
            _hold_while_moving,
            dict(overshoot_m=0.10, settle_s=10.0),
            note='settle_s is on ground truth; the controller settles its estimate on the stop '
            'point (settle_on_estimate_s), while the estimate itself, the EKF on field noise, '
            'wanders from the truth by more than the 0.05 m band after the stop '
            '(estimate_error_max_m, from the hold on), so the truth leaves the band again '
            'while the estimate holds; the station-reference row: the same in plain station '
            'keeping (its ne_err_max_m and estimate_error_max_m, both above 0.05 m, over the '
            "same seconds of the same sensor noise: not the brake, the navigation; the EKF's "
            'RMSE_h on this noise is about the band itself, docs/results/ekf.md). On 6dof the '
            "estimate also settles late (settle_on_estimate_s): in the cruise the law's "
            'current estimate takes up the part of the relative-flow damping that the nominal '
            'model of the feed-forward lacks (the 6-DOF plant drags on the velocity through '
            'the water, the 4-DOF model adds the current as a force), and after the brake it '
            'holds the vehicle short of the stop point until the adaptation at rest unlearns it',
        ),
        Case(
            'goto-speed-limit',
            'goto [10, 0, 5] (10 m N) with goto_speed 0.3 m/s from 11 s',
            80.0,
            [E(10.0, 'param', (('goto_speed', 0.3),)), E(GOTO_T, 'goto', GOTO_GOAL)],
            _goto_speed_limit,
            dict(peak_speed_mps=0.33, overshoot_m=0.05),
        ),
        Case(
            'survey-lawnmower',
            'mode survey at 10 s: lawnmower of 4 lines x 10 m N, 1 m spacing, 0.25 m/s, heading '
            'fixed 0, depth 5; current 0.2 m/s towards 45 deg',
            230.0,
            [E(SV_T, 'param', tuple(SV.items()) + (('mode', 'survey'),))],
            _survey,
            dict(
                cross_track_rms_m=0.10,
                cross_track_max_m=0.25,
                speed_err_rms_frac=0.10,
                heading_rms_deg=2.0,
            ),
            sim={'current_force_ned': current_force(0.2, 45.0)},
            note=HEADING_NOTE,
        ),
        Case(
            'manual-with-auto-depth-heading',
            'manual with depth and heading hold at 10 s; cmd_vel surge 0.15, sway 0.1 (the stick) '
            'from 12 s for 20 s',
            50.0,
            [
                E(MH_MODE, 'mode', ('manual', True, True)),
                E(MH_STICK, 'cmd_vel', (0.15, 0.1, 0.0, 0.0, MH_RELEASE - MH_STICK)),
            ],
            _manual_holds,
            dict(depth_err_max_m=0.05, heading_err_max_deg=1.5),
            note=HEADING_NOTE,
        ),
        Case(
            'geofence',
            'start at [19, 0, 5]; setpoints (parameter and topic), a goto, a path and a survey '
            'beyond the cage (8-13 s); assisted from 15 s with full surge towards the net for 30 '
            's; manual with holds from 50 s, full surge for 20 s',
            90.0,
            GF_OUT
            + [
                E(15.0, 'mode', ('assisted',)),
                E(16.0, 'cmd_vel', (0.5, 0.0, 0.0, 0.0, 30.0)),
                E(50.0, 'mode', ('manual', True, True)),
                E(51.0, 'cmd_vel', (0.5, 0.0, 0.0, 0.0, 20.0)),
            ],
            _geofence,
            dict(cage_excursion_m=0.10, all_refused=True),
            sim={'initial_pose': [19.0, 0.0, 5.0, 0.0]},
            controller={'setpoint': [19.0, 0.0, 5.0, 0.0]},
        ),
        Case(
            'station-reference',
            'no flying: DP engaged at 5 s holds; the errors to the reference from 25 s, the '
            'yardstick of the flying cases (no limits)',
            85.0,
            [],
            _station_reference,
            {},
        ),
        Case(
            'mode-switch-bumpless',
            f'engage at 5 s, then every ordered pair of {", ".join(SWITCH_MODES)} once, one '
            f'switch every {SW_DT:g} s from {SW_T0:g} s (depth and heading hold on), stick '
            'released',
            SW_T0 + len(switch_sequence()) * SW_DT,
            _switch_events(),
            _bumpless,
            dict(thrust_step_max_frac=0.10),
        ),
    )
}


#: the survey of the MCAP recording (scripts/missions.py --mcap): 2 lines x 5 m, 1 m apart
RECORDED_SURVEY = Case(
    'survey-recorded',
    'mode survey at 8 s: lawnmower of 2 lines x 5 m N, 1 m spacing, 0.25 m/s, heading fixed 0, '
    'depth 5; the default current',
    66.0,
    [
        E(
            8.0,
            'param',
            tuple(dict(SV, survey_length_m=5.0, survey_width_m=1.0).items())
            + (('mode', 'survey'),),
        )
    ],
    lambda d: dict(
        lines_flown=int(np.max(np.nan_to_num(d['leg'][d['mode'] == 'survey'], nan=-1)) + 1) // 2
    ),
    {},
)
