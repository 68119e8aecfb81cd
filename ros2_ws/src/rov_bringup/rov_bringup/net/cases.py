"""The must-show cases of issue 28 (case names and metric keys as the issue gives them): each a
scenario of flying actions (mission.FLIGHT_KINDS) near the net, its metrics on ground truth
(metrics.py, against the simulator's net) and the limits they must meet. Field noise. The
vehicle starts 4 m inside the nominal net on its north side (azimuth 0), facing it; DP engages
at 5 s and the net mode starts at 10 s."""

import math
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

import numpy as np

from rov_bringup import mission
from rov_bringup.missions.cases import current_force
from rov_bringup.net import metrics as nm

E = mission.Event
START = [21.0, 0.0, 5.0, 0.0]  # 4 m inside the 25 m net, azimuth 0, facing it
NET_T = 10.0
#: the default current (mission: current_force_ned 50 / 50 N) as the velocity that loads the
#: vehicle like it (Appendix A damping 250 v + 350 v^2 = 50 per axis): it deforms the net
DEFAULT_CURRENT_SPEED = math.hypot(
    *(2 * [(-250.0 + math.sqrt(250.0**2 + 4 * 350.0 * 50.0)) / 700.0])
)
DEFAULT_CURRENT_TOWARDS = 45.0


@dataclass
class NetCase:
    name: str
    description: str
    duration_s: float
    events: List[mission.Event]
    measure: Callable[[dict, 'NetCase'], dict]
    #: metric -> (op, value): op '<=', '>=', '==' or 'is' (a bool)
    limits: Dict[str, tuple]
    controller: dict = field(default_factory=dict)
    #: the current: (speed m/s, towards deg) or None (the default current)
    current: Optional[tuple] = None
    beam_faults: List[tuple] = field(default_factory=list)
    #: the controller's site: the cage's margin (m) if not the site file's (keep-out case)
    site_margin_m: Optional[float] = None
    note: str = ''

    def scenario(self, site_file: str = '') -> mission.Scenario:
        sim = {'initial_pose': list(START)}
        if self.current is not None:
            sim['current_force_ned'] = current_force(*self.current)
        ctl = {'setpoint': list(START), **self.controller}
        if site_file:
            ctl['site_file'] = site_file
        return mission.Scenario(
            name=f'net-{self.name}',
            description=self.description,
            duration_s=self.duration_s,
            events=list(self.events),
            params={'sim': sim, 'dp_controller': ctl},
        )

    def within(self, key, v) -> bool:
        op, lim = self.limits[key]
        if op == 'is':
            return v is lim
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            return False
        return {'<=': v <= lim, '>=': v >= lim, '==': v == lim}[op]

    def judge(self, m: dict) -> bool:
        return all(self.within(k, m.get(k)) for k in self.limits)


def _truth(d, case):
    """Per truth row: the sim's distance to the net, the heading of the net's normal there (the
    net deformed by the current of that frame)."""
    if 'net_truth_chi' not in d:
        d['net_truth_chi'] = nm.normal_heading(d['eta'], d['net_model'], d['net_current_ne'])
    return d['net_truth_distance'], d['net_truth_chi']


def mean_current(d):
    return tuple(float(x) for x in np.mean(d['net_current_ne'], axis=0))


def _following(d, case, distance, speed, direction):
    """The follow metrics over the rows where the follower follows (and, for the speed, where
    its reference cruises at the speed)."""
    dist, chi = _truth(d, case)
    t, eta, nu = d['t'], d['eta'], d['nu']
    follow = d['net_state'] == 'follow'
    cruise = follow & (np.abs(d['net_speed_ref'] - speed) < 1e-3 * max(speed, 1e-3))
    rel = np.degrees(nm.wrap(eta[:, 3] - chi))
    out = dict(
        distance_err_rms_m=nm.rms(dist[follow] - distance),
        distance_err_max_m=float(np.max(np.abs(dist[follow] - distance))) if follow.any() else None,
        relative_heading_rms_deg=nm.rms(rel[follow]),
        follow_s=float(np.count_nonzero(follow)) * float(np.median(np.diff(t))),
    )
    if speed > 0.0:  # direction None: either way (the rows of a sector alternate)
        v = nm.along_speed(eta[cruise], nu[cruise], chi[cruise], direction or 'right')
        if direction is None:
            v = np.abs(v)
        out['speed_err_rms_frac'] = nm.rms((v - speed) / speed)
    return out


