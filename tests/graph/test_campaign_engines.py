"""scripts/campaign.py --compare-engines: the same runs headless and on the graph in one
invocation, each engine's runs per hour and their ratio, and the metrics equal run by run."""

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAMPAIGN = os.path.join(ROOT, 'scripts', 'campaign.py')


def test_compare_engines_gives_both_rates_and_equal_metrics(tmp_path):
    camp = tmp_path / 'c.yaml'
    camp.write_text(
        'name: engines\nscenarios: [station-keeping]\ncontrollers: [adaptive-backstepping]\n'
        'seeds: [1, 2]\nduration: 30\ntimeout_s: 120\n'
    )
    out, js = tmp_path / 'store', tmp_path / 'c.json'
    r = subprocess.run(
        [sys.executable, CAMPAIGN, str(camp), '--compare-engines', '--out', str(out),
         '--json', str(js), '--domain-base', '224', '--domain-span', '8', '--no-progress'],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(js.read_text())
    c = s['compare_engines']
    assert set(c) == {'headless', 'graph'} and s['failed'] == 0
    assert all(v['runs'] == 2 and v['runs_per_hour'] > 0 for v in c.values())
    ratio = c['headless']['runs_per_hour'] / c['graph']['runs_per_hour']
    assert abs(s['ratio_headless_to_graph'] - ratio) < 1e-12
    assert s['identical_metrics'] and s['metric_mismatches'] == [], s['metric_mismatches']
    assert 'runs per hour: headless' in r.stderr
    for eng in c:
        recs = [
            json.loads(p.read_text()) for p in (out / f'compare-{eng}' / 'records').glob('*.json')
        ]
        assert len(recs) == 2 and {x['engine'] for x in recs} == {eng}
        # metrics from 25 s: numbers, so equal metrics compare something
        assert all(x['report']['ne_mean_m'] is not None for x in recs)
        log = next((out / f'compare-{eng}' / 'runs').glob('*/launch.log')).read_text()
        assert ('(headless)' in log) == (eng == 'headless')
