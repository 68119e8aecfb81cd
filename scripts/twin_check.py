#!/usr/bin/env python3
"""Twin = graph: the headless twin and the one-process graph on the same options give the same
report and trace, and the twin's speed (rov_bringup.twin_check; the cases of issue 25).
Writes twin.json and twin.md to ``--out`` (docs/results)."""

import json
import os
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
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    out = twin_check.check(a.case, a.duration)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, 'twin.json'), 'w') as f:
        json.dump(out, f, indent=2)
    with open(os.path.join(a.out, 'twin.md'), 'w') as f:
        f.write(twin_check.markdown(out))
    return 0 if all(not r['differing_fields'] for r in out['cases'].values()) else 1


if __name__ == '__main__':
    sys.exit(main())
