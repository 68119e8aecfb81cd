"""LeanExecutor (rov_msgs_py.executor) runs the graph exactly like rclpy's
SingleThreadedExecutor."""

from rov_bringup import mission, suite


def _run(lean: bool, t_end: float = 12.0):
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(
        sc, suite.scenario_overrides(sc, noise='field', seed=5, speed=0.0), lean_executor=lean
    )
    try:
        assert type(s.executor).__name__ == ('LeanExecutor' if lean else 'SingleThreadedExecutor')
        assert s.spin_until_sim_time(t_end, wall_timeout_s=120)
        return [row[:5] for row in s.operator.trace], s.operator.dp_state.get('mode')
    finally:
        s.close()


def test_lean_executor_gives_the_same_closed_loop():
    lean, mode_lean = _run(True)
    stock, mode_stock = _run(False)
    assert mode_lean == mode_stock == 'dp'
    n = min(len(lean), len(stock))
    assert n > 100
    assert lean[:n] == stock[:n]
