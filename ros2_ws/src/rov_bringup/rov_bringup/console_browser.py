"""Headless Chromium on the operator console, shared by the browser test
(tests/graph/test_console_browser.py) and the latency bench (scripts/bench_console.py).

* :func:`ensure_chromium` finds Debian's ``chromium`` and ``chromium-driver`` (/usr/bin) and,
  when they are missing and we may (root, apt-get present, not ``ROV_NO_BROWSER_INSTALL=1``),
  installs them with apt-get; -> (chromium, chromedriver) or raises BrowserUnavailable.
* :func:`make_driver` starts a headless selenium Chrome session on them.
* :class:`ConsoleSuite` is the in-process simulated suite plus the console node, spun on a
  background thread (the only thread that touches rclpy) so that selenium can block the caller.
"""

import os
import shutil
import subprocess
import threading
import time

CHROMIUM = '/usr/bin/chromium'
CHROMEDRIVER = '/usr/bin/chromedriver'


class BrowserUnavailable(RuntimeError):
    pass


def ensure_chromium(allow_install: bool = True, timeout_s: float = 900.0):
    if os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK):
        return CHROMIUM, CHROMEDRIVER
    why = []
    if not allow_install or os.environ.get('ROV_NO_BROWSER_INSTALL') == '1':
        why.append('installing is disabled (ROV_NO_BROWSER_INSTALL=1)')
    if os.geteuid() != 0:
        why.append('not root (apt-get install -y chromium chromium-driver needs root)')
    if shutil.which('apt-get') is None:
        why.append('no apt-get on this machine')
    if why:
        raise BrowserUnavailable(f'no {CHROMIUM} / {CHROMEDRIVER} and ' + '; '.join(why))
    env = dict(os.environ, DEBIAN_FRONTEND='noninteractive')
    for cmd in (
        ['apt-get', 'update', '-q'],
        [
            'apt-get',
            'install',
            '-y',
            '-q',
            '--no-install-recommends',
            'chromium',
            'chromium-driver',
        ],
    ):
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s)
        if r.returncode != 0:
            raise BrowserUnavailable(f'{" ".join(cmd)} failed: {r.stderr.strip()[-500:]}')
    if not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)):
        raise BrowserUnavailable(f'apt-get ran but {CHROMIUM} / {CHROMEDRIVER} are missing')
    return CHROMIUM, CHROMEDRIVER


def make_driver(width: int = 1400, height: int = 900):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    chromium, chromedriver = ensure_chromium()
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in (
        '--headless=new',
        '--no-sandbox',
        '--disable-gpu',
        '--disable-dev-shm-usage',
        '--disable-extensions',
        f'--window-size={width},{height}',
        '--hide-scrollbars',
    ):
        opts.add_argument(arg)
    drv = webdriver.Chrome(service=Service(executable_path=chromedriver), options=opts)
    drv.set_page_load_timeout(60)
    drv.set_script_timeout(30)
    return drv


def make_probe():
    """A node that records what the page's pilot streams put on the graph: ``cmd_vel`` [(wall t,
    [u, v, w, r])] from dp/cmd_vel and ``joy`` [(wall t, axes, buttons)] from joy (the topics a
    ros2 user echoes; the controller subscribes to the same); wall t: time.monotonic()."""
    from geometry_msgs.msg import TwistStamped
    from rclpy.node import Node
    from sensor_msgs.msg import Joy

    from rov_msgs_py import contract as c
    from rov_msgs_py import convert as cv

    node = Node('console_probe', namespace=c.DEFAULT_NAMESPACE)
    node.cmd_vel, node.joy = [], []

    now = time.monotonic

    def on_cmd_vel(m):
        node.cmd_vel.append((now(), [float(x) for x in cv.cmd_vel_from_msg(m)]))

    def on_joy(m):
        node.joy.append((now(), list(m.axes), list(m.buttons)))

    node.create_subscription(TwistStamped, c.TOPIC_CMD_VEL, on_cmd_vel, c.QOS_PILOT)
    node.create_subscription(Joy, c.TOPIC_JOY, on_joy, c.QOS_PILOT)
    return node


class ConsoleSuite:
    """The one-process station-keeping suite (no operator: nobody engages DP but the page) with
    the console node on port 0, spun by a background thread; ``probe=True`` adds
    :func:`make_probe`'s node (``self.probe``); ``own_domain=True`` first claims a free ROS
    domain for this process (``runs.claim_domain``: a benchmark's graph must not share its
    /clock with another run on this host; the tests run in their session's domain);
    ``sim_params``: more sim parameters (e.g. ``dvl_forward``: the net, with the coverage node
    as the launcher starts it, ``coverage_params`` its parameters)."""

    def __init__(
        self,
        speed: float = 1.0,
        seed: int = 3,
        noise: str = 'field',
        probe=False,
        own_domain=False,
        sim_params=None,
        coverage_params=None,
        **console,
    ):
        from rov_bringup import live, mission, runs, suite

        if own_domain:
            self.domain = runs.claim_domain()

        sc = mission.get_scenario('station-keeping')
        self.suite = suite.InProcessSuite(
            sc,
            suite.scenario_overrides(
                sc, noise=noise, seed=seed, speed=speed, extra={'sim': dict(sim_params or {})}
            ),
            with_operator=False,
        )
        try:
            self.console = live.make_console(port=0, **console)
            self.suite.nodes['console'] = self.console
            self.suite.add_node(self.console)
            if (sim_params or {}).get('dvl_forward'):
                from rov_bringup.coverage_node import make_coverage

                cov = make_coverage(self.suite.param_files, **(coverage_params or {}))
                self.suite.nodes['coverage'] = cov
                self.suite.add_node(self.suite.nodes['coverage'])
        except Exception:
            self.suite.close()
            raise
        self.probe = None
        if probe:
            self.probe = make_probe()
            self.suite.nodes['console_probe'] = self.probe
            self.suite.add_node(self.probe)
        self._stop = threading.Event()
        self.error = None
        self._thread = threading.Thread(target=self._spin, name='suite', daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            while not self._stop.is_set():
                self.suite.executor.spin_once(timeout_sec=0.05)
        except BaseException as err:  # noqa: BLE001 - reported by close()
            self.error = err

    @property
    def url(self) -> str:
        return self.console.server.url

    def truth(self):
        """The newest ground truth the console saw: [N, E, D, psi] or None."""
        tr = self.console.state.truth
        return None if tr is None else tr[1]

    def sim_time(self) -> float:
        est = self.console.state.est
        return est[0] if est else 0.0

    def wait(self, pred, timeout_s: float, step_s: float = 0.1) -> bool:
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            if pred():
                return True
            if self.error is not None:
                raise RuntimeError(f'the suite thread died: {self.error!r}')
            time.sleep(step_s)
        return pred()

    def close(self):
        self._stop.set()
        self._thread.join(timeout=10.0)
        self.suite.close()


def suite_and_driver(**kw):
    """A ConsoleSuite (``kw``: its arguments; speed 1 unless given) and a headless Chromium
    driver, both closed afterwards: the body of the browser tests' fixtures (``yield from``)."""
    s = ConsoleSuite(**dict(dict(speed=1.0), **kw))
    drv = None
    try:
        drv = make_driver()
        yield s, drv
    finally:
        if drv is not None:
            drv.quit()
        s.close()
