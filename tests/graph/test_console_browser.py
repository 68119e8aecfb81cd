"""The operator console in a real browser: headless Chromium (Debian's chromium and
chromium-driver, installed by the session fixture when missing and allowed) loads the page
served by the suite's console node, switches DP on with the page's button, clicks a new
setpoint on the plan view, and the simulated vehicle (ground truth) goes there. The sim runs at
speed 1 (real time), as an operator sees it. Screenshots: docs/results/console.png (after the
move) and docs/results/console_engaged.png (just after the click). The page's own latency
statistics (state message wall time -> receipt in the page) are printed; the 150 ms target is
measured by scripts/bench_console.py, the test asserts a generous bound only.

Issue 27: the window is 1400 x 900 (console_browser.make_driver) and the setpoint form, the
numeric readout, the armed state, the mode and the plan view must be in it without scrolling;
the page is opened only after the suite has run for a while, so that its track, depth view and
event log must come from the server's history; the armed badge follows thrusters/enabled (the
page disarms and re-arms); the readout's numbers are the state's; the event log shows DP on, the
mode change, the rejected setpoint with its reason and the clicked one; no p95 in the first
second."""

import math
import os
import re
import time

import pytest

from rov_bringup import console_browser as cb

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

RESULTS = os.path.join(ROOT, 'docs', 'results')
MOVE_NE = (1.5, -1.0)  # the clicked setpoint, relative to where DP engaged (m)
TOLERANCE_M = 0.35  # ground truth within this of the clicked setpoint (N-E)
P95_VALUE = re.compile(r'p95 [0-9]')  # the readout's p95 figure (not 'p95 from 100 msgs')


@pytest.fixture(scope='session')
def browser_paths():
    try:
        return cb.ensure_chromium(allow_install=True)
    except cb.BrowserUnavailable as err:
        pytest.skip(f'no browser for the console test: {err}')


@pytest.fixture
def console_suite(browser_paths):
    yield from cb.suite_and_driver()


def _js(drv, expr):
    return drv.execute_script(f'return {expr};')


IN_VIEW = ('spform', 'btn-sp', 'sp-n', 'readout', 'armed', 'mode', 'plan', 'depth', 'alarms')


def _out_of_view(drv, ids=IN_VIEW):
    """The elements of ``ids`` not wholly inside the window (no scrolling), with their rects."""
    return drv.execute_script(
        """const out = {};
        for (const id of arguments[0]) {
          const r = document.getElementById(id).getBoundingClientRect();
          if (r.top < 0 || r.left < 0 || r.bottom > innerHeight || r.right > innerWidth
              || r.width === 0 || r.height === 0) out[id] = [r.left, r.top, r.right, r.bottom];
        }
        if (scrollY !== 0) out.scrollY = scrollY;
        return out;""",
        list(ids),
    )


def _events(drv):
    """The event log as the page shows it: [(kind, text)], oldest first."""
    items = drv.execute_script(
        """return [...document.querySelectorAll('#events li')].map(
             (li) => [li.dataset.kind, li.textContent]);"""
    )
    return list(reversed(items))


def _readout(drv, with_state=False):
    """{row id: (estimate, setpoint, error, unit)} as shown (and the state it shows)."""
    return drv.execute_script(
        """const o = {};
        document.querySelectorAll('#readout tbody tr').forEach((tr) => {
          const c = [...tr.cells].map((td) => td.textContent);
          o[tr.id.slice(3)] = c.slice(1);
        });
        return arguments[0] ? [o, rovConsole.rendered] : o;""",
        with_state,
    )


def _check_readout(drv):
    ro, st = _readout(drv, with_state=True)  # the DOM and the state it was drawn from
    assert set(ro) == {'n', 'e', 'd', 'yaw_deg', 'ne'}, ro
    for k, unit in (('n', 'm'), ('e', 'm'), ('d', 'm'), ('yaw_deg', 'deg')):
        est, sp, err, u = ro[k]
        assert u == unit, ro
        tol = 0.051 if unit == 'deg' else 0.0051  # the setpoint's rounding
        e_num, s_num = st['est'][k], st['setpoint'][k]
        if unit == 'deg':
            e_num, s_num = e_num % 360.0, s_num % 360.0
            d = (float(est) - e_num + 180.0) % 360.0 - 180.0
            assert abs(d) <= tol, (k, est, st['est'])
            assert abs((float(sp) - s_num + 180.0) % 360.0 - 180.0) <= tol, (k, sp)
            want = (float(est) - float(sp) + 180.0) % 360.0 - 180.0
            assert abs(float(err) - want) <= 0.11, (k, ro[k])
        else:
            assert abs(float(est) - e_num) <= tol, (k, est, st['est'])
            assert abs(float(sp) - s_num) <= tol, (k, sp, st['setpoint'])
            assert abs(float(err) - (float(est) - float(sp))) <= 0.011, (k, ro[k])
    assert ro['ne'][3] == 'm' and float(ro['ne'][2]) >= 0.0


