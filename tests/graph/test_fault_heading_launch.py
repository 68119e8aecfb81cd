"""Fault heading, the launcher as a user runs it: thruster 1 dies at t = 30 s in the
station-keeping scenario (50/50 N current, field noise) and the sim flags it on thrusters/health
(--faults, --thruster-health). At the held heading 0 the three thrusters left cannot hold the
current; the controller turns the setpoint heading into a holdable sector (about 49..98 deg:
about 64 deg, 15 deg inside) and says so in its log.

That the vehicle then keeps station there (120 s) runs on the headless twin
(tests/unit/test_closed_loop_twin.py, the same checks): the fault handling lives in the cores and
the twin equals the graph, also with a thruster fault (tests/graph/test_twin_equals_graph.py).
Here: the launcher's options, the controller's log line on the console and the trace."""

import csv
import math
import re

from rov_bringup import runs

T_FAULT, T_END = 30.0, 34.0


def test_dead_thruster_turns_to_a_holdable_heading(tmp_path):
    rep, trace = tmp_path / 'r.json', tmp_path / 't.csv'
    args = ['--speed', '0', '--quiet', '--duration', str(T_END), '--noise', 'field',
            '--faults', f'thruster_dead:1@{T_FAULT:g}', '--thruster-health']  # fmt: skip
    spec = runs.RunSpec(args, report=str(rep), trace=str(trace), timeout_s=300)
    p = runs.run(spec, capture=True)
    assert p.rc == 0, p.stdout[-3000:] + p.stderr[-3000:]
    m = re.search(
        r'thruster_1 dead: heading (-?[0-9.]+) -> (-?[0-9.]+) deg so that the thrusters left '
        r'hold the current',
        p.stderr,
    )
    assert m, p.stderr[-3000:]
    # the estimate after 25 s of DP is close to the 50/50 N current: about 15 deg inside 49
    h = float(m.group(2))
    assert abs(float(m.group(1))) < 2.0 and 60.0 <= h <= 68.0, m.group(0)
    rows = list(csv.DictReader(trace.open()))
    assert float(rows[-1]['t']) == T_END
    # the setpoint heading moved into the sector (trace precision), the position setpoint not
    assert abs(math.degrees(float(rows[-1]['sp_psi'])) - h) < 0.01
    before = next(row for row in rows if float(row['t']) >= 20.0)
    assert abs(math.degrees(float(before['sp_psi']))) < 2.0
    assert float(rows[-1]['sp_n']) == float(before['sp_n'])
    assert float(rows[-1]['sp_e']) == float(before['sp_e'])
