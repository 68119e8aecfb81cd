#!/usr/bin/env python3
"""Memory soak: the one-process suite (scripts/launch.py, station keeping, --speed 0) in a child
process for --sim-hours, its RSS and CPU sampled from /proc against sim and wall time. Writes the
samples and the RSS growth after the first 10 sim-minutes (least-squares slope, KB per sim-hour)
to --json and a plot to --png.

``--bridge-wall-hours H`` soaks the suite of a real vehicle instead: the fake ROV
(rov_bringup.fake_rov, own ports and pty) behind ``launch.py --vehicle bridge`` for H hours of
wall time, thrusters armed and DP engaged (bridgectl arm, rovctl dp on); the growth is then per
wall-hour after the first 10 wall-minutes. ``--json`` is rewritten every minute, so an
interrupted soak keeps its samples (``--from-json`` refits them).

    scripts/soak.py [--sim-hours H | --bridge-wall-hours H] [--json FILE] [--png FILE]
                    [--period S] [--warmup-s S]
"""

import json
import os
import re
import subprocess
import sys
import threading
import time

import cli_common as cli

from rov_bringup import runs
from rov_bringup.results import growth_kb_per_sim_hour, read_cpu_s, read_rss_kb

ROOT = cli.ROOT
_T_RE = re.compile(r'^t=\s*([0-9.]+)s ')


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    ap.add_argument('--sim-hours', type=float, default=24.0, help='simulated hours (default 24)')
    ap.add_argument(
        '--bridge-wall-hours',
        metavar='H',
        type=float,
        default=None,
        help='soak the bridge suite on the fake ROV for H wall hours instead',
    )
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
    if a.bridge_wall_hours is not None and a.bridge_wall_hours <= 0:
        ap.error('--bridge-wall-hours must be > 0')
    return a


def plot(path, samples, title, xlabel='sim time (h)'):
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
    ax[1].set_xlabel(xlabel)
    ax[1].grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _finish(a, res, final: bool = True) -> int:
    g = res['rss_growth_kb_per_sim_hour']
    unit = 'wall' if res.get('mode') == 'bridge' else 'sim'
    if final:
        print(
            f'soak ({res.get("mode", "sim")}): {res["sim_end_s"]:.0f} {unit}-s in '
            f'{res["wall_s"]:.0f} wall-s, rc {res["returncode"]}; '
            f'RSS {res["rss_first_kb"]} -> {res["rss_last_kb"]} KB; growth after '
            f'{res["warmup_sim_s"]:g} {unit}-s: {g if g is None else round(g, 1)} KB per '
            f'{unit}-hour',
            flush=True,
        )
    if a.json:
        tmp = a.json + '.tmp'
        with open(tmp, 'w') as f:
            json.dump(res, f, indent=1)
        os.replace(tmp, a.json)
    if final and a.png and res['samples']:
        what = 'bridge suite on the fake ROV' if unit == 'wall' else 'one-process suite'
        plot(
            a.png,
            res['samples'],
            f'soak: {what}, growth {g if g is None else round(g)} KB/{unit}-h',
            xlabel=f'{unit} time (h)',
        )
    return 0 if res['returncode'] in (0, None) else 1


def _bridge_config(tmpdir: str, port_base: int) -> str:
    """bridge_fake.yaml with the soak's own ports and pty link (no clash with tests)."""
    import yaml

    src = os.path.join(ROOT, 'ros2_ws', 'src', 'rov_bridge', 'config', 'bridge_fake.yaml')
    with open(src) as f:
        doc = yaml.safe_load(f)
    p = doc['/**/bridge']['ros__parameters']
    p['thrusters']['transport'] = os.path.join(tmpdir, 'thrusters')
    p['dvl']['transport'] = f'tcp://127.0.0.1:{port_base}'
    for k in ('usbl', 'compass', 'depth'):
        p[k]['transport'] = f'udp://127.0.0.1:{port_base + 1}'
    out = os.path.join(tmpdir, 'bridge_soak.yaml')
    with open(out, 'w') as f:
        yaml.safe_dump(doc, f)
    return out


