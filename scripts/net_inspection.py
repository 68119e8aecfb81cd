#!/usr/bin/env python3
"""Net inspection (issue 28): the cases of rov_bringup.net.cases on both plants, field noise,
on the twin with the net; the command line of rov_bringup.net.inspection (its docstring has the
options)."""

import sys

import cli_common as cli

from rov_bringup.net import inspection


def parse_args(argv=None):
    return inspection.parse_args(argv, results=cli.RESULTS, root=cli.ROOT)


def main(argv=None) -> int:
    return inspection.main(argv, results=cli.RESULTS, root=cli.ROOT)


if __name__ == '__main__':
    sys.exit(main())
