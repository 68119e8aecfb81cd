"""docs/interfaces.md is generated from the nodes: it must match what the nodes declare now."""

import os
import subprocess
import sys

from rov_bringup import runs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_interfaces_doc_is_current():
    # its own domain: the generator asks the graph what each node publishes, so a node of the
    # same name left in the session's domain (a failed test's) would be counted in
    with runs.DomainLock() as lock:
        r = subprocess.run(
            [sys.executable, os.path.join(ROOT, 'scripts', 'gen_interfaces.py'), '--check'],
            capture_output=True,
            text=True,
            timeout=120,
            env=runs.domain_env(lock.domain),
        )
    assert r.returncode == 0, (
        'docs/interfaces.md is stale: run scripts/gen_interfaces.py\n' + r.stderr[-2000:]
    )