def _start_bridge_soak(a, spec, tmpdir):
    """fake ROV + the bridge suite; arm and engage DP. -> (suite runs.Launch, [helper Popen])"""
    port = 17200 + os.getpid() % 500 * 2
    cfg = _bridge_config(tmpdir, port)
    py = sys.executable
    fake = subprocess.Popen(
        [py, '-m', 'rov_bringup.fake_rov', '--dvl-port', str(port), '--nmea-udp',
         f'127.0.0.1:{port + 1}', '--thruster-link', os.path.join(tmpdir, 'thrusters')],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    time.sleep(2.0)
    spec.args = ['--vehicle', 'bridge', '--bridge-config', cfg,
                 '--duration', f'{a.bridge_wall_hours * 3600.0:g}']  # fmt: skip
    child = runs.start(spec, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    env = runs.domain_env(child.domain)
    for argv in (['-m', 'rov_bringup.bridgectl', 'arm'], ['-m', 'rov_bringup.rovctl', 'dp', 'on']):
        for _ in range(20):  # the suite needs a few seconds to come up
            time.sleep(2.0)
            r = subprocess.run([py] + argv, env=env, capture_output=True, text=True, timeout=60)
            if r.returncode == 0:
                print(f'soak: {" ".join(argv[1:])}: {r.stdout.strip()[:200]}', flush=True)
                break
        else:
            print(f'soak: {" ".join(argv[1:])} failed: {r.stdout} {r.stderr}', flush=True)
    return child, [fake]


def main(argv=None) -> int:
    a = parse_args(argv)
    bridge = a.bridge_wall_hours is not None
    duration = (a.bridge_wall_hours if bridge else a.sim_hours) * 3600.0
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
    # --domain-id, else a free one of 200..229 (apart from the tests)
    spec = runs.RunSpec(domain=a.domain_id, domain_base=200, domain_span=30, cwd=ROOT)
    helpers = []
    import tempfile

    tmpdir = tempfile.mkdtemp(prefix='rov_soak_')
    if bridge:
        launch, helpers = _start_bridge_soak(a, spec, tmpdir)
    else:
        spec.args = ['--scenario', 'station-keeping', '--speed', '0', '--duration', f'{duration:g}']
        launch = runs.start(spec, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    child, cmd = launch.proc, launch.cmd
    sim = {'t': 0.0}

    def reader():  # the status lines (one per sim second) carry the sim time
        for line in child.stdout:
            m = _T_RE.match(line)
            if m and not bridge:
                sim['t'] = float(m.group(1))

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    samples = []
    w0 = time.monotonic()
    last = None
    res = dict(
        command=cmd[1:],
        mode='bridge' if bridge else 'sim',
        time_axis='wall seconds' if bridge else 'sim seconds',
        sim_hours=duration / 3600.0,
        returncode=None,
        warmup_sim_s=a.warmup_s,
        samples=samples,
    )

    def update(rc=None):
        res.update(
            returncode=rc,
            wall_s=time.monotonic() - w0,
            sim_end_s=samples[-1]['sim_s'] if samples else 0.0,
            rss_growth_kb_per_sim_hour=growth_kb_per_sim_hour(
                [s['sim_s'] for s in samples], [s['rss_kb'] for s in samples], a.warmup_s, duration
            ),
            rss_first_kb=samples[0]['rss_kb'] if samples else None,
            rss_last_kb=samples[-1]['rss_kb'] if samples else None,
        )

    next_save = 60.0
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
            t = w if bridge else sim['t']
            samples.append(dict(wall_s=w, sim_s=t, rss_kb=rss, cpu_s=cpu, cpu_pct=pct))
            if w >= next_save:
                next_save = w + 60.0
                update()
                _finish(a, res, final=False)
    except KeyboardInterrupt:
        child.terminate()
    rc = child.wait()
    for h in helpers:
        h.terminate()
        try:
            h.wait(timeout=10)
        except subprocess.TimeoutExpired:
            h.kill()
    th.join(timeout=5.0)
    launch.close()
    update(rc)
    return _finish(a, res)


if __name__ == '__main__':
    sys.exit(main())