def _safety(d, case, t0=NET_T):
    """The closest approach from t0 on and the contacts: the sim's counter (entries of the body
    origin within net_contact_clearance_m, 0.5 m) and the same count on the truth rows."""
    dist, _chi = _truth(d, case)
    sel = d['t'] >= t0
    return dict(
        distance_min_m=float(np.min(dist[sel])),
        contacts=int(d['net_contacts'][-1]),
        contacts_on_truth_rows=nm.contacts(dist),
    )


def _estimate(d):
    """The share of the truth rows from the net mode's start on whose dp/state says locked."""
    sel = d['t'] >= NET_T
    lock = d['net_lock'][sel]
    return dict(lock_fraction=float(np.mean(np.nan_to_num(lock, nan=0.0) > 0.5)))


def _az_span(d):
    eta = d['eta'][d['net_state'] != '']
    if len(eta) == 0:
        return None
    az = np.degrees(np.unwrap(np.arctan2(eta[:, 1], eta[:, 0])))
    return float(az.max() - az.min())


# ------------------------------------------------------------------ the cases
ROW = dict(
    net_sector_azimuth_deg=[0.0, 90.0],
    net_sector_depth_m=[5.0, 5.0],
    net_distance_m=1.5,
    net_speed=0.2,
)


def _follow_still(d, case):
    m = _following(d, case, 1.5, 0.2, 'right')
    m.update(_safety(d, case), azimuth_span_deg=_az_span(d), **_estimate(d))
    m['rows_done'] = int(np.any(d['net_state'] == 'done'))
    return m


def _follow_deformed(d, case):
    m = _following(d, case, 1.5, 0.2, 'right')
    m.update(_safety(d, case), azimuth_span_deg=_az_span(d), **_estimate(d))
    return m


SECTOR = dict(
    net_sector_azimuth_deg=[0.0, 90.0],
    net_sector_depth_m=[3.0, 8.0],
    net_row_spacing_m=1.0,
    net_distance_m=1.5,
    net_speed=0.2,
)


def _coverage_sector(d, case):
    g = nm.coverage(
        d['eta'], d['net_model'], mean_current(d), SECTOR['net_sector_azimuth_deg'], [3.0, 8.0]
    )
    d['coverage_grid'] = g
    m = dict(coverage_frac=g.fraction)
    m.update(_safety(d, case))
    m.update(_following(d, case, 1.5, 0.2, None))
    m['rows_done'] = int(np.any(d['net_state'] == 'done'))
    m.update(_estimate(d))
    return m


LOST = (80.0, 90.0)


def _lost_lock(d, case):
    dist, _chi = _truth(d, case)
    t = d['t']
    m = _safety(d, case)
    after = t >= LOST[1]
    st = d['net_state']
    back = after & (st == 'follow')
    m['resumed_after_s'] = float(t[np.argmax(back)] - LOST[1]) if back.any() else None
    end = t >= t[-1] - 10.0
    m['resumes'] = bool(
        back.any() and np.all(st[end] == 'follow') and nm.rms(dist[end] - 1.5) < 0.15
    )
    during = (t >= LOST[0]) & (t < LOST[1])
    m['lost_state_during_fault'] = bool(np.any(st[during] == 'lost'))
    m['distance_at_fault_end_m'] = float(dist[during][-1]) if during.any() else None
    m.update(_estimate(d))
    return m


#: the keep-out case's commands toward the net (the net ~25.4 m N of the centre there, the
#: vehicle held 1.5 m from it; the site's margin 0.2 m lets these through the cage geofence):
#: (event, what refuses or limits it: the answer's or the controller's warning text)
KO_COMMANDS = [
    (E(60.0, 'setpoint', (24.6, 0.0, 5.0, 0.0)), 'setpoint rejected'),
    (E(62.0, 'param', (('setpoint', [24.7, 0.3, 5.0, 0.0]),)), 'answer'),
    (E(64.0, 'goto', (24.65, -0.3, 5.0, 0.0)), 'goto refused'),
    (E(66.0, 'path', ((23.8, 0.0, 5.0), (24.7, 0.0, 5.0))), 'path refused'),
    (E(70.0, 'cmd_vel', (0.5, 0.0, 0.0, 0.0, 15.0)), 'net distance'),
    (E(91.0, 'cmd_vel', (0.5, 0.0, 0.0, 0.0, 20.0)), 'stick toward the net limited'),
    (E(116.0, 'cmd_vel', (0.5, 0.0, 0.0, 0.0, 15.0)), 'stick toward the net limited'),
]
KO_MODES = [E(90.0, 'mode', ('assisted',)), E(115.0, 'mode', ('manual', True, True))]


