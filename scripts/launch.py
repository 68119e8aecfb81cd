#!/usr/bin/env python3
"""The launcher's command line (what ./scripts/run executes): rov_bringup.launcher, which is also
``python -m rov_bringup.launcher`` and the installed entry point ``lib/rov_bringup/launch``."""

import sys

from rov_bringup.launcher import main

if __name__ == '__main__':
    sys.exit(main())
