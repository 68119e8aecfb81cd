#!/usr/bin/env python3
"""Memory soak: the one-process suite (scripts/launch.py, station keeping, --speed 0) in a child
process for --sim-hours, its RSS and CPU sampled from /proc against sim and wall time. Writes the
samples and the RSS growth after the first 10 sim-minutes (least-squares slope, KB per sim-hour)
to --json and a plot to --png.

    scripts/soak.py [--sim-hours H] [--json FILE] [--png FILE] [--period S] [--warmup-s S]
"""

import json
import os
import re
import subprocess
import sys
import threading
import time

import cli_common as cli
import numpy as np

ROOT = cli.ROOT
_T_RE = re.compile(r'^t=\s*([0-9.]+)s ')
_PAGE_KB = os.sysconf('SC_PAGE_SIZE') / 1024.0
_HZ = os.sysconf('SC_CLK_TCK')


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    ap.add_argument('--sim-hours', type=float, default=24.0, help='simulated hours (default 24)')
    cli.add_json(ap)
    ap.add_argument('--png', metavar='FILE', default=None, help='plot RSS and CPU here')
    ap.add_argument(
        '--domain-id',
        metavar='N',
        type=int,
        default=None,
        help='ROS_DOMAIN_ID of the run (default 200 + pid %% 30: apart from the tests)',
    )
    ap.add_argument(
        '--from-json',
        metavar='FILE',
        default=None,
        help='no run: the growth (and --json, --png) from the samples of an earlier --json',
    )
    ap.add_argument('--period', type=float, default=2.0, help='wall seconds between samples')
    ap.add_argument(
        '--warmup-s', type=float, default=600.0, help='sim seconds left out of the growth fit'
    )
    a = ap.parse_args(argv)
    if a.sim_hours <= 0:
        ap.error('--sim-hours must be > 0')
    return a


def read_rss_kb(pid: int) -> float:
    """VmRSS of `pid` in KB (/proc/PID/status)."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return float(line.split()[1])
    return float('nan')


def read_cpu_s(pid: int) -> float:
    """utime + stime of `pid` in seconds (/proc/PID/stat fields 14 and 15)."""
    with open(f'/proc/{pid}/stat') as f:
        rest = f.read().rsplit(')', 1)[1].split()
    return (int(rest[11]) + int(rest[12])) / _HZ


def growth_kb_per_sim_hour(sim_s, rss_kb, warmup_s: float, end_s: float = np.inf):
    """Least-squares slope of RSS over sim time in [warmup_s, end_s) (the samples at the end are
    the report and the shutdown), KB per sim-hour (None if fewer than 3 samples)."""
    t = np.asarray(sim_s, dtype=float)
    r = np.asarray(rss_kb, dtype=float)
    sel = (t >= warmup_s) & (t < end_s - 1.0)
    if np.sum(sel) < 3 or np.ptp(t[sel]) <= 0:
        return None
    slope = np.polyfit(t[sel], r[sel], 1)[0]  # KB per sim-second
    return float(slope * 3600.0)


def plot(path, samples, title):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    sim_h = [s['sim_s'] / 3600.0 for s in samples]
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(sim_h, [s['rss_kb'] / 1024.0 for s in samples])
    ax[0].set_ylabel('RSS (MB)')
    ax[0].set_title(title)
    ax[0].grid(True)
    cpu = [s['cpu_pct'] for s in samples]
    ax[1].plot(sim_h, cpu)
    ax[1].set_ylabel('CPU (% of one core)')
    ax[1].set_xlabel('sim time (h)')
    ax[1].grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _finish(a, res) -> int:
    g = res['rss_growth_kb_per_sim_hour']
    print(
        f'soak: {res["sim_end_s"]:.0f} sim-s in {res["wall_s"]:.0f} wall-s, '
        f'rc {res["returncode"]}; '
        f'RSS {res["rss_first_kb"]} -> {res["rss_last_kb"]} KB; growth after '
        f'{res["warmup_sim_s"]:g} sim-s: {g if g is None else round(g, 1)} KB per sim-hour'
    )
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=1)
    if a.png and res['samples']:
        plot(
            a.png,
            res['samples'],
            f'soak: one-process suite, growth {g if g is None else round(g)} KB/sim-h',
        )
    return 0 if res['returncode'] == 0 else 1


def main(argv=None) -> int:
    a = parse_args(argv)
    duration = a.sim_hours * 3600.0
    if a.from_json:
        with open(a.from_json) as f:
            res = json.load(f)
        smp = res['samples']
        res['warmup_sim_s'] = a.warmup_s
        res['rss_growth_kb_per_sim_hour'] = growth_kb_per_sim_hour(
            [s['sim_s'] for s in smp],
            [s['rss_kb'] for s in smp],
            a.warmup_s,
            res['sim_hours'] * 3600.0,
        )
        return _finish(a, res)
    cmd = [
        sys.executable,
        os.path.join(ROOT, 'scripts', 'launch.py'),
        '--scenario',
        'station-keeping',
        '--speed',
        '0',
        '--duration',
        f'{duration:g}',
    ]
    dom = a.domain_id if a.domain_id is not None else 200 + os.getpid() % 30
    cmd += ['--domain-id', str(dom)]
    child = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT
    )
    sim = {'t': 0.0}

    def reader():  # the status lines (one per sim second) carry the sim time
        for line in child.stdout:
            m = _T_RE.match(line)
            if m:
                sim['t'] = float(m.group(1))

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    samples = []
    w0 = time.monotonic()
    last = None
    try:
        while child.poll() is None:
            time.sleep(a.period)
            try:
                rss, cpu = read_rss_kb(child.pid), read_cpu_s(child.pid)
            except (OSError, IndexError, ValueError):
                break
            if rss != rss:  # exited (a zombie has no VmRSS)
                break
            w = time.monotonic() - w0
            pct = 100.0 * (cpu - last[1]) / (w - last[0]) if last and w > last[0] else 0.0
            last = (w, cpu)
            samples.append(dict(wall_s=w, sim_s=sim['t'], rss_kb=rss, cpu_s=cpu, cpu_pct=pct))
    except KeyboardInterrupt:
        child.terminate()
    rc = child.wait()
    th.join(timeout=5.0)
    g = growth_kb_per_sim_hour(
        [s['sim_s'] for s in samples], [s['rss_kb'] for s in samples], a.warmup_s, duration
    )
    res = dict(
        command=cmd[1:],
        sim_hours=a.sim_hours,
        returncode=rc,
        wall_s=time.monotonic() - w0,
        sim_end_s=sim['t'],
        warmup_sim_s=a.warmup_s,
        rss_growth_kb_per_sim_hour=g,
        rss_first_kb=samples[0]['rss_kb'] if samples else None,
        rss_last_kb=samples[-1]['rss_kb'] if samples else None,
        samples=samples,
    )
    return _finish(a, res)


if __name__ == '__main__':
    sys.exit(main())