def test_console_engages_dp_and_moves_the_vehicle_by_a_click(console_suite):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    s, drv = console_suite
    # the suite runs for a while before the page is opened: what it shows of that is history
    assert s.wait(lambda: s.sim_time() > 6.0 and s.truth() is not None, 90.0)
    t_open = s.sim_time()
    drv.get(s.url)
    assert drv.title == 'ROV DP console'
    assert not P95_VALUE.search(drv.find_element(By.ID, 'lat').text)  # not in the first second
    ok = s.wait(lambda: _js(drv, '!!(window.rovConsole.state && rovConsole.state.est)'), 90.0)
    assert ok, 'the page never got a state with an estimate'
    # before 100 samples the readout says 'p95 from 100 msgs (n)', never a p95 value
    assert not P95_VALUE.search(drv.find_element(By.ID, 'lat').text)
    assert _js(drv, 'rovConsole.state.mode') == 'off'
    assert _js(drv, 'rovConsole.hello.cage.radius_m') == 25.0
    assert _js(drv, 'innerWidth') == 1400, 'the window is not 1400 x 900'
    assert not _out_of_view(drv), _out_of_view(drv)
    assert _js(drv, "document.getElementById('net-panel').hidden")  # no forward DVL: no net

    # history from before the page was opened: the track and the events
    assert s.wait(lambda: _js(drv, 'rovConsole.historyRows') > 0, 10.0)
    first_t = _js(drv, 'rovConsole.samples[0][0]')
    assert first_t < t_open - 4.0, (first_t, t_open)
    ev = _events(drv)
    assert any(k == 'armed' and 'thrusters armed' in t for k, t in ev), ev
    assert any(k == 'mode' for k, _t in ev) and any(k == 'dp' and 'DP off' in t for k, t in ev)
    # a depth view is drawn (from that history)
    painted = drv.execute_script(
        """const c = document.getElementById('depth'), d = c.getContext('2d')
             .getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n;"""
    )
    assert painted > 500, painted

    # the armed state follows thrusters/enabled: disarm, then arm again, with the page's buttons
    armed = drv.find_element(By.ID, 'armed')
    assert armed.get_attribute('data-armed') == 'true' and armed.text == 'ARMED'
    drv.find_element(By.ID, 'btn-thr-off').click()
    assert s.wait(lambda: armed.get_attribute('data-armed') == 'false', 20.0)
    assert armed.text == 'DISARMED'
    assert s.wait(lambda: any('thrusters disarmed' in t for _k, t in _events(drv)), 10.0)
    drv.find_element(By.ID, 'btn-thr-on').click()
    assert s.wait(lambda: armed.get_attribute('data-armed') == 'true', 20.0)
    assert armed.text == 'ARMED'

    drv.find_element(By.ID, 'btn-dp-on').click()
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'dp', 30.0), 'DP did not engage'
    replies = _js(drv, 'rovConsole.replies')
    assert replies and replies[-1]['ok'], replies
    assert s.wait(lambda: _js(drv, '!!rovConsole.state.setpoint'), 10.0)
    time.sleep(0.5)
    _check_readout(drv)
    assert s.wait(lambda: any(k == 'dp' and 'DP on' in t for k, t in _events(drv)), 10.0)
    ev = _events(drv)
    assert any(k == 'mode' and 'off -> dp' in t for k, t in ev), ev
    assert any(k == 'command' and 'dp on' in t for k, t in ev), ev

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
    assert s.wait(lambda: any(k == 'rejected' and '360' in t for k, t in _events(drv)), 10.0), (
        _events(drv)
    )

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
    want = f'N {sp["n"]:.2f} m, E {sp["e"]:.2f} m'
    assert s.wait(lambda: any(k == 'setpoint' and want in t for k, t in _events(drv)), 10.0)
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
    _check_readout(drv)
    assert float(_readout(drv)['ne'][2]) < 0.5
    assert P95_VALUE.search(drv.find_element(By.ID, 'lat').text)  # enough samples by now
    assert not _out_of_view(drv), _out_of_view(drv)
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


