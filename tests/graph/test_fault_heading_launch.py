"""Fault heading, the launcher as a user runs it: thruster 1 dies at t = 30 s in the
station-keeping scenario (50/50 N current, field noise) and the sim flags it on thrusters/health.
At the held heading 0 the three thrusters left cannot hold the current; the controller turns
the setpoint heading into a holdable sector (about 49..98 deg: about 64 deg, 15 deg inside) and the
vehicle keeps station there."""

import csv
import json
import math
import re

from rov_bringup import runs


def test_dead_thruster_turns_to_a_holdable_heading(tmp_path):
    rep, trace = tmp_path / 'r.json', tmp_path / 't.csv'
    args = ['--speed', '0', '--quiet', '--duration', '120', '--noise', 'field',
            '--faults', 'thruster_dead:1@30', '--thruster-health']  # fmt: skip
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
    r = json.loads(rep.read_text())
    assert r['ne_mean_m'] < 0.15, r
    rows = list(csv.DictReader(trace.open()))
    late = [row for row in rows if float(row['t']) >= 90.0]
    assert late
    for row in late:
        # the setpoint heading moved into the sector, the vehicle holds it and the position
        assert abs(math.degrees(float(row['sp_psi'])) - h) < 0.01  # trace precision
        psi = math.degrees(float(row['psi']))
        assert 49.0 <= psi <= 98.0, psi
        ne = math.hypot(float(row['n']) - float(row['sp_n']), float(row['e']) - float(row['sp_e']))
        assert ne < 0.3, (row['t'], ne)
    # the position setpoint did not move
    first = next(row for row in rows if float(row['t']) >= 20.0)
    assert float(late[-1]['sp_n']) == float(first['sp_n'])
    assert float(late[-1]['sp_e']) == float(first['sp_e'])
