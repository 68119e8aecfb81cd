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
