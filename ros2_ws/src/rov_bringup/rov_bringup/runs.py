"""Runs of the launcher (rov_bringup.launcher) as subprocesses: the one place that starts the
launcher and the one place that assigns ROS_DOMAIN_ID.

    spec = RunSpec(args=['--scenario', 'paper-4.1'], report='r.json', trace='t.csv', log='r.log')
    res = run(spec)                 # -> RunResult: rc, status, report (dict), wall_s, domain_id
    with start(spec) as h: ...      # the running process (h.proc), for signals and live output
    run_many(specs, jobs=2)         # N at a time -> [RunResult] in the order of specs
    load_report(path), load_trace(path)

Every run holds a :class:`DomainLock`: an exclusive ROS_DOMAIN_ID of this host among all the
processes that take theirs here (the tests' session domain included, tests/conftest.py), so
parallel runs of scripts, tests and campaigns never share a DDS domain. Standard library only
(numpy for load_trace): Dask workers import it (rov_bringup.campaigns.worker).
"""

import csv
import fcntl
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Dict, List, Optional

DOMAIN_VAR = 'ROS_DOMAIN_ID'
#: the launcher's runs: domains 100..199 unless a spec says otherwise (campaigns: 200..232)
DOMAIN_BASE, DOMAIN_SPAN = 100, 100
LOCK_DIR = os.path.join(tempfile.gettempdir(), 'rov_campaign_domains')
ENGINES = ('graph', 'headless')


def use_domain(domain, environ=None) -> None:
    """ROS_DOMAIN_ID = domain in ``environ`` (default this process's, read by rclpy.init);
    None leaves it as it is."""
    if domain is not None:
        (os.environ if environ is None else environ)[DOMAIN_VAR] = str(int(domain))


def domain_env(domain, environ=None, **extra) -> Dict[str, str]:
    """A copy of ``environ`` (default os.environ) for a child process on ``domain``, on
    localhost discovery unless the caller chose a range, plus ``extra`` variables."""
    env = dict(os.environ if environ is None else environ, **extra)
    use_domain(domain, env)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


