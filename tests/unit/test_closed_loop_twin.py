"""Closed-loop behaviour on the headless twin (rov_bringup.headless: the suite's cores in the
one-process graph's lockstep order, without rclpy): every controller holds station, a setpoint
change converges and DP off zeroes the thrust, a dead thruster turns the heading into a holdable
sector, a flagged dead thruster is re-allocated around.

These checks were graph tests (tests/graph/test_controllers.py, test_closed_loop.py,
test_fault_heading_launch.py, test_thruster_faults.py) with the same assertions; what they test
lives in the cores (the laws, DpSupervisor, EkfCore, AllocatorCore, SimCore), not in ROS. The twin
equals the graph, report and trace to a relative 1e-9 (tests/graph/test_twin_equals_graph.py,
test_missions_twin.py), which is what makes the move sound. What stays on the graph: the lockstep
answer of every odometry message with a wrench (test_controllers.py), the operator CLI
(test_closed_loop.py), the launcher's log line (test_fault_heading_launch.py), the malformed health
message and the fault parameter (test_thruster_faults.py).
"""

import csv
import math

import numpy as np
import pytest

from rov_bringup import mission
from rov_dp_controller.controller_params import GAMMA_MAX, K1_MAX
from rov_dp_controller.laws import law_names
from rov_msgs_py import contract as c
from rov_msgs_py.kinematics import wrap_angle_array

#: N-E and depth error bounds after 55 s of DP against the 50/50 N current with the field gains.
#: The integral law integrates the 98 N buoyancy and the current slowly (K_I), and pd-bias is the
#: vehicle's soft PD whose bias estimate has a 100 s time constant (the paper: "the Down degree
#: of freedom takes a long time to converge"): bounded and converging, not yet on station.
BOUNDS = {
    'adaptive-backstepping': (0.3, 0.3),
    'disturbance-adaptive': (0.3, 0.3),
    'sliding-mode': (0.5, 0.5),
    'integral-backstepping': (1.0, 1.0),
    'pd-bias': (2.5, 2.5),
}
T_END = 60.0


def test_every_law_is_bounded():
    assert sorted(BOUNDS) == sorted(law_names())


@pytest.mark.parametrize('controller', law_names())
def test_controller_closes_the_loop(twin_kit, controller):
    """One closed loop per law on ground-truth feedback, no noise (was on the graph)."""
    ctl = {'odometry_topic': c.TOPIC_GROUND_TRUTH}
    if controller == 'disturbance-adaptive':
        ctl['psi_hat_initial'] = list(mission.NOMINAL_PSI)
    if controller == 'integral-backstepping':
        # eq. 44 is the paper's Sec. 4.3.2 comparison law: it runs with its own gains (with the
        # field-trial yaw gain K2 = 0.5 its integral action winds the heading off)
        ctl.update(K1=[5.0, 5.0, 5.0, 1.0], K2=[30.0] * 4, K_I=[50.0, 50.0, 20.0, 50.0])
    tw = twin_kit.run(
        T_END, noise='none', seed=2, controller=controller, extra={c.NODE_CONTROLLER: ctl}
    )
    st = tw.op.dp_state
    assert st.get('mode') == 'dp'
    assert st.get('controller') == controller
    on = [t for t in tw.odom_stamps if 6.0 <= t <= T_END - 1.0]
    assert len(on) > 2000
    missing = [t for t in on if t not in tw.wrench_stamps]
    assert not missing, f'{len(missing)} odometry stamps without a wrench'
    ne = [
        math.hypot(eta[0] - st['setpoint_n'], eta[1] - st['setpoint_e'])
        for t, eta, _ in tw.truth
        if t >= 5.0
    ]
    dd = [abs(eta[2] - st['setpoint_d']) for t, eta, _ in tw.truth if t >= 5.0]
    b_ne, b_d = BOUNDS[controller]
    assert ne[-1] < b_ne, f'{controller}: N-E error {ne[-1]:.3f} m after {T_END - 5} s of DP'
    assert dd[-1] < b_d, f'{controller}: depth error {dd[-1]:.3f} m'
    # converging, not just bounded: the final error is below the peak
    assert ne[-1] <= 0.9 * max(ne) or max(ne) < 0.1


