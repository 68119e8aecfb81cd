"""The executors of rov_msgs_py.executor run the graph deterministically and alike.

- The default (the EventsExecutor) gives the same closed loop at --speed 0 and --speed 1 and
  run after run: lockstep makes the run independent of wall time.
- The LeanExecutor runs the graph exactly (bit for bit) like rclpy's SingleThreadedExecutor.
- The EventsExecutor runs callbacks in arrival order where the wait-set executors run a node's
  /clock first. Since the sim publishes a frame's sensors in the filter's same-stamp order
  (contract SENSOR_FUSION_ORDER), that no longer changes what the filter computes: the same
  closed loop bit for bit (it used to differ below a millimetre).
"""

import json

import numpy as np
import pytest

from rov_bringup import mission, suite
from rov_msgs_py.executor import default_executor_kind, executor_kind


def _run(executor=None, speed=0.0, t_end=12.0):
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(
        sc, suite.scenario_overrides(sc, noise='field', seed=5, speed=speed), executor=executor
    )
    try:
        kind = executor_kind(s.executor)
        assert kind == (executor or default_executor_kind())
        assert s.spin_until_sim_time(t_end, wall_timeout_s=120)
        return [row[:5] for row in s.operator.trace], s.operator.dp_state.get('mode'), kind
    finally:
        s.close()


@pytest.fixture(scope='module')
def run12():
    """The 12 s runs shared by the tests (the same configuration is not run twice, but for the
    determinism check's repeat): executor kind -> (trace rows, mode, kind) at --speed 0."""
    made = {}

    def get(executor):
        if executor not in made:
            made[executor] = _run(executor)
        return made[executor]

    return get


def test_default_executor_is_the_events_executor_and_deterministic(run12):
    fast, mode_fast, kind = run12(None)
    assert kind == 'events'
    real, mode_real, _ = _run(None, speed=1.0)
    again, _, _ = _run(None, speed=0.0)  # a second run of the same: deterministic
    assert mode_fast == mode_real == 'dp'
    n = min(len(fast), len(real), len(again))
    assert n > 100
    assert fast[:n] == real[:n] == again[:n]


def test_lean_executor_gives_the_same_closed_loop_as_rclpys(run12):
    lean, mode_lean, _ = run12('lean')
    stock, mode_stock, _ = run12('stock')
    assert mode_lean == mode_stock == 'dp'
    n = min(len(lean), len(stock))
    assert n > 100
    assert lean[:n] == stock[:n]


def test_events_executor_gives_the_closed_loop_of_rclpys_executor(run12):
    ev, mode_ev, kind = run12(None)  # the default's run (the events executor)
    assert kind == 'events'
    stock, mode_stock, _ = run12('stock')
    assert mode_ev == mode_stock == 'dp'
    n = min(len(ev), len(stock))
    assert n > 100
    a, b = np.array(ev[:n], dtype=float), np.array(stock[:n], dtype=float)
    np.testing.assert_array_equal(a[:, 0], b[:, 0])  # the same sample times
    np.testing.assert_array_equal(a, b)  # and the same N, E, D, heading, to the bit


def test_callback_times_are_recorded_per_node_and_change_nothing(tmp_path, monkeypatch):
    """ROV_CALLBACK_TIMES_DIR (scripts/bench_graph.py's per-node breakdown): every node of the
    suite writes each callback's call times when destroyed; the closed loop is the untimed
    one's."""
    plain, _, _ = _run(None, t_end=4.0)
    monkeypatch.setenv('ROV_CALLBACK_TIMES_DIR', str(tmp_path))
    timed, _, _ = _run(None, t_end=4.0)
    n = min(len(plain), len(timed))
    assert n > 30 and plain[:n] == timed[:n]
    files = {p.stem: json.loads(p.read_text()) for p in tmp_path.glob('*.json')}
    assert {'sim', 'ekf', 'dp_controller', 'thrust_allocator', 'operator'} <= set(files)
    cmd = files['sim']['thrusters/command _on_cmd']
    assert 190 <= len(cmd) <= 210  # one command per 20 ms frame of the 4 sim-s
    assert all(isinstance(t, int) and t > 0 for t in cmd)
    assert any(k.startswith('sensors/usbl') for k in files['ekf'])
    cpu = files['sim.cpu']['thrusters/command _on_cmd']  # and the thread's CPU time of each
    assert len(cpu) == len(cmd) and all(isinstance(t, int) and t >= 0 for t in cpu)
    assert sum(cpu) <= sum(cmd) * 1.05  # a thread runs at most the wall time it is in