class DomainLock:
    """An exclusive ROS_DOMAIN_ID on this host (flock on a file per domain, released when the
    process holding it ends, even by SIGKILL). ``with DomainLock(base, span) as lock:`` ->
    ``lock.domain``, the first free one in base .. base + span - 1 (waits up to ``wait_s``)."""

    def __init__(self, base: int = DOMAIN_BASE, span: int = DOMAIN_SPAN, wait_s: float = 3600.0):
        self.base, self.wait_s = int(base), wait_s
        self.span = max(1, min(int(span), 233 - self.base))  # a host's domain ids: 0..232
        self.fd = None
        self.domain = None

    def __enter__(self):
        os.makedirs(LOCK_DIR, exist_ok=True)
        t_end = time.monotonic() + self.wait_s
        while True:
            for d in range(self.base, self.base + self.span):
                fd = os.open(os.path.join(LOCK_DIR, f'{d}.lock'), os.O_CREAT | os.O_RDWR, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    continue
                self.fd, self.domain = fd, d
                return self
            if time.monotonic() > t_end:
                raise RuntimeError(f'no free ROS_DOMAIN_ID in {self.base}..{self.base + self.span}')
            time.sleep(0.2)

    def __exit__(self, *exc):
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
        self.fd = None


def claim_domain(base: int = DOMAIN_BASE, span: int = DOMAIN_SPAN) -> DomainLock:
    """Lock a domain for the rest of this process and make it this process's ROS_DOMAIN_ID (a
    test session's in-process nodes, a benchmark's own graph)."""
    lock = DomainLock(base, span).__enter__()
    use_domain(lock.domain)
    return lock


@dataclass
class RunSpec:
    """One launcher run. ``args``: its command line (``scripts/run`` options) without the ones
    set here; ``report`` / ``trace`` / ``log``: files (``log``: stdout and stderr together; None:
    inherited, or captured by ``run(spec, capture=True)``); ``domain``: a fixed ROS_DOMAIN_ID,
    else the first free one of ``domain_base .. + domain_span``; ``timeout_s``: wall seconds,
    then SIGTERM (the report is written on the way out) and SIGKILL; ``env``: extra variables
    (None as a value removes one); ``python``: the interpreter (another checkout's .venv);
    ``prelude``: Python run in the launcher's process before it starts (a test's patch);
    ``launcher``: a launcher executable run by ``python`` in place of ``-m rov_bringup.launcher``
    (the entry point of a colcon install, lib/rov_bringup/launch); ``tree``: another checkout
    whose launcher runs, with its .venv (a benchmark's baseline; one from before
    rov_bringup.launcher runs its scripts/launch.py)."""

    args: List[str] = field(default_factory=list)
    engine: str = 'graph'
    report: Optional[str] = None
    trace: Optional[str] = None
    log: Optional[str] = None
    domain: Optional[int] = None
    domain_base: int = DOMAIN_BASE
    domain_span: int = DOMAIN_SPAN
    timeout_s: Optional[float] = None
    env: Dict[str, Optional[str]] = field(default_factory=dict)
    cwd: Optional[str] = None
    python: Optional[str] = None
    prelude: str = ''
    launcher: Optional[str] = None
    tree: Optional[str] = None
    pid_file: Optional[str] = None


@dataclass
class RunResult:
    """What a run gave: ``status`` 'ok' (exit 0 and a report, or exit 0 without one asked for)
    | 'error' | 'killed' | 'timeout' | 'no-report'."""

    rc: Optional[int]
    status: str
    report: Optional[dict]
    wall_s: float
    domain_id: int
    cmd: List[str]
    stdout: str = ''
    stderr: str = ''


def command(spec: RunSpec, domain: int) -> List[str]:
    """The launcher's command line of ``spec`` on ``domain``."""
    py, exe = spec.python or sys.executable, spec.launcher
    if spec.tree:
        py = spec.python or os.path.join(spec.tree, '.venv', 'bin', 'python')
        src = os.path.join(spec.tree, 'ros2_ws', 'src', 'rov_bringup', 'rov_bringup')
        if exe is None and not os.path.exists(os.path.join(src, 'launcher.py')):
            exe = os.path.join(spec.tree, 'scripts', 'launch.py')
    if exe:
        cmd = [py, exe]
    elif spec.prelude:
        code = (
            f'{spec.prelude}\nimport sys\nfrom rov_bringup.launcher import main\n'
            'sys.exit(main(sys.argv[1:]))\n'
        )
        cmd = [py, '-c', code]
    else:
        cmd = [py, '-m', 'rov_bringup.launcher']
    cmd += list(spec.args)
    if spec.engine != 'graph':
        cmd += ['--engine', spec.engine]
    cmd += ['--domain-id', str(domain)]
    if spec.report:
        cmd += ['--report', spec.report]
    if spec.trace:
        cmd += ['--trace', spec.trace]
    return cmd


def _env(spec: RunSpec, domain: int) -> Dict[str, str]:
    env = domain_env(domain)
    for k, v in spec.env.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    return env


class Launch:
    """A started run: ``proc`` (subprocess.Popen), ``domain``, ``cmd``. Its domain stays locked
    until :meth:`close` (or the end of ``with``), which also stops a process still running."""

    def __init__(self, spec: RunSpec, **popen):
        self.spec = spec
        self.t0 = time.monotonic()
        self._lock = (
            DomainLock(spec.domain, 1)
            if spec.domain is not None
            else DomainLock(spec.domain_base, spec.domain_span)
        ).__enter__()
        self.domain = self._lock.domain
        self.cmd = command(spec, self.domain)
        self._log = None
        if spec.log:
            self._log = open(spec.log, 'w')
            popen.setdefault('stdout', self._log)
            popen.setdefault('stderr', subprocess.STDOUT)
        # the run holds its domain's lock too: a script killed meanwhile does not free it
        popen.setdefault('pass_fds', (self._lock.fd,))
        try:
            self.proc = subprocess.Popen(
                self.cmd, env=_env(spec, self.domain), cwd=spec.cwd, **popen
            )
        except BaseException:
            self.close()
            raise
        if spec.pid_file:
            with open(spec.pid_file, 'w') as f:
                f.write(str(self.proc.pid))

    def wait(self, timeout=None):
        return self.proc.wait(timeout=timeout)

    def stop(self, grace_s: float = 5.0) -> None:
        """SIGTERM (the launcher writes its report on the way out), SIGKILL after grace_s; the
        whole process group if the run has its own (start_new_session)."""
        try:
            group = self.proc.poll() is None and os.getpgid(self.proc.pid) == self.proc.pid
        except ProcessLookupError:
            return
        for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
            try:
                os.killpg(self.proc.pid, sig) if group else self.proc.send_signal(sig)
            except ProcessLookupError:
                return
            try:
                self.proc.wait(timeout=wait)
                return
            except subprocess.TimeoutExpired:
                continue

    def close(self) -> None:
        proc = getattr(self, 'proc', None)
        if proc is not None and proc.poll() is None:
            self.stop()
        if self._log is not None:
            self._log.close()
            self._log = None
        self._lock.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start(spec: RunSpec, **popen) -> Launch:
    """Start the run (``popen``: subprocess.Popen options, e.g. stdout=PIPE) -> its Launch."""
    return Launch(spec, **popen)


def status_of(rc, timed_out: bool, report, report_wanted: bool) -> str:
    if timed_out:
        return 'timeout'
    if rc is not None and rc < 0:
        return 'killed'
    if rc != 0:
        return 'error'
    if report_wanted and report is None:
        return 'no-report'
    return 'ok'


def run(spec: RunSpec, capture: bool = False, input: Optional[str] = None, **popen) -> RunResult:
    """Run ``spec`` to its end (or its timeout) -> RunResult; never raises for a failed run.
    ``capture``: its stdout and stderr as text in the result (when it has no log file)."""
    if spec.report and os.path.exists(spec.report):
        os.remove(spec.report)  # a report left from an earlier run is not this run's
    if capture and not spec.log:
        popen.update(stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if input is not None:
        popen.update(stdin=subprocess.PIPE, text=True)
    out = err = ''
    timed_out = False
    with start(spec, **popen) as h:
        try:
            out, err = h.proc.communicate(input=input, timeout=spec.timeout_s)
        except subprocess.TimeoutExpired:
            timed_out = True
            h.stop()
            out, err = h.proc.communicate()
        rc = h.proc.returncode
    report = load_report(spec.report) if spec.report else None
    return RunResult(
        rc=rc,
        status=status_of(rc, timed_out, report, bool(spec.report)),
        report=report,
        wall_s=time.monotonic() - h.t0,
        domain_id=h.domain,
        cmd=h.cmd,
        stdout=out or '',
        stderr=err or '',
    )


def run_many(specs, jobs: int = 1, on_start=None, on_done=None) -> List[RunResult]:
    """Every spec, at most ``jobs`` at once -> their results in the order of ``specs``.
    on_start(i, spec) and on_done(i, spec, result) are called as runs start and end."""
    specs = list(specs)

    def one(i):
        if on_start is not None:
            on_start(i, specs[i])
        res = run(specs[i])
        if on_done is not None:
            on_done(i, specs[i], res)
        return res

    with ThreadPoolExecutor(max(1, int(jobs))) as pool:
        return list(pool.map(one, range(len(specs))))


def paths(outdir: str, rid: str) -> Dict[str, str]:
    """A batch run's files in ``outdir``: rid.json (report), rid.csv (trace), rid.log."""
    return {k: os.path.join(outdir, rid + ext) for k, ext in
            (('report', '.json'), ('trace', '.csv'), ('log', '.log'))}  # fmt: skip


def execute(batch, jobs: int, outdir: str, tag: str, domain_base=150, domain_span=80,
            timeout_s=None, engine='graph') -> Dict[str, Optional[int]]:  # fmt: skip
    """Run every (rid, [launcher arguments]) of ``batch`` with its report, trace and log in
    ``outdir`` (:func:`paths`), at most ``jobs`` at once, printing a line as each starts and
    ends; on ``engine``, or on the engine an item names third (rid, args, engine). A run over
    ``timeout_s`` wall is stopped. -> {rid: exit code} (None: timed out)."""
    os.makedirs(outdir, exist_ok=True)
    batch = list(batch)
    t0 = time.monotonic()
    left = [len(batch)]

    def spec(rid, args, eng=engine):
        p = paths(outdir, rid)
        return RunSpec(args=list(args), engine=eng, report=p['report'], trace=p['trace'],
                       log=p['log'], domain_base=domain_base, domain_span=domain_span,
                       timeout_s=timeout_s)  # fmt: skip

    def started(i, _spec):
        left[0] -= 1
        print(f'[{tag}] start {batch[i][0]}', flush=True)

    def done(i, _spec, res):
        rc = None if res.status == 'timeout' else res.rc
        print(
            f'[{tag}] {batch[i][0]}: exit {rc}, {res.wall_s:.0f} s wall '
            f'(total {time.monotonic() - t0:.0f} s, {left[0]} to start)',
            flush=True,
        )

    results = run_many([spec(*b) for b in batch], jobs, started, done)
    return {b[0]: (None if r.status == 'timeout' else r.rc) for b, r in zip(batch, results)}


def logged_engine(log_path) -> Optional[str]:
    """The engine a run's log (its stdout and stderr) says it ran on: 'headless' (the twin's
    report line ends "(headless)"), else 'graph'; None without a log."""
    try:
        with open(log_path) as f:
            text = f.read()
    except OSError:
        return None
    return 'headless' if 'wall (headless)' in text else 'graph'


def lockstep_timeouts(log_path) -> Optional[int]:
    """Frames the sim stepped without the allocator's ack (the sim's shutdown line in a run's
    log): 0 is the deterministic lockstep run, a loaded machine can make it > 0; the twin steps
    in lockstep by construction: 0. None without a log or the line."""
    import re

    if logged_engine(log_path) == 'headless':
        return 0
    try:
        with open(log_path) as f:
            hits = re.findall(r'(\d+) lockstep timeouts', f.read())
    except OSError:
        return None
    return int(hits[-1]) if hits else None


def load_report(path) -> Optional[dict]:
    """The JSON report at ``path``, None if there is none (or it is unreadable)."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def load_trace(path):
    """The CSV trace at ``path`` -> {column: numpy array}, None without a row."""
    if not os.path.exists(path):
        return None
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return None
    import numpy as np

    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {h: data[:, i] for i, h in enumerate(rows[0])}