# ------------------------------------------------------------------ flying (issue 26)
JOG_SPEED = 0.2  # the page's default jog speed (m/s)
#: the Fly panel and the right column (the panel must not push it out of the window)
FLY_IN_VIEW = IN_VIEW + ('fly', 'inpos', 'progress', 'gamepad', 'jog', 'bars', 'plot-ne')
LB, Y_BUTTON = 4, 3  # the browser's standard mapping: left shoulder (the deadman), Y (station)


@pytest.fixture
def fly_suite(browser_paths):
    yield from cb.suite_and_driver(probe=True)


def _reply_after(s, drv, n, timeout=20.0):
    assert s.wait(lambda: len(_js(drv, 'rovConsole.replies')) > n, timeout), 'no reply'
    return _js(drv, 'rovConsole.replies')[n]


def _n_replies(drv):
    return len(_js(drv, 'rovConsole.replies'))


def _click_ne(drv, n, e):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    off = _js(drv, f'rovConsole.nedToOffset({n}, {e})')
    ActionChains(drv).move_to_element_with_offset(
        drv.find_element(By.ID, 'plan'), int(round(off['dx'])), int(round(off['dy']))
    ).click().perform()


def _mode_button(drv, name):
    from selenium.webdriver.common.by import By

    attr = 'data-tool' if name in ('goto', 'path', 'survey') else 'data-mode'
    return drv.find_element(By.CSS_SELECTOR, f'button.mode[{attr}="{name}"]')


def _fake_gamepad(drv, axes, pressed):
    """navigator.getGamepads() returns one standard-mapping pad (headless Chromium has none)."""
    drv.execute_script(
        """const [axes, pressed] = arguments;
        const pad = {id: 'test pad (STANDARD GAMEPAD)', index: 0, connected: true,
          mapping: 'standard', axes: axes,
          buttons: [...Array(17).keys()].map((k) => ({pressed: pressed.includes(k),
                                                      value: pressed.includes(k) ? 1 : 0}))};
        navigator.getGamepads = () => [pad];
        window.dispatchEvent(new Event('gamepadconnected'));""",
        axes,
        pressed,
    )


