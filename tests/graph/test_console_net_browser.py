"""The console's net panel in headless Chromium (issue 28): the one-process suite with the forward
DVL on (the sim's dvl_forward, the vehicle 2.5 m inside the net facing it) and the coverage node
as the launcher starts it; the page shows the lock light, the net distance, the coverage
fraction and the coverage map, the map's cells the same as the server's last net/coverage, the
page's main state still without scrolling. Screenshot: docs/results/console_net.png."""

import os
import re

import numpy as np
import pytest

from rov_bringup import console_browser as cb

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHOT = os.path.join(ROOT, 'docs', 'results', 'console_net.png')
IN_VIEW = ('spform', 'readout', 'armed', 'mode', 'plan', 'depth', 'alarms', 'net-panel', 'coverage')


@pytest.fixture(scope='module')
def net_console():
    try:
        cb.ensure_chromium(allow_install=True)
    except cb.BrowserUnavailable as err:
        pytest.skip(f'no browser for the console test: {err}')
    yield from cb.suite_and_driver(
        sim_params=dict(dvl_forward=True, initial_pose=[22.5, 0.0, 5.0, 0.0]),
        coverage_params=dict(azimuth_deg=[-30.0, 30.0], depth_m=[0.0, 10.0]),
    )


def _js(drv, expr):
    return drv.execute_script(f'return {expr};')


def test_console_net_panel(net_console):
    s, drv = net_console
    net = s.console.net
    ok = lambda: net.map is not None and (net.fraction or 0.0) > 0.0 and net.locked  # noqa: E731
    assert s.wait(lambda: ok() and s.sim_time() > 8.0, 90.0)
    drv.get(s.url)
    assert s.wait(
        lambda: _js(
            drv, '!!(rovConsole.coverage && rovConsole.rendered && rovConsole.rendered.net)'
        ),
        60.0,
    )
    assert not _js(drv, "document.getElementById('net-panel').hidden")
    out = drv.execute_script(
        """const out = {};
        for (const id of arguments[0]) {
          const r = document.getElementById(id).getBoundingClientRect();
          if (r.top < 0 || r.left < 0 || r.bottom > innerHeight || r.right > innerWidth
              || r.width === 0 || r.height === 0) out[id] = [r.left, r.top, r.right, r.bottom];
        }
        if (scrollY !== 0) out.scrollY = scrollY;
        return out;""",
        list(IN_VIEW),
    )
    assert not out, out
    # the lock light and the distance from the vehicle's body origin to the net
    assert s.wait(
        lambda: _js(drv, "document.getElementById('net-lock').dataset.on") == 'true', 20.0
    )
    assert _js(drv, "document.getElementById('net-lock').textContent") == 'locked'
    text, shown = drv.execute_script(  # in one go: the text and the state it was drawn from
        "return [document.getElementById('net-dist').textContent, rovConsole.rendered.net];"
    )
    m = re.match(r'd (\d+\.\d\d) m, ([+-]\d+\.\d)\u00b0', text)
    assert m, text
    core = s.suite.nodes['sim'].core  # the truth: the sim's net, deformed by its current
    d_true = core.net.net.distance(core.plant.eta[:3], core.net.current_ne(core.plant, core._six))
    assert abs(float(m.group(1)) - d_true) < 0.3, (text, d_true)
    assert abs(float(m.group(2))) < 15.0, text
    assert m.group(1) == f'{shown["distance_m"]:.2f}'
    # the map: the page's cells are the server's newest map, cell for cell (maps come at 1 Hz
    # on the suite's thread: the server's map and the page's are each read in one go, and
    # compared when both carry the same sequence number: a map that lands between the two
    # reads makes one try unequal, the next one compares again)
    got = []

    def same_map():
        seq = net.seq
        cov = None if net.covered is None else np.array(net.covered, dtype=bool)
        if net.seq != seq or cov is None:
            return False
        pseq, cells, w, h = drv.execute_script(
            'const c = rovConsole.coverage; return [c.seq, Array.from(c.cells), c.width, c.height];'
        )
        if pseq != seq:
            return False
        got[:] = [cov, np.array(cells, dtype=bool), w, h]
        return cov.shape == (w, h) and np.array_equal(got[1].reshape(h, w).T, cov)

    assert s.wait(same_map, 10.0), ('the page never showed the server map', got[2:])
    cov, page, w, h = got
    assert (w, h) == cov.shape == (105, 40)  # 60 deg x 10 m in 0.25 m cells
    assert np.array_equal(page.reshape(h, w).T, cov) and page.sum() > 0
    frac = _js(drv, "document.getElementById('net-frac').textContent")
    assert re.fullmatch(r'coverage \d+\.\d %', frac), frac
    # painted: seen cells in green on the canvas
    green = drv.execute_script(
        """const c = document.getElementById('coverage'), d = c.getContext('2d')
             .getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i + 1] > 150 && d[i] < 100) n++;
        return n;"""
    )
    assert green > 0 and _js(drv, 'rovConsole.coverageDrawn') > 0
    os.makedirs(os.path.dirname(SHOT), exist_ok=True)
    drv.save_screenshot(SHOT)
