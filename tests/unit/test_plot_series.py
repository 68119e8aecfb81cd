"""rov_bringup.plots (the library of scripts/plot.py) without ROS: the series and statistics of
its figures (the footprint's percentile circle and the setpoints, the cage, gate rejections as
events, the yaw breaks, the /rosout summary) and what the figures draw, from synthetic series."""

import math
import subprocess
import sys

import numpy as np
import pytest

from rov_bringup import plots as plot


def _station_keeping(seed=1, n=3000, dt=0.02, t_dp=5.0, sp1=(1.0, 2.0, 3.0, 0.3)):
    """Truth around a setpoint (DP from t_dp), the setpoint moved to sp1 + (0.5, -0.5) at
    half time; rows [t, N, E, D, psi] for truth and setpoint (NaN before DP)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    sp = np.tile(np.array(sp1, dtype=float), (n, 1))
    sp[t >= t[n // 2], :2] += (0.5, -0.5)
    truth = sp + rng.normal(0.0, [0.05, 0.03, 0.02, 0.01], size=(n, 4))
    sp[t < t_dp] = np.nan
    return np.column_stack([t, truth]), np.column_stack([t, sp])


def _run(seed=1):
    truth, sp = _station_keeping(seed)
    t = truth[:, 0]
    rng = np.random.default_rng(seed + 1)
    est = truth.copy()
    est[:, 1:] += rng.normal(0.0, 0.01, size=(len(t), 4))
    sig = np.column_stack([t, np.full((len(t), 3), 0.04), np.full(len(t), 0.005)])
    u = np.zeros((len(t), 6))
    u[:, 0] = 0.4 * np.sin(t)
    u[:, 1] = u[:, 2] = 0.1 * np.cos(t)  # 2/3 and 5/6: the same commands (symmetry)
    u[:, 3] = -0.3
    u[:, 4] = u[:, 5] = 0.45
    td = np.arange(0.0, t[-1], 1.0)
    gated = np.zeros(len(td))
    gated[10:] += 1
    gated[20:] += 2
    diag = [(tt, {'usbl_gated': str(int(g)), 'depth_gated': '0'}) for tt, g in zip(td, gated)]
    return dict(
        series=dict(
            truth=truth.tolist(),
            sp=sp.tolist(),
            est=est.tolist(),
            est_sig=sig.tolist(),
            psi=[[tt, 1.0, 2.0] for tt in t[::10]],
            cmd=np.column_stack([t, u]).tolist(),
            usbl=truth[::50, :4].tolist(),
            depth=truth[::5][:, [0, 3]].tolist(),
            compass=truth[::5][:, [0, 4]].tolist(),
            diag=diag,
            log=[
                (10.5, 30, 'rov.ekf', 'usbl at 10.400 rejected: gate'),
                (0.0, 20, 'rov.sim', 'up'),
            ],
        ),
        has_truth=True,
        psi_labels=['a', 'b'],
        gated=(td, gated),
    )


def test_footprint_window_mean_and_percentile():
    truth, sp = _station_keeping()
    t0 = 20.0
    fp = plot.ne_footprint(truth, sp, t0)
    sel = (truth[:, 0] >= t0) & np.isfinite(sp[:, 1])
    ne = np.hypot(truth[sel, 1] - sp[sel, 1], truth[sel, 2] - sp[sel, 2])
    assert fp['samples'] == int(sel.sum()) > 1000
    assert fp['mean_m'] == pytest.approx(ne.mean(), rel=1e-12)
    # the defining property of the circle: at least 95 % inside, at most 95 % strictly inside
    assert np.mean(ne <= fp['p_m']) >= 0.95 >= np.mean(ne < fp['p_m']) - 1.0 / len(ne)
    assert fp['mean_m'] < fp['p_m'] < ne.max()
    assert len(fp['setpoints_ne']) == 2  # the setpoint moved inside the window
    # a window after DP alone (NaN setpoints are not samples); none at all -> NaN
    assert plot.ne_footprint(truth, sp, 0.0)['samples'] == int(np.isfinite(sp[:, 1]).sum())
    empty = plot.ne_footprint(truth, sp, 1e9)
    assert empty['samples'] == 0 and math.isnan(empty['p_m']) and not len(empty['setpoints_ne'])


def test_setpoint_changes():
    nan = [math.nan] * 4
    a, b = [1.0, 2.0, 3.0, 0.0], [1.0, 2.5, 3.0, 0.0]
    sp = [[0, *nan], [1, *a], [2, *a], [3, *b], [4, *nan], [5, *b], [6, *b]]
    rows = plot.setpoint_changes(sp)
    assert rows[:, 0].tolist() == [1, 3, 5]  # DP on, a change, DP on again
    assert rows[1, 1:].tolist() == b
    assert plot.setpoint_changes([[0, *nan]]).shape == (0, 5)


def test_gate_events_are_increments_not_ramps():
    t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    cum = [0, 0, 1, 1, 3, math.nan, 0, 2]  # NaN: no key; 3 -> 0: the EKF restarted
    a, b, n = plot.gate_events(t, cum)
    assert n.tolist() == [1, 2, 2]
    assert a.tolist() == [1.0, 3.0, 6.0] and b.tolist() == [2.0, 4.0, 7.0]
    assert n.sum() == 5  # 3 before the restart + 2 after
    assert [len(x) for x in plot.gate_events([], [])] == [0, 0, 0]
    a, b, n = plot.gate_events([5.0], [4])  # a first sample counts from zero
    assert n.tolist() == [4] and a.tolist() == b.tolist() == [5.0]


def test_yaw_breaks_at_the_wrap_only():
    t = np.arange(6.0)
    yaw = np.radians([170.0, 175.0, 179.0, -179.0, -175.0, -170.0])
    tb, yb = plot.with_breaks(t, yaw)
    assert len(yb) == 7 and np.isnan(yb[3]) and np.isnan(tb[3])
    assert yb[2] == pytest.approx(179.0) and yb[4] == pytest.approx(-179.0)
    t2, y2 = plot.with_breaks(t, np.radians([0.0, 10.0, 20.0, 10.0, 0.0, -10.0]))
    assert not np.any(np.isnan(y2)) and y2[-1] == pytest.approx(-10.0)


def test_cage_outline_and_margin():
    cage = {'centre_ne_m': (2.0, -1.0), 'radius_m': 5.0}
    e, n = plot.cage_outline(cage)
    assert np.allclose(np.hypot(n - 2.0, e + 1.0), 5.0)
    e, n = plot.cage_outline()
    cn, ce = plot.NET_CAGE['centre_ne_m']
    assert np.allclose(np.hypot(n - cn, e - ce), plot.NET_CAGE['radius_m'])
    truth = [[0, 2.0, -1.0, 0, 0], [1, 2.0, 2.0, 0, 0]]  # 3 m from the centre at most
    assert plot.cage_margin(truth, cage) == pytest.approx(2.0)
    assert plot.cage_margin([[0, 9.0, -1.0, 0, 0]], cage) == pytest.approx(-2.0)  # outside
    assert plot.cage_margin([], cage) is None


def test_log_records():
    rows = [(1.0, 20, 'rov.sim', 'up'), (2.0, 30, 'rov.ekf', 'gate'), (3.0, 40, 'rov.ekf', 'x')]
    r = plot.log_records(rows)
    assert r['records'] == 3 and r['by_level'] == {'ERROR': 1, 'INFO': 1, 'WARN': 1}
    assert r['by_node'] == {'rov.ekf': 2, 'rov.sim': 1}
    assert [w[1:3] for w in r['warnings']] == [['WARN', 'rov.ekf'], ['ERROR', 'rov.ekf']]


def _lines(ax):
    return [ln for ln in ax.get_lines() if len(np.atleast_1d(ln.get_xdata())) > 0]


def test_figures_draw_setpoint_cage_circle_pose_thrusters_and_events():
    import matplotlib.pyplot as plt

    run = _run()
    t0 = 20.0
    figs = plot.make_figures(run, t0)
    assert set(figs) == set(plot.FIGURES)
    try:
        # footprint: the cage in the plan view, the setpoints, the 95 % circle around them
        plan, err = figs['footprint'].axes[:2]
        fp = plot.ne_footprint(run['series']['truth'], run['series']['sp'], t0)
        cn, ce = plot.NET_CAGE['centre_ne_m']

        def radii(ln, cx=0.0, cy=0.0):
            x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
            return np.hypot(x - cx, y - cy)

        assert any(
            len(ln.get_xdata()) > 50 and np.allclose(radii(ln, ce, cn), plot.NET_CAGE['radius_m'])
            for ln in _lines(plan)
        )
        for n_sp, e_sp in fp['setpoints_ne']:  # a circle of p_m around each setpoint
            assert any(
                len(ln.get_xdata()) > 50 and np.allclose(radii(ln, e_sp, n_sp), fp['p_m'])
                for ln in _lines(plan)
            )
        marks = [ln for ln in _lines(plan) if ln.get_label() == 'setpoint(s)']
        assert marks and len(marks[0].get_xdata()) == len(
            plot.setpoint_changes(run['series']['sp'])
        )
        assert any(
            len(ln.get_xdata()) > 50 and np.allclose(radii(ln), fp['p_m']) for ln in _lines(err)
        )
        # pose: N, E, D (m) and yaw (deg), each with the setpoint
        pose = figs['pose'].axes
        assert [a.get_ylabel().split(' ')[0] for a in pose] == ['N', 'E', 'D', 'yaw']
        assert [('(m' in a.get_ylabel(), '(deg' in a.get_ylabel()) for a in pose] == [
            (True, False)
        ] * 3 + [(False, True)]
        for j, a in enumerate(pose):
            spl = [ln for ln in a.get_lines() if ln.get_label() == 'setpoint']
            assert spl, j
            y = np.asarray(spl[0].get_ydata(), float)
            want = np.asarray(run['series']['sp'], float)[:, 1 + j]
            if j == 3:
                want = np.degrees(want)
            assert np.nanmax(y) == pytest.approx(np.nanmax(want))
        # thrust: one panel per thruster, each with its own command (2/3 and 5/6 are equal)
        cmd = np.asarray(run['series']['cmd'], float)
        thr = figs['thrust'].axes
        assert len(thr) == 6
        for i, a in enumerate(thr):
            data = [ln for ln in a.get_lines() if len(ln.get_xdata()) == len(cmd)]
            assert len(data) == 1 and np.array_equal(data[0].get_ydata(), cmd[:, 1 + i])
        # EKF: no axis mixes metres and degrees; the gate panel has increments, not ramps
        ekf = figs['ekf'].axes
        for a in ekf:
            lab = a.get_ylabel()
            assert not ('(m)' in lab and '(deg)' in lab), lab
            names = ' '.join(ln.get_label() for ln in a.get_lines())
            if '(deg)' in lab:
                assert 'yaw' in names or 'compass' in names
                assert 'sigma N' not in names and 'USBL' not in names
        gate = ekf[-1]
        heights = sorted(p.get_height() for p in gate.patches)
        td, cum = run['gated']
        assert heights == sorted(plot.gate_events(td, cum)[2].tolist()) == [1.0, 2.0]
        assert sum(heights) == cum[-1]  # every rejection once, none counted again
        assert not any(len(ln.get_xdata()) == len(td) for ln in gate.get_lines())  # no ramp
        warn = [ln for ln in gate.get_lines() if 'rosout' in ln.get_label()]
        assert warn and list(warn[0].get_xdata()) == [10.5]
    finally:
        for f in figs.values():
            plt.close(f)


def test_figures_of_a_vehicle_recording_and_no_rclpy(tmp_path):
    """Without ground truth (the estimate is the pose) and without ROS in the process."""
    code = (
        'import runpy, sys\n'
        'from rov_bringup import plots as plot\n'
        f't = runpy.run_path({__file__!r})\n'
        'run = t["_run"](); run["has_truth"] = False\n'
        f'paths = plot.figures(run, 20.0, {str(tmp_path)!r})\n'
        'bad = sorted(m for m in sys.modules if m.split(".")[0] == "rclpy")\n'
        'print(len(paths), bad); sys.exit(1 if bad or len(paths) != len(plot.FIGURES) else 0)\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in plot.FIGURES:
        assert (tmp_path / f'{name}.png').stat().st_size > 10_000, name
