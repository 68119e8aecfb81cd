#!/usr/bin/env python3
"""Update latency of the operator console, measured in a real browser: sim state to the page.

The in-process suite (station keeping, field noise, speed 1: real time) runs with the console
node; headless Chromium loads the page, engages DP with its button and then clicks a new setpoint
on the plan view every 15 s (a square of 2 m sides), so the page redraws a moving vehicle. Each
state message carries ``t_wall``, the wall time (time.time()) at which the estimate that
triggered it reached the console node; the page records ``performance.timeOrigin +
performance.now()`` on receipt (``recv``) and when the frame showing it was painted
(``paint``: requestAnimationFrame). Same machine, same clock. The first 5 s are not counted.
Prints the percentiles; exit status 1 when the p95 of ``recv`` exceeds --target-ms.

    scripts/bench_console.py [--duration S] [--target-ms 150] [--json FILE] [--seed N]
"""

import json
import math
import os
import sys
import time

import cli_common as cli

from rov_bringup import console_browser as cb


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_duration(ap, 60.0, help='wall seconds measured after DP is engaged (default 60)')
    cli.add_seed(ap, 3)
    cli.add_json(ap)
    ap.add_argument('--target-ms', type=float, default=150.0, help='p95 target (default 150)')
    ap.add_argument('--screenshot', metavar='PNG', default=None, help='save the page at the end')
    a = ap.parse_args(argv)
    cli.check_duration(ap, a, allow_zero=False)
    return a


def _js(drv, expr):
    return drv.execute_script(f'return {expr};')


def main(argv=None) -> int:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    a = parse_args(argv)
    try:
        cb.ensure_chromium()
    except cb.BrowserUnavailable as err:
        print(f'bench_console: {err}', file=sys.stderr)
        return 2
    s = cb.ConsoleSuite(speed=1.0, seed=a.seed, own_domain=True)
    drv = None
    try:
        drv = cb.make_driver()
        drv.get(s.url)
        if not s.wait(lambda: _js(drv, '!!(rovConsole.state && rovConsole.state.est)'), 90.0):
            print('bench_console: the page got no state', file=sys.stderr)
            return 2
        s.wait(lambda: s.sim_time() > 2.0, 60.0)
        drv.find_element(By.ID, 'btn-dp-on').click()
        s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'dp', 30.0)
        time.sleep(5.0)
        drv.execute_script('rovConsole.resetStats();')
        sp0 = _js(drv, 'rovConsole.state.setpoint')
        corners = [(2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]
        canvas = drv.find_element(By.ID, 'plan')
        t0 = time.monotonic()
        sim0 = s.sim_time()
        load0 = os.getloadavg()[0]
        k = 0
        while time.monotonic() - t0 < a.duration:
            dn, de = corners[k % len(corners)]
            off = _js(drv, f'rovConsole.nedToOffset({sp0["n"] + dn}, {sp0["e"] + de})')
            ActionChains(drv).move_to_element_with_offset(
                canvas, int(round(off['dx'])), int(round(off['dy']))
            ).click().perform()
            k += 1
            time.sleep(min(15.0, max(0.0, a.duration - (time.monotonic() - t0))))
        wall = time.monotonic() - t0
        sim = s.sim_time() - sim0
        recv = sorted(_js(drv, 'rovConsole.lat.recv'))
        paint = sorted(_js(drv, 'rovConsole.lat.paint'))
        if a.screenshot:
            drv.save_screenshot(a.screenshot)
    finally:
        if drv is not None:
            drv.quit()
        s.close()

    def pct(v, p):
        return v[min(len(v) - 1, int(math.floor(p / 100.0 * len(v))))] if v else math.nan

    res = {
        'messages': len(recv),
        'wall_s': round(wall, 1),
        'sim_s': round(sim, 1),
        'rate_hz': round(len(recv) / wall, 1) if wall > 0 else None,
        'setpoints_clicked': k,
        'target_ms': a.target_ms,
        'cpus': os.cpu_count(),
        'load_1min_start': round(load0, 2),
        'load_1min_end': round(os.getloadavg()[0], 2),
    }
    for name, v in (('recv', recv), ('paint', paint)):
        for p in (50, 95, 99):
            res[f'{name}_p{p}_ms'] = round(pct(v, p), 1)
        res[f'{name}_max_ms'] = round(v[-1], 1) if v else None
    print(
        f'console latency, sim state -> page, {res["messages"]} state messages over '
        f'{res["wall_s"]} s wall ({res["sim_s"]} sim-s, {res["rate_hz"]} Hz), '
        f'{k} setpoints clicked; load average {res["load_1min_start"]} -> '
        f'{res["load_1min_end"]} on {res["cpus"]} CPUs:'
    )
    print(
        f'  receipt: p50 {res["recv_p50_ms"]} ms  p95 {res["recv_p95_ms"]} ms  '
        f'p99 {res["recv_p99_ms"]} ms  max {res["recv_max_ms"]} ms   (target p95 <= '
        f'{a.target_ms:g} ms: {"met" if res["recv_p95_ms"] <= a.target_ms else "NOT met"})'
    )
    print(
        f'  painted: p50 {res["paint_p50_ms"]} ms  p95 {res["paint_p95_ms"]} ms  '
        f'p99 {res["paint_p99_ms"]} ms  max {res["paint_max_ms"]} ms'
    )
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    return 0 if res['recv_p95_ms'] <= a.target_ms else 1


if __name__ == '__main__':
    sys.exit(main())
