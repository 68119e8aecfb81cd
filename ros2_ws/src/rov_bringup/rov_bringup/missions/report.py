"""The mission results: docs/results/missions.json, missions.md (the table, limits and measured
numbers) and one PNG per case and plant (footprint with the path; errors over time)."""

import json
import math
import os

import numpy as np

from rov_bringup.missions.cases import CASES


def _fmt(v):
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if isinstance(v, float):
        return f'{v:.3f}' if abs(v) < 100 else f'{v:.1f}'
    return str(v)


def case_table(rows, cases, limits, label) -> str:
    """One line per case and metric, the plants side by side (README): ``limits(case, per)``
    -> {metric: limit} of a case (``per``: its rows by plant), ``label(limit)`` -> the limit's
    text; a value outside ``cases[case].within`` is marked not met."""
    by = {}
    for r in rows:
        by.setdefault(r['case'], {})[r['plant']] = r
    plants = sorted({r['plant'] for r in rows}, key=lambda p: p != 'paper4dof')
    out = [
        '| case | metric (limit) | ' + ' | '.join(plants) + ' |',
        '|---|---|' + '---|' * len(plants),
    ]
    for case, per in by.items():
        for k, lim in limits(case, per).items():
            cells = []
            for p in plants:
                r = per.get(p)
                if r is None:
                    cells.append('')
                    continue
                ok = cases[case].within(k, r.get(k))
                cells.append(_fmt(r.get(k)) + ('' if ok else ' (**not met**)'))
            out.append(f'| `{case}` | `{k}` ({label(lim)}) | ' + ' | '.join(cells) + ' |')
    return '\n'.join(out) + '\n'


def _limit(lim) -> str:
    return ('must be ' + _fmt(lim)) if isinstance(lim, bool) else f'<= {_fmt(lim)}'


def summary_table(rows) -> str:
    """The missions' :func:`case_table` (the limits each row carries)."""
    return case_table(rows, CASES, lambda case, per: next(iter(per.values()))['limits'], _limit)


def write_json(rows, path, meta):
    with open(path, 'w') as f:
        json.dump(dict(meta, cases=rows), f, indent=1)


