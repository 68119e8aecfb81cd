#!/usr/bin/env python3
"""Twin = graph: the headless twin and the one-process graph on the same options give the same
report and trace, and the twin's speed (rov_bringup.twin_check; the cases of issue 25).
Writes twin.json and twin.md to ``--out`` (docs/results)."""

import json
import os
import subprocess
import sys

import cli_common as cli

from rov_bringup import twin_check


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_duration(ap, 300.0)
    cli.add_out(ap, cli.RESULTS)
    ap.add_argument(
        '--case', action='append', choices=list(twin_check.CASES), help='only these cases'
    )
    ap.add_argument(
        '--baseline',
        metavar='TREE',
        help='also the frame budget and the replay of this checkout of another commit (its '
        'ros2_ws/src first on the path), against this tree',
    )
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    out = twin_check.check(a.case, a.duration)
    os.makedirs(a.out, exist_ok=True)
    md = twin_check.markdown(out)
    if a.baseline:
        commit = subprocess.run(
            ['git', '-C', a.baseline, 'rev-parse', '--short', 'HEAD'],
            capture_output=True,
            text=True,
        ).stdout.strip() or os.path.basename(os.path.abspath(a.baseline))
        cmp = twin_check.compare_budget(a.baseline)
        for k, (b, t) in cmp.items():
            print(f'{k}: baseline {b:.0f}, this tree {t:.0f}', flush=True)
        out['baseline'] = dict(tree=a.baseline, commit=commit, budget=cmp)
        md += twin_check.compare_markdown(cmp, a.baseline, commit, 3, os.getloadavg())
    with open(os.path.join(a.out, 'twin.json'), 'w') as f:
        json.dump(out, f, indent=2)
    with open(os.path.join(a.out, 'twin.md'), 'w') as f:
        f.write(md)
    return 0 if all(not r['differing_fields'] for r in out['cases'].values()) else 1


if __name__ == '__main__':
    sys.exit(main())