def test_console_flies_modes_jog_gamepad_goto_path_survey(fly_suite):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    s, drv = fly_suite
    probe = s.probe
    assert s.wait(lambda: s.sim_time() > 3.0 and s.truth() is not None, 90.0)
    drv.get(s.url)
    assert s.wait(lambda: _js(drv, '!!(window.rovConsole.state && rovConsole.state.est)'), 90.0)
    assert _js(drv, 'rovConsole.hello.cage.inner_radius_m') == 23.0  # config/site.yaml
    assert not _out_of_view(drv, FLY_IN_VIEW), _out_of_view(drv, FLY_IN_VIEW)
    for name in ('off', 'manual', 'assisted', 'station', 'goto', 'path', 'survey'):
        assert _mode_button(drv, name).is_displayed(), name

    # assisted with auto-depth and auto-heading, by the page's buttons
    drv.find_element(By.ID, 'hold-depth').click()
    drv.find_element(By.ID, 'hold-heading').click()
    n = _n_replies(drv)
    _mode_button(drv, 'assisted').click()
    r = _reply_after(s, drv, n)
    assert r['ok'], r
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'assisted', 20.0)
    assert _js(drv, 'rovConsole.state.holds') == {'depth': True, 'heading': True}
    assert 'active' in _mode_button(drv, 'assisted').get_attribute('class')

    # keyboard jog: W held -> surge on dp/cmd_vel and the vehicle goes forward; released -> zero
    drv.execute_script('document.activeElement && document.activeElement.blur()')
    time.sleep(2.0)
    tr0 = s.truth()
    n_cv = len(probe.cmd_vel)
    ActionChains(drv).key_down('w').perform()
    assert s.wait(lambda: any(v[0] > 0.19 for _t, v in probe.cmd_vel[n_cv:]), 10.0), probe.cmd_vel[
        n_cv:
    ]
    t_down = time.monotonic()

    def forward():  # ground truth along the heading the jog started at (m)
        tr, psi = s.truth(), tr0[3]
        return (tr[0] - tr0[0]) * math.cos(psi) + (tr[1] - tr0[1]) * math.sin(psi)

    # held for at least 3 s wall and until the vehicle went 0.3 m forward (a loaded machine
    # runs the sim slower than real time)
    assert s.wait(lambda: forward() > 0.3 and time.monotonic() - t_down > 3.0, 60.0), forward()
    t_held = time.monotonic() - t_down
    ActionChains(drv).key_up('w').perform()
    t_up = time.monotonic()
    assert s.wait(lambda: probe.cmd_vel and probe.cmd_vel[-1][0] >= t_up - 0.05, 5.0)
    assert s.wait(lambda: probe.cmd_vel[-1][1] == [0.0] * 4, 5.0), probe.cmd_vel[-3:]
    held = [v for t, v in probe.cmd_vel[n_cv:] if t_down < t < t_up - 0.2]
    # sent again and again while held (10 Hz; a loose bound for a loaded machine's timers)
    assert len(held) >= 2 * (t_held - 0.5), (len(held), t_held)
    assert all(v == pytest.approx([JOG_SPEED, 0, 0, 0]) for v in held), held[:3]
    fwd = forward()
    time.sleep(1.0)
    n_after = len(probe.cmd_vel)
    time.sleep(1.0)
    assert all(v == [0.0] * 4 for _t, v in probe.cmd_vel[n_after:])  # stopped: nothing else
    # the deadman: a key held when the page loses focus -> zero at once
    ActionChains(drv).key_down('d').perform()
    assert s.wait(lambda: probe.cmd_vel[-1][1][1] > 0.19, 5.0), probe.cmd_vel[-3:]
    drv.execute_script("window.dispatchEvent(new Event('blur'))")
    assert s.wait(lambda: probe.cmd_vel[-1][1] == [0.0] * 4, 5.0), probe.cmd_vel[-3:]
    ActionChains(drv).key_up('d').perform()
    print(f'\njog: W held {t_held:.1f} s wall at {JOG_SPEED} m/s (assisted): {fwd:.2f} m forward')

    # the gamepad (the Gamepad API, standard mapping) -> sensor_msgs/Joy in the joy node layout
    n_joy = len(probe.joy)
    _fake_gamepad(drv, [0.0, -0.5, 0.0, 0.0], [LB])  # left stick half up, deadman held
    assert s.wait(lambda: len(probe.joy) > n_joy + 5, 10.0), 'no joy from the page'
    _t, axes, buttons = probe.joy[-1]
    assert axes[1] == pytest.approx(0.5) and buttons[9] == 1 and sum(buttons) == 1, (axes, buttons)
    assert 'test pad' in drv.find_element(By.ID, 'gamepad').text
    _fake_gamepad(drv, [0.0, 0.0, 0.0, 0.0], [Y_BUTTON])  # Y: station (joy.yaml)
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'dp', 20.0), 'Y did not hold'
    drv.execute_script('navigator.getGamepads = () => []')
    assert s.wait(lambda: probe.joy[-1][1] == [0.0] * 6, 5.0)  # released when it is gone
    assert 'active' in _mode_button(drv, 'station').get_attribute('class')

    # station: the in-position light comes on
    assert s.wait(lambda: _js(drv, 'rovConsole.state.in_position') is True, 120.0), (
        'never in position'
    )
    assert s.wait(lambda: drv.find_element(By.ID, 'inpos').get_attribute('data-on') == 'true', 5.0)
    assert drv.find_element(By.ID, 'inpos').text == 'IN POSITION'

    # click-to-go at a speed
    _mode_button(drv, 'goto').click()
    speed = drv.find_element(By.ID, 'fly-speed')
    speed.clear()
    speed.send_keys('0.3')
    drv.execute_script('document.activeElement.blur()')
    est = _js(drv, 'rovConsole.state.est')
    goal = (round(est['n'] + 1.0, 1), round(est['e'] + 0.5, 1))
    n = _n_replies(drv)
    _click_ne(drv, *goal)
    r = _reply_after(s, drv, n)
    assert r['ok'] and r['message'] == 'goto accepted', r
    assert r['cmd'].startswith('goto ') and 'at 0.3 m/s' in r['cmd'], r
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'goto', 10.0)
    assert s.wait(lambda: (_js(drv, 'rovConsole.state.plan') or {}).get('kind') == 'goto', 10.0)
    assert s.wait(lambda: 'leg 1/1' in drv.find_element(By.ID, 'progress').text, 10.0)
    assert s.wait(lambda: _js(drv, 'rovConsole.state.in_position') is False, 10.0)
    # a goal outside the cage (beyond radius - margin): refused with the controller's reason
    drv.find_element(By.ID, 'btn-zoom-cage').click()
    n = _n_replies(drv)
    _click_ne(drv, 24.0, 0.0)
    r = _reply_after(s, drv, n)
    assert not r['ok'] and r['message'].startswith('goto refused: '), r
    assert 'cage' in r['message'] and 'beyond 23 m' in r['message'], r
    assert 'goto refused' in drv.find_element(By.ID, 'reply').text
    assert s.wait(lambda: any(k == 'log' and 'goto refused' in t for k, t in _events(drv)), 10.0)

    # a drawn path: three clicked waypoints, sent as nav_msgs/Path
    for _k in range(6):
        drv.find_element(By.ID, 'btn-zoom-in').click()
    _mode_button(drv, 'path').click()
    est = _js(drv, 'rovConsole.state.est')
    wps = [(est['n'] + 1.5, est['e']), (est['n'] + 1.5, est['e'] + 1.5), (est['n'], est['e'] + 1.5)]
    for wp in wps:
        _click_ne(drv, *wp)
    assert _js(drv, 'rovConsole.draft.length') == 3
    n = _n_replies(drv)
    drv.find_element(By.ID, 'btn-plan-send').click()
    r = _reply_after(s, drv, n)
    assert r['ok'] and r['message'] == 'path accepted', r
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'path', 10.0)
    assert s.wait(
        lambda: len((_js(drv, 'rovConsole.state.plan') or {}).get('waypoints', [])) == 3, 10.0
    )
    st = _js(drv, 'rovConsole.state')
    for got, want in zip(st['plan']['waypoints'], wps):
        assert math.hypot(got[0] - want[0], got[1] - want[1]) < 0.1, (got, want)
    assert s.wait(lambda: _js(drv, '!!rovConsole.state.progress'), 10.0)
    p = _js(drv, 'rovConsole.state.progress')
    assert p['legs'] == 3 and p['time_to_go_s'] > 0, p
    assert 'leg ' in drv.find_element(By.ID, 'progress').text
    assert 'active' in _mode_button(drv, 'path').get_attribute('class')

    # a survey rectangle: dragged on the plan view, sent with the spacing, depth and speed
    _mode_button(drv, 'survey').click()
    est = _js(drv, 'rovConsole.state.est')
    a = _js(drv, f'rovConsole.nedToOffset({est["n"] - 1.0}, {est["e"] - 1.0})')
    b = _js(drv, f'rovConsole.nedToOffset({est["n"] + 2.0}, {est["e"] + 1.3})')
    canvas = drv.find_element(By.ID, 'plan')
    ActionChains(drv).move_to_element_with_offset(
        canvas, int(round(a['dx'])), int(round(a['dy']))
    ).click_and_hold().move_by_offset(
        int(round(b['dx'] - a['dx'])), int(round(b['dy'] - a['dy']))
    ).release().perform()
    sv = _js(drv, 'rovConsole.survey')
    assert sv and sv['line_heading_deg'] == 0, sv
    assert sv['length_m'] == pytest.approx(3.0, abs=0.1) and sv['width_m'] == pytest.approx(
        2.3, abs=0.1
    )
    n = _n_replies(drv)
    drv.find_element(By.ID, 'btn-plan-send').click()
    r = _reply_after(s, drv, n)
    assert r['ok'] and r['cmd'].startswith('survey lawnmower'), r
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'survey', 10.0)
    assert s.wait(lambda: _js(drv, '!!rovConsole.state.plan'), 10.0)
    plan = _js(drv, 'rovConsole.state.plan')
    assert plan['kind'] == 'survey' and len(plan['waypoints']) == 6, plan  # 3 lines, 1 m apart
    # the page's preview is the controller's lawnmower
    preview = _js(drv, f'rovConsole.lawnmower(rovConsole.lastSurvey, 1, {plan["waypoints"][0][2]})')
    assert len(preview) == 6
    for got, want in zip(plan['waypoints'], preview):
        assert got == pytest.approx(want, abs=1e-6), (plan['waypoints'], preview)
    time.sleep(1.0)
    os.makedirs(RESULTS, exist_ok=True)
    assert not _out_of_view(drv, FLY_IN_VIEW), _out_of_view(drv, FLY_IN_VIEW)
    drv.save_screenshot(os.path.join(RESULTS, 'console_fly.png'))

    # off: zero thrust
    n = _n_replies(drv)
    _mode_button(drv, 'off').click()
    assert _reply_after(s, drv, n)['ok']
    assert s.wait(lambda: _js(drv, 'rovConsole.state.mode') == 'off', 10.0)
