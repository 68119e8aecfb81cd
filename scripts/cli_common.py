"""The repository's paths for scripts/*.py, beside the shared command-line conventions
(rov_bringup.cli: ``parse_args(argv=None)``, ``main(argv=None) -> int``, the shared options)."""

import os

from rov_bringup import cli as _cli
from rov_bringup.cli import *  # noqa: F403  (the scripts' cli.parser, cli.add_seed, ...)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, 'docs', 'results')


def add_out(ap, default, help='directory of the result files'):
    _cli.add_out(ap, default, help, root=ROOT)