def markdown(rows, meta, figures, recording=None) -> str:
    out = [
        '# Missions: flying the vehicle (issue 26)',
        '',
        f'Written by `{meta["command"]}` ({meta["engine"]} engine, field noise, seed '
        f'{meta["seed"]}); metrics on ground truth. Every case, plant and number below is in '
        '[missions.json](missions.json). `pass`: every metric within its limit.',
        '',
        summary_table(rows),
        'Per case and plant:',
        '',
        '| case | plant | pass | metric | limit | measured |',
        '|---|---|---|---|---|---|',
    ]
    for r in rows:
        lim = r['limits']
        first = True
        for k, v in lim.items():
            head = f'`{r["case"]}` | {r["plant"]} | {"**yes**" if r["pass"] else "NO"}'
            cells = head if first else ' | | '
            out.append(f'| {cells} | `{k}` | {_limit(v)} | {_fmt(r.get(k))} |')
            first = False
        if not lim:
            out.append(f'| `{r["case"]}` | {r["plant"]} | (no limits) | | | |')
    fails = [r for r in rows if not r['pass']]
    if fails:
        out += ['', '## Not met', '']
        for r in fails:
            c = CASES[r['case']]
            bad = [
                f'`{k}` {_fmt(r.get(k))} (limit {_fmt(v)})'
                for k, v in r['limits'].items()
                if not c.within(k, r.get(k))
            ]
            out.append(f'- `{r["case"]}` on {r["plant"]}: ' + ', '.join(bad) + '.')
        out.append('')
        for name in dict.fromkeys(r['case'] for r in fails):
            if CASES[name].note:
                out.append(f'- `{name}`: {CASES[name].note}.')
    out += ['', '## The cases', '']
    for name, c in CASES.items():
        out.append(f'- `{name}` ({c.duration_s:g} s): {c.description}.')
    if recording and os.path.exists(recording):
        with open(recording) as f:
            rec = json.load(f)
        r = rec['cases'][0]
        c = (
            CASES.get(r['case'])
            or __import__(
                'rov_bringup.missions.cases', fromlist=['RECORDED_SURVEY']
            ).RECORDED_SURVEY
        )
        st = r.get('recording', {})
        out += [
            '',
            '## A survey recorded',
            '',
            f'[{r["file"]}]({r["file"]}) ({r["size_mb"]} MB, written by `{rec["command"]}`): '
            f'the one-process graph with the recorder (every topic, as `./scripts/run --record` '
            f'writes it), {c.duration_s:g} s of {c.description}; {st.get("written")} messages on '
            f'{st.get("channels")} topics, {st.get("dropped")} dropped, {st.get("lost")} lost; '
            f'survey lines flown: {r.get("lines_flown")}. `./scripts/plot {r["file"]}` draws its '
            'figures.',
        ]
    out += ['', '## Figures', '']
    for r, fig in zip(rows, figures):
        out.append(f'![{r["case"]} on {r["plant"]}]({os.path.basename(fig)})')
        out.append('')
    extra = [
        r
        for r in rows
        if any(
            k not in ('case', 'plant', 'engine', 'pass', 'limits', 'wall_s')
            and k not in r['limits']
            for k in r
        )
    ]
    if extra:
        out += ['## Other measured values', '']
        for r in extra:
            keys = [
                k
                for k in r
                if k not in r['limits']
                and k
                not in ('case', 'plant', 'engine', 'pass', 'limits', 'wall_s', 'steps', 'reasons')
            ]
            vals = ', '.join(f'{k} {_fmt(r[k])}' for k in keys)
            out.append(f'- `{r["case"]}` {r["plant"]}: {vals}')
        out.append('')
    return '\n'.join(out) + '\n'


def figure(row, data, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t, eta, ref, sp = data['t'], data['eta'], data['ref'], data['sp']
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.plot(eta[:, 1], eta[:, 0], lw=1.2, label='vehicle (truth)')
    a.plot(ref[:, 1], ref[:, 0], '--', lw=0.9, label='reference')
    ok = np.isfinite(sp[:, 0])
    a.plot(sp[ok, 1], sp[ok, 0], 'k+', ms=6, label='setpoints', ls='none')
    if row['case'] == 'geofence':
        from rov_msgs_py.site import load_site

        cg = load_site().cage
        th = np.linspace(0, 2 * math.pi, 400)
        for r, st in ((cg.radius_m, '-'), (cg.inner_radius_m, ':')):
            a.plot(cg.centre_e + r * np.sin(th), cg.centre_n + r * np.cos(th), 'r' + st, lw=0.8)
        a.set_xlim(-6, 6)
        a.set_ylim(17, 26)
    a.set_xlabel('E (m)')
    a.set_ylabel('N (m)')
    a.set_aspect('equal', adjustable='datalim')
    a.legend(fontsize=7)
    a.set_title(f'{row["case"]} ({row["plant"]}): footprint')
    e = eta - ref
    e[:, 3] = (e[:, 3] + math.pi) % (2 * math.pi) - math.pi
    b.plot(t, np.hypot(e[:, 0], e[:, 1]), lw=0.9, label='N-E error to reference (m)')
    b.plot(t, e[:, 2], lw=0.9, label='depth error (m)')
    b.plot(t, np.degrees(e[:, 3]) / 10.0, lw=0.9, label='heading error (deg / 10)')
    speed = np.hypot(data['nu'][:, 0], data['nu'][:, 1])
    b.plot(t, speed, lw=0.9, label='speed (m/s)')
    b.set_xlabel('t (s)')
    b.legend(fontsize=7)
    b.grid(alpha=0.3)
    b.set_title('errors over time (' + ('pass' if row['pass'] else 'FAIL') + ')')
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
