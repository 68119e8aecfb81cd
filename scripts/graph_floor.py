#!/usr/bin/env python3
"""The floor of the ROS graph (issue 15): rov_bringup.graph_floor, the suite's per-frame message
pattern with callbacks that do no work (scripts/bench_graph.py records it)."""

import sys

from rov_bringup.graph_floor import main

if __name__ == '__main__':
    sys.exit(main())
