"""docs/interfaces.md is generated from the nodes: it must match what the nodes declare now."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_interfaces_doc_is_current():
    r = subprocess.run(
        [sys.executable, os.path.join(ROOT, 'scripts', 'gen_interfaces.py'), '--check'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, (
        'docs/interfaces.md is stale: run scripts/gen_interfaces.py\n' + r.stderr[-2000:]
    )