def _keep_out(d, case):
    m = _safety(d, case)
    logs = [(text) for _lvl, text in d['controller_log']]
    answers = {(o[0], o[1]): o for o in d['outcomes']}
    ok_n, reasons = 0, []
    for ev, what in KO_COMMANDS:
        if what == 'answer':
            o = answers.get((ev.t, ev.kind))
            ok = o is not None and not o[2] and ('keep-out' in o[3] or 'cage' in o[3])
            why = o[3] if o else ''
        else:
            hit = [x for x in logs if x.startswith(what) or what in x]
            hit = [x for x in hit if 'keep-out' in x or 'cage' in x]
            ok = bool(hit)
            why = hit[0] if hit else ''
            if hit:
                logs.remove(hit[0])
        ok_n += int(ok)
        reasons.append(why)
    m.update(
        commands_toward_net=len(KO_COMMANDS),
        refused_or_limited=ok_n,
        all_refused_or_limited=ok_n == len(KO_COMMANDS),
        reasons=reasons,
    )
    return m


CASES = {
    c.name: c
    for c in (
        NetCase(
            'follow-still',
            'undeformed net, no current; net_survey of one row at 5 m over azimuth 0..90 deg, '
            'd = 1.5 m, U = 0.2 m/s',
            260.0,
            [E(NET_T, 'param', tuple(ROW.items()) + (('mode', 'net_survey'),))],
            _follow_still,
            dict(
                distance_err_rms_m=('<=', 0.10),
                relative_heading_rms_deg=('<=', 3.0),
                speed_err_rms_frac=('<=', 0.10),
            ),
            current=(0.0, 0.0),
        ),
        NetCase(
            'follow-deformed',
            'the net deformed by a 0.2 m/s current across the cage (towards east); the same row',
            260.0,
            [E(NET_T, 'param', tuple(ROW.items()) + (('mode', 'net_survey'),))],
            _follow_deformed,
            dict(
                distance_err_rms_m=('<=', 0.15),
                distance_min_m=('>=', 1.0),
                contacts=('==', 0),
            ),
            current=(0.2, 90.0),
        ),
        NetCase(
            'coverage-sector',
            'net_survey of the sector azimuth 0..90 deg x depth 3..8 m: 5 boustrophedon rows 1 m '
            'apart, d = 1.5 m, U = 0.2 m/s; the default current (deformed net); the camera '
            'hfov 70 deg, vfov 50 deg, range 3 m',
            1150.0,
            [E(NET_T, 'param', tuple(SECTOR.items()) + (('mode', 'net_survey'),))],
            _coverage_sector,
            dict(coverage_frac=('>=', 0.95), contacts=('==', 0)),
        ),
        NetCase(
            'lost-lock',
            f'net_follow to the right at 0.2 m/s; every forward DVL beam dropped from '
            f'{LOST[0]:g} s to {LOST[1]:g} s mid-row; the default current',
            160.0,
            [E(NET_T, 'param', (('net_speed', 0.2), ('mode', 'net_follow')))],
            _lost_lock,
            dict(distance_min_m=('>=', 1.0), contacts=('==', 0), resumes=('is', True)),
            beam_faults=[LOST],
        ),
        NetCase(
            'keep-out',
            'net_follow holding 1.5 m (U = 0) with a cage margin of 0.2 m; setpoints (topic, '
            'parameter), a goto and a path within 1 m of the net, full surge stick toward it in '
            'net_follow (70 s), assisted (91 s) and manual with holds (116 s); the default '
            'current',
            140.0,
            [E(NET_T, 'param', (('net_speed', 0.0), ('mode', 'net_follow')))]
            + [ev for ev, _w in KO_COMMANDS]
            + KO_MODES,
            _keep_out,
            dict(distance_min_m=('>=', 1.0), all_refused_or_limited=('is', True)),
            site_margin_m=0.2,
        ),
    )
}