def test_setpoint_change_converges_and_dp_off_zeroes_thrust(twin_kit):
    """Station keeping (field noise, seed 3, EKF in the loop): a new setpoint at 10 s is reached
    by 110 s, DP off then commands 0 (was on the graph through the operator CLI, which
    test_closed_loop.py still drives)."""
    t_sp, t_off = 10.0, 110.0
    E = mission.Event
    tw = twin_kit.run(
        t_off + 2.0,
        noise='field',
        seed=3,
        events=[E(t_sp, 'setpoint', (2.0, -1.0, 6.0, 45.0)), E(t_off, 'disable')],
    )
    t, eta, _ = [r for r in tw.truth if r[0] < t_off][-1]
    assert t >= t_off - 0.05
    dist = math.dist(eta[:3], [2.0, -1.0, 6.0])
    dyaw = math.degrees(abs(wrap_angle_array(eta[3] - math.radians(45.0))))
    assert dist < 0.2, f'position error {dist:.3f} m'
    assert dyaw < 2.0, f'heading error {dyaw:.2f} deg'
    before = [u for tc, u in tw.cmds if tc < t_off]
    assert np.max(np.abs(before[-1])) > 0.01  # really holding against the current
    after = [(tc, u) for tc, u in tw.cmds if tc >= t_off + 1.0]
    assert after, 'no thruster commands after dp off'
    assert all(np.all(u == 0.0) for _, u in after)
    assert tw.op.dp_state.get('mode') == 'off'


def test_dead_thruster_turns_to_a_holdable_heading(twin_kit, tmp_path):
    """Fault heading: thruster 1 dies at t = 30 s in the station-keeping scenario (50/50 N
    current, field noise) and the sim flags it on thrusters/health. At the held heading 0 the
    three thrusters left cannot hold the current; the controller turns the setpoint heading into
    a holdable sector (about 49..98 deg: about 64 deg, 15 deg inside) and the vehicle keeps
    station there (was a launcher run; test_fault_heading_launch.py keeps the launcher's log)."""
    trace = tmp_path / 't.csv'
    tw = twin_kit.run(
        120.0,
        noise='field',
        seed=1,
        faults=['thruster_dead:1@30'],
        thruster_health=True,
        trace=trace,
    )
    turns = [text for _, text in tw.logs if 'so that the thrusters left hold the current' in text]
    assert len(turns) == 1, tw.logs
    head = turns[0].split(': heading ', 1)
    assert head[0] == 'thruster_1 dead', turns
    h0, h = (float(x) for x in head[1].split(' deg', 1)[0].split(' -> '))
    # the estimate after 25 s of DP is close to the 50/50 N current: about 15 deg inside 49
    assert abs(h0) < 2.0 and 60.0 <= h <= 68.0, turns
    rep = tw.op.report('adaptive-backstepping')
    assert rep['ne_mean_m'] < 0.15, rep
    rows = list(csv.DictReader(trace.open()))
    late = [row for row in rows if float(row['t']) >= 90.0]
    assert late
    for row in late:
        # the setpoint heading moved into the sector, the vehicle holds it and the position
        assert abs(math.degrees(float(row['sp_psi'])) - h) < 0.01  # trace precision
        psi = math.degrees(float(row['psi']))
        assert 49.0 <= psi <= 98.0, psi
        ne = math.hypot(float(row['n']) - float(row['sp_n']), float(row['e']) - float(row['sp_e']))
        assert ne < 0.3, (row['t'], ne)
    # the position setpoint did not move
    first = next(row for row in rows if float(row['t']) >= 20.0)
    assert float(late[-1]['sp_n']) == float(first['sp_n'])
    assert float(late[-1]['sp_e']) == float(first['sp_e'])


def test_dead_thruster_flagged_keeps_station(twin_kit):
    """Thruster 2 (horizontal) dies at t = 5 s and the sim flags it on thrusters/health: the
    allocator re-allocates over the other five, commands 0 to thruster 2, and the vehicle keeps
    station in the 50/50 N current (was on the graph; test_thruster_faults.py keeps the input
    checks of the health message and the fault parameter)."""
    tw = twin_kit.run(
        60.0, noise='field', seed=1, faults=['thruster_dead:2@5'], thruster_health=True
    )
    assert tw.alloc.health == 'thruster_2 dead'
    late = [u for t, u in tw.cmds if t >= 5.1]
    assert late and all(u[1] == 0.0 for u in late)  # command 0 to the dead thruster
    assert tw.sim.plant.thrust[1] == 0.0
    rep = tw.op.recorder.report(tw.op.scenario.metrics_from_s)
    assert rep['samples'] > 1000
    assert rep['ne_mean_m'] < 0.15, rep
    assert rep['heading_rms_deg'] < 2.0, rep


