"""Scenario schedules and station-keeping metrics."""

import math

import numpy as np
import pytest

from rov_bringup import mission
from rov_msgs_py.vehicle import load_vehicle


def test_metrics_against_hand_values():
    r = mission.Recorder()
    sp = np.array([1.0, 2.0, 5.0, 0.0])
    for k in range(100):
        t = k * 0.1
        off = 0.3 if k % 2 else 0.1
        r.add_truth(t, sp + [off, 0.0, 0.02, math.radians(1.0)], sp)
        r.add_command(t, [0.2, 1.0 if k % 4 == 0 else 0.1, 0, 0, 0, 0])
    r.add_truth(10.0, sp, None)  # DP off: not recorded
    rep = r.report(metrics_from_s=0.0)
    assert rep['ne_mean_m'] == pytest.approx(0.2)
    assert rep['ne_std_m'] == pytest.approx(0.1)
    assert rep['ne_max_m'] == pytest.approx(0.3)
    assert rep['down_rms_m'] == pytest.approx(0.02)
    assert rep['heading_rms_deg'] == pytest.approx(1.0)
    assert rep['thrust_saturation_fraction'] == pytest.approx(0.25)
    assert r.report(metrics_from_s=5.0)['samples'] == 50


def test_scenarios_well_formed():
    for s in mission.SCENARIOS.values():
        ev = s.all_events()
        assert ev[0].kind == 'enable' or ev[0].t <= s.engage_at_s
        assert all(a.t <= b.t for a, b in zip(ev, ev[1:]))
        assert s.metrics_from_s == s.engage_at_s + 20.0
    with pytest.raises(KeyError):
        mission.get_scenario('nope')


def test_appendix_a_psi_is_the_default_vehicle_and_the_nominal_prior_drops_g_and_current():
    assert list(mission.APPENDIX_A_PSI) == load_vehicle().psi_true().tolist()
    assert mission.NOMINAL_PSI == list(mission.APPENDIX_A_PSI[:12]) + [0.0, 0.0, 0.0]


class _ListRecorder:
    """The Recorder as it was (Python lists of every sample): the reference of the bounded one."""

    def __init__(self):
        self.t, self.eta, self.sp = [], [], []
        self.cmd_t, self.cmd_sat, self.cmd_absmax = [], [], []
        self.ref_t, self.ref_err = [], []

    def add_reference_error(self, t, eta, eta_d):
        e = np.asarray(eta, dtype=float) - np.asarray(eta_d, dtype=float)
        e[3] = mission.ssa(e[3])
        self.ref_t.append(float(t))
        self.ref_err.append(e)

    def add_truth(self, t, eta, setpoint):
        if setpoint is None:
            return
        self.t.append(float(t))
        self.eta.append(np.asarray(eta, dtype=float).copy())
        self.sp.append(np.asarray(setpoint, dtype=float).copy())

    def add_command(self, t, u6, saturation_level=0.999):
        a = float(np.max(np.abs(u6))) if len(u6) else 0.0
        self.cmd_t.append(float(t))
        self.cmd_absmax.append(a)
        self.cmd_sat.append(a >= saturation_level)

    def ne_error_at(self, t_check):
        t = np.asarray(self.t)
        i = int(np.argmin(np.abs(t - t_check)))
        if abs(t[i] - t_check) > 1.0:
            return None
        return float(math.hypot(self.eta[i][0] - self.sp[i][0], self.eta[i][1] - self.sp[i][1]))

    def report(self, metrics_from_s):
        t = np.asarray(self.t)
        sel = t >= metrics_from_s
        eta = np.asarray(self.eta)[sel]
        sp = np.asarray(self.sp)[sel]
        ne = np.hypot(eta[:, 0] - sp[:, 0], eta[:, 1] - sp[:, 1])
        dd = eta[:, 2] - sp[:, 2]
        dpsi = np.degrees(mission.ssa(eta[:, 3] - sp[:, 3]))
        ct = np.asarray(self.cmd_t)
        csel = ct >= metrics_from_s
        rt = np.asarray(self.ref_t)
        e = np.asarray(self.ref_err)
        dt = np.clip(np.diff(rt, append=rt[-1] + (rt[-1] - rt[-2])), 0.0, 1.0)
        return dict(
            samples=int(np.sum(sel)),
            ne_mean_m=float(np.mean(ne)),
            ne_std_m=float(np.std(ne)),
            ne_max_m=float(np.max(ne)),
            down_rms_m=float(np.sqrt(np.mean(dd**2))),
            heading_rms_deg=float(np.sqrt(np.mean(dpsi**2))),
            thrust_saturation_fraction=float(np.mean(np.asarray(self.cmd_sat)[csel])),
            thrust_absmax=float(np.max(np.asarray(self.cmd_absmax)[csel])),
            l2=[float(x) for x in np.sqrt(np.sum(e**2 * dt[:, None], axis=0))],
            iae=[float(x) for x in np.sum(np.abs(e) * dt[:, None], axis=0)],
            ref_samples=int(len(rt)),
        )


def test_bounded_recorder_is_bit_identical_to_the_list_one():
    """Samples beyond the in-memory chunk go to a temporary file; every metric stays
    bit-identical to the recorder that kept Python lists, and the memory held is bounded."""
    rng = np.random.default_rng(7)
    new, old = mission.Recorder(), _ListRecorder()
    n = 3 * mission._Rows.CHUNK + 123
    sp = np.array([1.0, 2.0, 5.0, 3.1])
    for k in range(n):
        t = k * 0.02
        eta = sp + rng.normal(0.0, [0.1, 0.1, 0.05, 0.3])
        u = rng.uniform(-1.0, 1.0, 6)
        for r in (new, old):
            r.add_truth(t, eta, None if k % 97 == 0 else sp)
            r.add_command(t, u)
            if k % 5 == 0:
                r.add_reference_error(t, eta, sp + 0.01)
    rep = new.report(metrics_from_s=25.0)
    ref = old.report(metrics_from_s=25.0)
    for k, v in ref.items():
        assert rep[k] == v, k  # exact equality, not approx
    for tc in (0.0, 30.0, 90.0, 1e6):
        assert new.ne_error_at(tc) == (old.ne_error_at(tc) if tc < 1e5 else None)
    assert new.truth._n_buf < mission._Rows.CHUNK and new.truth._n_file > 0
    new.close()
