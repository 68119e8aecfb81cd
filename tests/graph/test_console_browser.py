"""The operator console in a real browser: headless Chromium (Debian's chromium and
chromium-driver, installed by the session fixture when missing and allowed) loads the page
served by the suite's console node, switches DP on with the page's button, clicks a new
setpoint on the plan view, and the simulated vehicle (ground truth) goes there. The sim runs at
speed 1 (real time), as an operator sees it. Screenshots: docs/results/console.png (after the
move) and docs/results/console_engaged.png (just after the click). The page's own latency
statistics (state message wall time -> receipt in the page) are printed; the 150 ms target is
measured by scripts/bench_console.py, the test asserts a generous bound only."""

import math
import os
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))
import console_browser as cb  # noqa: E402

RESULTS = os.path.join(ROOT, 'docs', 'results')
MOVE_NE = (1.5, -1.0)  # the clicked setpoint, relative to where DP engaged (m)
TOLERANCE_M = 0.35  # ground truth within this of the clicked setpoint (N-E)


@pytest.fixture(scope='session')
def browser_paths():
    try:
        return cb.ensure_chromium(allow_install=True)
    except cb.BrowserUnavailable as err:
        pytest.skip(f'no browser for the console test: {err}')


@pytest.fixture
def console_suite(browser_paths):
    s = cb.ConsoleSuite(speed=1.0)
    drv = None
    try:
        drv = cb.make_driver()
        yield s, drv
    finally:
        if drv is not None:
            drv.quit()
        s.close()


def _js(drv, expr):
    return drv.execute_script(f'return {expr};')


def test_console_engages_dp_and_moves_the_vehicle_by_a_click(console_suite):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    s, drv = console_suite
    drv.get(s.url)
    assert drv.title == 'ROV DP console'
    ok = s.wait(lambda: _js(drv, '!!(window.rovConsole.state && rovConsole.state.est)'), 90.0)
    assert ok, 'the page never got a state with an estimate'
    # the EKF is up and the page shows DP off
    assert s.wait(lambda: s.sim_time() > 2.0 and s.truth() is not None, 60.0)
    assert _js(drv, 'rovConsole.state.mode') == 'off'
    assert _js(drv, 'rovConsole.hello.cage.radius_m') == 25.0

    drv.find_element(By.ID, 'btn-dp-on').click()
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'dp', 30.0), 'DP did not engage'
    replies = _js(drv, 'rovConsole.replies')
    assert replies and replies[-1]['ok'], replies

    # a refused setpoint typed into the form: the controller's own reason comes back
    n_replies = len(replies)
    yaw = drv.find_element(By.ID, 'sp-yaw')
    yaw.click()  # focus: the page stops refreshing the form
    yaw.send_keys(Keys.CONTROL, 'a')
    yaw.send_keys('1000')
    assert yaw.get_attribute('value') == '1000'
    drv.find_element(By.ID, 'btn-sp').click()
    assert s.wait(lambda: len(_js(drv, 'rovConsole.replies')) > n_replies, 20.0)
    r = _js(drv, 'rovConsole.replies')[-1]
    assert not r['ok'] and r['message'].startswith('setpoint rejected: ') and '360' in r['message']
    assert 'setpoint rejected' in drv.find_element(By.ID, 'reply').text

    # click the new setpoint on the plan view
    sp0 = _js(drv, 'rovConsole.state.setpoint')
    target = (sp0['n'] + MOVE_NE[0], sp0['e'] + MOVE_NE[1])
    off = _js(drv, f'rovConsole.nedToOffset({target[0]}, {target[1]})')
    canvas = drv.find_element(By.ID, 'plan')
    n_replies = len(_js(drv, 'rovConsole.replies'))
    ActionChains(drv).move_to_element_with_offset(
        canvas, int(round(off['dx'])), int(round(off['dy']))
    ).click().perform()
    assert s.wait(lambda: len(_js(drv, 'rovConsole.replies')) > n_replies, 20.0)
    r = _js(drv, 'rovConsole.replies')[-1]
    assert r['ok'] and r['message'] == 'setpoint accepted', r
    assert s.wait(lambda: abs(_js(drv, 'rovConsole.state.setpoint.n') - target[0]) < 0.1, 20.0), (
        'the controller did not take the clicked setpoint'
    )
    sp = _js(drv, 'rovConsole.state.setpoint')
    assert math.hypot(sp['n'] - target[0], sp['e'] - target[1]) < 0.1, (sp, target)
    assert sp['d'] == pytest.approx(sp0['d'], abs=0.01)
    os.makedirs(RESULTS, exist_ok=True)
    time.sleep(1.5)
    drv.save_screenshot(os.path.join(RESULTS, 'console_engaged.png'))

    # the simulated vehicle goes there and stays
    def arrived():
        tr = s.truth()
        return tr is not None and math.hypot(tr[0] - sp['n'], tr[1] - sp['e']) < TOLERANCE_M

    t0 = s.sim_time()
    assert s.wait(arrived, 120.0, 0.2), f'truth {s.truth()} never reached {sp}'
    t_arrive = s.sim_time() - t0
    s.wait(lambda: s.sim_time() > t0 + t_arrive + 3.0, 30.0)
    tr = s.truth()
    err = math.hypot(tr[0] - sp['n'], tr[1] - sp['e'])
    assert err < TOLERANCE_M, f'left the setpoint again: {err:.2f} m'
    drv.save_screenshot(os.path.join(RESULTS, 'console.png'))

    st = _js(drv, 'rovConsole.stats()')
    print(
        f'\nconsole: arrived {t_arrive:.1f} sim-s after the click, N-E error {err:.3f} m; '
        f'latency state->page p50 {st["recv_p50"]:.1f} ms p95 {st["recv_p95"]:.1f} ms '
        f'max {st["recv_max"]:.1f} ms over {st["n"]} messages; to paint p95 '
        f'{st["paint_p95"]:.1f} ms'
    )
    assert st['n'] > 100
    assert st['recv_p95'] < 1000.0, st
    alarms = _js(drv, 'rovConsole.state.alarms')
    assert not [a for a in alarms if a['level'] == 'error'], alarms
