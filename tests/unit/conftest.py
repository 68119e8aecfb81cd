"""Helpers shared by several unit-test files, as fixtures (test files never import each other).

``ekf_kit``: a tiny kinematic truth and its synthetic sensor data for the pure EKF tests
(test_ekf.py, test_ekf_extended.py): noise levels, :class:`EkfKit.Truth`,
``make_measurements``, ``feed``, ``error`` and ``run``.

The tier markers of these tests: ``pytest_collection_modifyitems`` at the end.
"""

import math
import os

import numpy as np
import pytest

from rov_ekf.ekf import COMPASS, DEPTH, DVL, USBL, DpEkf, wrap


class EkfKit:
    """Namespace returned by the ``ekf_kit`` fixture."""

    SIG_USBL_H, SIG_USBL_V = 0.15, 0.30
    SIG_DVL = 0.01
    SIG_DEPTH = 0.02
    SIG_HDG = math.radians(0.5)
    DT = 0.01

    class Truth:
        """Constant NED current drift + slow yaw (+ slow sink)."""

        def __init__(self, p0=(2.0, -1.0, 5.0), psi0=None, v_ned=(0.10, -0.06), w=0.01, r=0.02):
            psi0 = math.radians(170.0) if psi0 is None else psi0
            self.p0, self.psi0, self.v_ned = np.array(p0), psi0, np.array(v_ned)
            self.w, self.r = w, r

        def state(self, t):
            psi = self.psi0 + self.r * t
            c, s = math.cos(psi), math.sin(psi)
            u = c * self.v_ned[0] + s * self.v_ned[1]  # R^T(psi) v_ned
            v = -s * self.v_ned[0] + c * self.v_ned[1]
            return np.array(
                [
                    self.p0[0] + self.v_ned[0] * t,
                    self.p0[1] + self.v_ned[1] * t,
                    self.p0[2] + self.w * t,
                    wrap(psi),
                    u,
                    v,
                    self.w,
                    self.r,
                ]
            )

    @classmethod
    def make_measurements(cls, truth, t_end, seed=1):
        """Time-ordered list of (t, sensor, z, R), stamps on the 10 ms grid (integer ticks)."""
        rng = np.random.default_rng(seed)
        out = []
        n = int(round(t_end / cls.DT))
        for k in range(n + 1):
            t = k * cls.DT
            x = truth.state(t)
            if k % 100 == 0:
                z = x[0:3] + rng.normal(0, [cls.SIG_USBL_H, cls.SIG_USBL_H, cls.SIG_USBL_V])
                out.append(
                    (t, USBL, z, np.diag([cls.SIG_USBL_H**2, cls.SIG_USBL_H**2, cls.SIG_USBL_V**2]))
                )
            if k % 20 == 0:
                out.append(
                    (t, DVL, x[4:7] + rng.normal(0, cls.SIG_DVL, 3), np.eye(3) * cls.SIG_DVL**2)
                )
            if k % 10 == 0:
                out.append((t, DEPTH, x[2] + rng.normal(0, cls.SIG_DEPTH), cls.SIG_DEPTH**2))
                out.append((t, COMPASS, wrap(x[3] + rng.normal(0, cls.SIG_HDG)), cls.SIG_HDG**2))
        return out

    @staticmethod
    def feed(ekf, m):
        t, s, z, R = m
        return {
            USBL: ekf.update_usbl,
            DVL: ekf.update_dvl,
            DEPTH: ekf.update_depth,
            COMPASS: ekf.update_heading,
        }[s](t, z, R)

    @staticmethod
    def error(x, truth_x):
        e = x - truth_x
        e[3] = wrap(e[3])
        return e

    @classmethod
    def run(cls, meas, ekf=None, truth=None):
        """Feed measurements, evaluate at every 10 ms tick through predict_to
        -> (ekf, [(t, error, P, x)])."""
        ekf = ekf or DpEkf()
        log = []
        i = 0
        t_end = meas[-1][0]
        n = int(round(t_end / cls.DT))
        for k in range(n + 1):
            t = k * cls.DT
            while i < len(meas) and meas[i][0] <= t + 1e-12:
                cls.feed(ekf, meas[i])
                i += 1
            if ekf.initialized and truth is not None:
                x, P = ekf.predict_to(t)
                log.append((t, cls.error(x, truth.state(t)), P, x))
        return ekf, log


