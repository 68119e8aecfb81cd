"""``scripts/net_inspection.py``: the must-show cases of issue 28 (rov_bringup.net.cases) on each
plant, field noise, measured on ground truth, on the headless twin with the sim's forward DVL
(sim beams -> the net-relative estimator -> the supervisor's net modes).

    scripts/net_inspection.py [--json FILE] [--plant paper4dof|6dof|both] [--case NAME ...]
                              [--engine headless|graph] [--out DIR] [--seed N] [--no-mcap]

Writes ``{"cases": [{"case", "plant", "pass", <metrics>, "limits"}]}`` to --json (default
docs/results/net_inspection.json), net_inspection.md, a PNG per case and plant (plan view,
distance over time), the coverage map PNG and the coverage MCAP (net_coverage.mcap) of
coverage-sector to --out (default docs/results). Exit code 0 whether or not the cases pass
(the JSON says); 2 for --engine graph: the cases are measured on the twin, which the graph
equals frame by frame on a net_follow run with a lost lock (tests/graph/test_net_twin.py).
"""

import os
import sys
import time

from rov_bringup import cli
from rov_bringup.net import cases, report, runner

PLANTS = ('paper4dof', '6dof')


def parse_args(argv=None, results='docs/results', root=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap, default=os.path.join(results, 'net_inspection.json'))
    cli.add_out(ap, results, 'directory of the result files', root=root)
    ap.add_argument('--plant', choices=PLANTS + ('both',), default='both')
    ap.add_argument('--case', nargs='*', choices=list(cases.CASES), default=None)
    cli.add_engine(ap)
    cli.add_seed(ap, 1)
    ap.add_argument('--no-mcap', action='store_true', help='no coverage MCAP')
    return ap.parse_args(argv)


def main(argv=None, results='docs/results', root=None) -> int:
    a = parse_args(argv, results, root)
    if a.engine != 'headless':
        print(
            f'[net] --engine {a.engine}: the cases are measured on the twin; the graph gives '
            'the same per-frame log (tests/graph/test_net_twin.py, runner.run_graph)',
            file=sys.stderr,
        )
        return 2
    plants = PLANTS if a.plant == 'both' else (a.plant,)
    todo = [(n, p) for n in (a.case or list(cases.CASES)) for p in plants]
    os.makedirs(a.out, exist_ok=True)
    rows, figs, mcap, t0 = [], [], None, time.monotonic()
    for k, (name, plant) in enumerate(todo, 1):
        print(f'[net] {k}/{len(todo)} {name} on {plant} ({a.engine}) ...', flush=True)
        case = cases.CASES[name]
        row, data = runner.run_case(case, plant, a.engine, a.seed)
        fig = os.path.join(a.out, f'net_{name}_{plant}.png')
        report.figure(row, data, fig)
        figs.append(fig)
        if 'coverage_grid' in data:
            cfig = os.path.join(a.out, f'net_coverage_map_{plant}.png')
            report.coverage_figure(row, data['coverage_grid'], cfig)
            figs.append(cfig)
            if not a.no_mcap and mcap is None:
                mcap = report.write_mcap(os.path.join(a.out, 'net_coverage.mcap'), row, data, case)
        rows.append(row)
        vals = ', '.join(f'{m} {report._fmt(row.get(m))}' for m in case.limits)
        print(
            f'[net]   {"pass" if row["pass"] else "FAIL"}: {vals} ({row["wall_s"]:.0f} s wall, '
            f'{time.monotonic() - t0:.0f} s so far)',
            flush=True,
        )
    cmd = ' '.join(['scripts/net_inspection.py'] + list(argv if argv is not None else sys.argv[1:]))
    meta = dict(command=cmd, engine=a.engine, seed=a.seed, noise='field')
    os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
    report.write_json(rows, a.json, meta)
    with open(os.path.join(a.out, 'net_inspection.md'), 'w') as f:
        f.write(report.markdown(rows, meta, figs, mcap))
    print(report.summary_table(rows), flush=True)
    print(f'[net] {sum(r["pass"] for r in rows)}/{len(rows)} pass; {a.json}', flush=True)
    return 0
