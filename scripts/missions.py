#!/usr/bin/env python3
"""Scripted pilots and missions (issue 26): the must-show cases of rov_bringup.missions.cases on
each plant, field noise, measured on ground truth, headless by default (the twin; ``--engine
graph``: the one-process ROS graph).

    scripts/missions.py [--json FILE] [--plant paper4dof|6dof|both] [--case NAME ...]
                        [--engine headless|graph] [--out DIR] [--seed N]

Writes ``{"cases": [{"case", "plant", "pass", <metrics>, "limits"}]}`` to --json (default
docs/results/missions.json), missions.md and one PNG per case and plant to --out (default
docs/results). Exit code 0 whether or not the cases pass (the JSON says).
"""

import os
import sys
import time

import cli_common as cli

from rov_bringup.missions import cases, report, runner

PLANTS = ('paper4dof', '6dof')


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap, default=os.path.join(cli.RESULTS, 'missions.json'))
    cli.add_out(ap, cli.RESULTS)
    ap.add_argument('--plant', choices=PLANTS + ('both',), default='both')
    ap.add_argument('--case', nargs='*', choices=list(cases.CASES), default=None)
    cli.add_engine(ap)
    cli.add_seed(ap, 1)
    ap.add_argument(
        '--mcap',
        metavar='FILE',
        help='only record the short survey of '
        'cases.RECORDED_SURVEY on the graph with the recorder into FILE',
    )
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    if a.mcap:
        row, _ = runner.run_case(cases.RECORDED_SURVEY, 'paper4dof', 'graph', a.seed, a.mcap)
        row.update(file=os.path.basename(a.mcap), size_mb=round(os.path.getsize(a.mcap) / 1e6, 2))
        report.write_json(
            [row],
            os.path.splitext(a.mcap)[0] + '.json',
            dict(
                command=' '.join(
                    ['scripts/missions.py'] + list(argv if argv is not None else sys.argv[1:])
                )
            ),
        )
        print(f'[missions] {a.mcap}: {row}', flush=True)
        return 0
    plants = PLANTS if a.plant == 'both' else (a.plant,)
    names = a.case or list(cases.CASES)
    todo = [(n, p) for n in names for p in plants]
    os.makedirs(a.out, exist_ok=True)
    rows, figs, t0 = [], [], time.monotonic()
    for k, (name, plant) in enumerate(todo, 1):
        print(f'[missions] {k}/{len(todo)} {name} on {plant} ({a.engine}) ...', flush=True)
        row, data = runner.run_case(cases.CASES[name], plant, a.engine, a.seed)
        fig = os.path.join(a.out, f'missions_{name}_{plant}.png')
        report.figure(row, data, fig)
        rows.append(row)
        figs.append(fig)
        vals = ', '.join(f'{m} {report._fmt(row.get(m))}' for m in row['limits'])
        print(
            f'[missions]   {"pass" if row["pass"] else "FAIL"}: {vals} '
            f'({row["wall_s"]:.0f} s wall, {time.monotonic() - t0:.0f} s so far)',
            flush=True,
        )
    meta = dict(
        command=' '.join(
            ['scripts/missions.py'] + list(argv if argv is not None else sys.argv[1:])
        ),
        engine=a.engine,
        seed=a.seed,
        noise='field',
    )
    os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
    report.write_json(rows, a.json, meta)
    with open(os.path.join(a.out, 'missions.md'), 'w') as f:
        f.write(report.markdown(rows, meta, figs, os.path.join(a.out, 'missions_survey.json')))
    print(report.summary_table(rows), flush=True)
    print(f'[missions] {sum(r["pass"] for r in rows)}/{len(rows)} pass; {a.json}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
