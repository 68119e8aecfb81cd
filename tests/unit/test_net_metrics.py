"""The net-inspection metrics (rov_bringup.net.metrics) and the case judgement on synthetic
traces on both sides of a limit."""

import math

import numpy as np
import pytest

from rov_bringup.net import metrics as nm
from rov_bringup.net.cases import CASES


def test_contacts_count_entries():
    assert nm.contacts([1.0, 0.4, 0.3, 0.8, 0.2, 0.9]) == 2
    assert nm.contacts([0.1, 0.2]) == 1
    assert nm.contacts([1.5, 1.2]) == 0
    assert nm.contacts([]) == 0


def test_along_speed_sign_and_frame():
    # at azimuth 0 facing north (the normal chi = 0), moving east at 0.2 m/s: right = +0.2
    eta = np.array([[23.5, 0.0, 5.0, 0.0], [23.5, 0.0, 5.0, math.pi / 2]])
    nu = np.array([[0.0, 0.2, 0.0, 0.0], [0.2, 0.0, 0.0, 0.0]])  # body: sway, then surge east
    chi = np.zeros(2)
    assert nm.along_speed(eta, nu, chi, 'right') == pytest.approx([0.2, 0.2])
    assert nm.along_speed(eta, nu, chi, 'left') == pytest.approx([-0.2, -0.2])


class _Cylinder:
    """A net stand-in: an undeformed cylinder of radius 25 (rov_sim.net.NetCage's methods)."""

    centre_n = centre_e = 0.0

    def distance(self, p, cur=None):
        return 25.0 - math.hypot(p[0], p[1])

    def normal(self, p, cur=None):
        r = math.hypot(p[0], p[1])
        return (p[0] / r, p[1] / r, 0.0)

    def radius_at(self, a, z, cur=None):
        return 25.0


def test_truth_distance_normal_and_coverage_on_a_cylinder():
    net = _Cylinder()
    eta = np.array([[23.5, 0.0, 5.0, 0.0], [0.0, 23.0, 5.0, math.pi / 2]])
    assert nm.truth_distance(eta, net, None) == pytest.approx([1.5, 2.0])
    assert nm.normal_heading(eta, net, None) == pytest.approx([0.0, math.pi / 2])
    g = nm.coverage(eta[:1], net, None, [-5.0, 5.0], [4.0, 6.0], every=1)
    assert 0.0 < g.fraction < 1.0


def test_case_limits_both_sides():
    c = CASES['keep-out']
    assert c.judge(dict(distance_min_m=1.0, all_refused_or_limited=True))
    assert not c.judge(dict(distance_min_m=0.99, all_refused_or_limited=True))
    assert not c.judge(dict(distance_min_m=1.2, all_refused_or_limited=False))
    c = CASES['follow-deformed']
    good = dict(distance_err_rms_m=0.15, distance_min_m=1.0, contacts=0)
    assert c.judge(good)
    assert not c.judge(dict(good, contacts=1))
    assert not c.judge(dict(good, distance_err_rms_m=float('nan')))
    assert not c.judge(dict(good, distance_err_rms_m=None))