# ---------------------------------------------------------------- gain recovery
HOLD_NE_M = 0.3
HOLD_YAW_DEG = 5.0
T_CHANGE = 20.0  # the worst gain is set here (held since 5 s)
EXCURSION_S = 5.0
RECOVERY_S = 60.0
WINDOW_S = 5.0  # the hold is judged over the last WINDOW_S of the recovery


def _errors(tw, t0, t1):
    """Worst N-E (m) and heading (deg) error of the ground truth in [t0, t1] against the
    controller's setpoint."""
    sp = tw.ctl.eta_r
    ne, yaw = 0.0, 0.0
    n = 0
    for t, eta, _ in tw.truth:
        if t0 <= t <= t1:
            n += 1
            ne = max(ne, math.hypot(eta[0] - sp[0], eta[1] - sp[1]))
            yaw = max(yaw, math.degrees(abs(wrap_angle_array(eta[3] - sp[3]))))
    assert n > 0, 'no ground truth in the window'
    return ne, yaw


#: K2 (K2_MAX) recovers as well (measured: 0.076 m, 0.33 deg after 60 s; 0.03 m, 0.22 deg
#: without the reset)
@pytest.mark.parametrize('name,worst', [('gamma', GAMMA_MAX), ('K1', K1_MAX)])
def test_worst_accepted_gain_for_5_s_then_default_holds_again(twin_kit, name, worst):
    """A gain change never leaves the law in a state it cannot recover from: the station
    keeping (field noise, seed 3, EKF in the loop) holds, the worst value the controller accepts
    (its upper bound in every entry) is set for 5 sim-s as the controller's parameter (what
    `ros2 param set` sets; a value above it is refused), then the default again: 60 sim-s later
    the vehicle holds its setpoint again (N-E error < 0.3 m, heading error < 5 deg over the last
    5 s). Measured before the bounds and the reset on a gain change: gamma 1e12 for 5 s left
    128-146 deg of heading error a minute later (wound-up estimates inside the projection box,
    the yaw entries adapting at 0.5), and even gamma 1e4 left 1.3 m and a heading swinging by
    15-135 deg. Was on the graph through SetParameters (tests/graph/test_parameters.py keeps the
    service's range checks and a gain change at run time)."""
    E = mission.Event
    default = []
    t1 = T_CHANGE + 0.1 + EXCURSION_S  # the default restored

    def events(values):
        default.extend(values[c.NODE_CONTROLLER][name])
        return [
            E(T_CHANGE, 'param', ((name, [worst * 10.0] * len(default)),)),
            E(T_CHANGE + 0.1, 'param', ((name, [worst] * len(default)),)),  # the worst accepted
            E(t1, 'param', ((name, list(default)),)),
        ]

    tw = twin_kit.run(t1 + RECOVERY_S, noise='field', seed=3, events=events)
    ne, yaw = _errors(tw, T_CHANGE - WINDOW_S, T_CHANGE)
    assert ne < HOLD_NE_M and yaw < HOLD_YAW_DEG, f'not holding before: {ne:.3f} m {yaw:.2f} deg'
    (t_a, _, ok_a, why_a), (t_b, _, ok_b, why_b), (t_c, _, ok_c, why_c) = tw.op.outcomes
    assert (t_a, t_b, t_c) == (T_CHANGE, T_CHANGE + 0.1, t1)
    assert not ok_a and 'above the maximum' in why_a, why_a
    assert ok_b, why_b
    assert ok_c, why_c
    assert tw.ctl.params[name] == default
    ne, yaw = _errors(tw, t1 + RECOVERY_S - WINDOW_S, t1 + RECOVERY_S)
    print(
        f'{name} = {worst:g} for {EXCURSION_S:g} s, then the default: after {RECOVERY_S:g} s '
        f'N-E error {ne:.3f} m, heading error {yaw:.2f} deg'
    )
    assert ne < HOLD_NE_M, f'{name}: N-E error {ne:.3f} m {RECOVERY_S:g} s after the restore'
    assert yaw < HOLD_YAW_DEG, f'{name}: heading error {yaw:.2f} deg after the restore'
    assert np.all(np.isfinite(tw.ctl.law.estimates))