@pytest.fixture(scope='session')
def ekf_kit():
    return EkfKit


# ---------------------------------------------------------------- tiers
_HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Every test here is ``unit`` and in the quick tier (pytest.ini)."""
    for item in items:
        if os.path.dirname(str(item.path)) == _HERE:
            item.add_marker(pytest.mark.unit)
            item.add_marker(pytest.mark.quick)


# ---------------------------------------------------------------- the headless twin
class TwinKit:
    """Closed-loop runs on the headless twin (rov_bringup.headless.Twin: the suite's cores in the
    one-process graph's lockstep order, no rclpy), recorded as the graph tests' probe nodes
    record them. The twin gives the graph's report and trace to a relative 1e-9
    (tests/graph/test_twin_equals_graph.py, test_missions_twin.py), so a loop-behaviour check
    that is not about ROS runs here in place of the graph."""

    @staticmethod
    def run(
        duration_s: float,
        scenario: str = 'station-keeping',
        noise=None,
        seed: int = 1,
        controller=None,
        faults=(),
        thruster_health: bool = False,
        events=(),
        extra=None,
        trace=None,
    ):
        """One run of ``scenario`` (plus the operator ``events``, mission.Event, or a function of
        the nodes' parameter values that returns them, and the per-node parameter overrides
        ``extra``) for ``duration_s`` sim-s -> the twin after it ran, with
        ``truth`` [(t, eta, nu)], ``cmds`` [(t, u)] (thrusters/command), ``wrench_stamps``
        {stamp s} (dp/wrench), ``odom_stamps`` [t] (the controller's odometry input) and
        ``logs`` [(level, text)] (the controller's log); the 10 Hz trace CSV to ``trace`` as
        the launcher's --trace writes it."""
        import dataclasses

        from rov_bringup import headless, mission, suite

        sc = mission.get_scenario(scenario)
        per_node = suite.run_overrides(
            sc,
            noise=noise,
            seed=seed,
            speed=0.0,
            controller=controller,
            faults=faults,
            thruster_health=thruster_health,
        )
        for name, p in (extra or {}).items():
            per_node.setdefault(name, {}).update(p)
        values = headless.resolve(per_node, label=sc.name)
        if callable(events):
            events = events(values)
        if events:
            sc = dataclasses.replace(sc, events=sorted([*sc.events, *events], key=lambda e: e.t))
        return _RecordedTwin(sc, values, duration_s).ran(trace)


def _recorded_twin_class():
    from rov_bringup import headless
    from rov_msgs_py import values as mv

    class RecordedTwin(headless.Twin):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            self.truth, self.cmds, self.odom_stamps, self.logs = [], [], [], []
            self.wrench_stamps = set()
            op = self.op
            on_truth, on_command = op.on_truth, op.on_command

            def truth(t, eta, nu, actions=None):
                self.truth.append((t, np.array(eta, dtype=float), np.array(nu, dtype=float)))
                on_truth(t, eta, nu, actions)

            def command(t, u):
                self.cmds.append((t, np.array(u, dtype=float)))
                on_command(t, u)

            op.on_truth, op.on_command = truth, command

        def _emit(self, events):
            for ev in events:
                if ev[0] == 'wrench':
                    self.wrench_stamps.add(mv.ns_to_time(ev[1]))
                elif ev[0] == 'log':
                    self.logs.append((ev[1], ev[2]))
            super()._emit(events)

        def _odometry(self, odom):
            self.odom_stamps.append(odom[0])
            super()._odometry(odom)

        def ran(self, trace=None):
            if trace:  # as headless.simulate writes it
                self.op.open_trace(str(trace))
                self.tracing = True
            try:
                self.run()
            finally:
                if trace:
                    self.op.write_trace(str(trace))
            return self

    return RecordedTwin


def _RecordedTwin(*a):
    return _recorded_twin_class()(*a)


@pytest.fixture(scope='session')
def twin_kit():
    return TwinKit
