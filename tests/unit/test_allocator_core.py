"""AllocatorCore (rov_dp_controller/allocator_core.py): the allocator node's decisions without
ROS: the DP gate, the wrench path, the idle / watchdog / hold ack, the thruster gate (that it
imports no ROS: test_package_deps.PURE_MODULES)."""

import numpy as np
import pytest

from rov_dp_controller.allocation import AllocationPipeline
from rov_dp_controller.allocator_core import AllocatorCore
from rov_dp_controller.allocator_params import allocator_specs

MS = 1_000_000
FRAME = 20 * MS


def _core(**over):
    p = {s.name: s.default for s in allocator_specs()}
    p.update(over)
    return AllocatorCore(p)


def test_dp_off_acks_every_wrench_with_zero_thrust():
    a = _core()
    assert not np.any(a.on_dp_enabled(False, 0).u)
    out = a.on_wrench(FRAME, FRAME, 0.02, np.array([300.0, 0.0, 0.0, 0.0]))
    assert out.stamp_ns == FRAME and not np.any(out.u)
    assert a.on_timer(2 * FRAME) is None  # the controller's zero wrenches ack the frames


def test_wrench_path_is_the_pipeline():
    a = _core()
    a.on_dp_enabled(True, 0)
    ref = AllocationPipeline(a.alloc, 1.5, [2000.0, 2000.0, 2000.0, 1000.0])
    for k in range(1, 30):
        tau = np.array([100.0 * np.sin(k), 50.0, -20.0, 5.0])
        out = a.on_wrench(k * FRAME, k * FRAME, k * 0.02, tau)
        u, tau_ach, reason = ref.step(k * 0.02, tau)
        assert reason is None
        assert np.array_equal(out.u, u) and np.array_equal(out.tau, tau_ach)
    assert a.active


def test_idle_timer_acks_before_any_wrench_and_watchdog_zeroes():
    a = _core()
    a.on_dp_enabled(True, 0)
    out = a.on_timer(FRAME)
    assert out is not None and out.stamp_ns == FRAME and not np.any(out.u)
    a.on_wrench(2 * FRAME, 2 * FRAME, 0.04, np.array([300.0, 0.0, 0.0, 0.0]))
    assert a.on_timer(3 * FRAME) is None  # fresh: this frame's wrench comes
    late = 2 * FRAME + int(0.41e9)
    out = a.on_timer(late)
    assert out is not None and not np.any(out.u) and not a.active


def test_a_paused_wrench_input_is_held_with_the_last_command_on_sim_time():
    tau = np.array([300.0, 0.0, 0.0, 0.0])
    for hold_acks in (True, False):
        a = _core()
        a.hold_acks = hold_acks  # False: system time, never repeated to the thrusters
        a.on_dp_enabled(True, 0)
        a.on_timer(FRAME)
        a.on_wrench(2 * FRAME, 2 * FRAME, 0.04, tau)  # the slew's first sample: zero
        last = a.on_wrench(3 * FRAME, 3 * FRAME, 0.06, tau)
        assert np.any(last.u)
        assert a.on_timer(4 * FRAME) is None  # the wrench of the previous tick is here
        held = a.on_timer(5 * FRAME)  # none stamped at or after the previous tick (4 FRAME)
        if not hold_acks:
            assert held is None and a.holds == 0
            continue
        assert held is not None and held.stamp_ns == 5 * FRAME
        assert np.array_equal(held.u, last.u) and a.holds == 1


def test_the_gate_zeroes_at_once_and_bad_wrenches_give_zero():
    a = _core()
    a.on_dp_enabled(True, 0)
    a.on_wrench(FRAME, FRAME, 0.02, np.array([300.0, 0.0, 0.0, 0.0]))
    assert np.any(a.on_wrench(2 * FRAME, 2 * FRAME, 0.04, np.array([300.0, 0, 0, 0])).u)
    out = a.set_thrusters_enabled(False, 2 * FRAME)
    assert out is not None and not np.any(out.u) and not a.thrusters_enabled
    assert not np.any(a.on_wrench(3 * FRAME, 3 * FRAME, 0.06, np.array([300.0, 0, 0, 0])).u)
    assert a.set_thrusters_enabled(True, 3 * FRAME) is None
    bad = a.on_wrench(3 * FRAME, 3 * FRAME, 0.06, np.array([np.nan, 0.0, 0.0, 0.0]))
    assert not np.any(bad.u)
    assert not np.any(a.on_wrench(4 * FRAME, 4 * FRAME, error='undecodable').u)


def test_health_reallocates_and_a_bad_one_is_counted():
    a = _core()
    a.on_health([1.0, 1.0, 0.0, 1.0, 1.0, 1.0], [0.0] * 6)
    assert a.health != 'healthy' and a.alloc is not a.pipe.alloc
    a.on_health([1.0, 1.0, 2.0, 1.0, 1.0, 1.0], [0.0] * 6)
    assert a.rejected_health == 1 and a.health != 'healthy'
    a.on_health([1.0] * 6, [0.0] * 6)
    assert a.health == 'healthy'


def test_lag_model_needs_a_six_dof_vehicle(tmp_path):
    import yaml

    from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

    d = yaml.safe_load(open(DEFAULT_VEHICLE_FILE))
    d.pop('six_dof', None)
    f = tmp_path / 'v.yaml'
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ValueError, match='six_dof'):
        _core(vehicle_file=str(f), thruster_lag_model=True)
