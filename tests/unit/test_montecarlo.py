"""The EKF Monte Carlo (scripts/ekf_montecarlo.py over scripts/montecarlo/): its truth takes the
sensor figures from rov_sim's `field` profile, and docs/results/ekf.md is the rendering of the
committed report docs/results/ekf.json (with ekf_bias0.json)."""

import importlib
import importlib.machinery
import importlib.util
import json
import math
import os
import sys

import numpy as np
import pytest

from rov_ekf.ekf import COMPASS, DEPTH, DVL, KINEMATIC, USBL, DpEkf
from rov_sim.sensors import FIELD_SPECS
from rov_sim.sensors.base import NS_PER_S

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RESULTS = os.path.join(ROOT, 'docs', 'results')


def montecarlo_module(name):
    """Import scripts/montecarlo/<name> (the package scripts/ekf_montecarlo.py imports as a
    sibling) without touching sys.path."""
    if 'montecarlo' not in sys.modules:
        spec = importlib.machinery.PathFinder.find_spec(
            'montecarlo', [os.path.join(ROOT, 'scripts')]
        )
        mod = importlib.util.module_from_spec(spec)
        sys.modules['montecarlo'] = mod
        spec.loader.exec_module(mod)
    return importlib.import_module(f'montecarlo.{name}')


def test_truth_sensor_figures_are_the_field_profile():
    truth = montecarlo_module('truth')
    f = truth.SENSORS
    for ch, sim in ((USBL, 'usbl'), (DVL, 'dvl'), (DEPTH, 'depth'), (COMPASS, 'compass')):
        assert f[ch].sim_name == sim
        assert f[ch].rate_hz == pytest.approx(NS_PER_S / FIELD_SPECS[sim].period_ns)
    assert (f[USBL].every, f[DVL].every, f[DEPTH].every, f[COMPASS].every) == (100, 20, 10, 10)
    # the USBL at the station's 5 m slant range: hypot(0.148, 0.005 * 5) = 0.1501 -> 0.15 m
    assert f[USBL].sigma == (0.15, 0.15, 0.30)
    assert f[DVL].sigma == FIELD_SPECS['dvl'].sigma
    assert truth.SIG_DVL == 0.01 and truth.SIG_DEPTH == 0.02
    assert truth.SIG_HDG == math.radians(0.5) == FIELD_SPECS['compass'].sigma[0]
    assert tuple(truth.DVL_BIAS_RW) == FIELD_SPECS['dvl'].bias_rw
    bigger = dict(
        FIELD_SPECS,
        usbl=FIELD_SPECS['usbl'].__class__(
            'usbl', NS_PER_S // 2, (0.3, 0.3, 0.6), extra={'range_coeff': 0.0}
        ),
    )
    g = truth.field_sensors(bigger)
    assert g[USBL].every == 50 and g[USBL].sigma == (0.3, 0.3, 0.6)


def test_kinematic_filters_have_the_default_process_noise():
    """The Monte Carlo measures the tuned process noise: its kinematic filters (with and without
    the DVL bias states) get exactly DpEkf's defaults (docs/results/ekf.md, config/ekf.yaml)."""
    filters = montecarlo_module('filters')
    d = DpEkf()
    for name in (KINEMATIC, filters.KINEMATIC_NO_BIAS):
        m = DpEkf(**filters.CONFIGS[name])
        mn, dn = m.process.noise, d.process.noise
        assert np.array_equal(mn.q_acc, dn.q_acc) and mn.q_yaw == dn.q_yaw, name
        assert np.array_equal(mn.sig_aided, dn.sig_aided), name
        assert mn.aided_ramp_s == dn.aided_ramp_s, name


def test_committed_report_renders_the_committed_markdown():
    metrics, report = montecarlo_module('metrics'), montecarlo_module('report')
    with open(os.path.join(RESULTS, 'ekf.json')) as f:
        r = json.load(f)
    assert list(r) == [
        'run',
        'sensors',
        'truth',
        'filter',
        'nominal',
        'outliers',
        'delay',
        'delay_uncompensated',
        'dropout',
        'heading',
        'compare',
        'checks',
    ]
    assert metrics.checks(r) == r['checks']
    with open(os.path.join(RESULTS, 'ekf.md')) as f:
        md = f.read()
    assert report.markdown(r, 'docs/results/ekf.json', RESULTS) == md, (
        'docs/results/ekf.md is stale: rerun scripts/ekf_montecarlo.py (README command)'
    )
