"""The simulator's pure core (rov_sim/core.py, no rclpy): frames in publish order, the command
hold, timeout and ack rule, command rejection, run-time parameters and faults switching on."""

import subprocess
import sys

import numpy as np
import pytest

from rov_msgs_py import contract as c
from rov_msgs_py.vehicle import load_vehicle
from rov_sim.core import NS, Event, Frame, Sample, SimCore, sample_of
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.sensors import SensorSuite
from rov_sim.sim_params import SPECS, default_config

U = np.array([0.3, 0.3, 0.3, 0.3, 0.45, 0.45])


def _core(**cfg):
    return SimCore(dict(noise='none', **cfg))


def _ns(t):
    return int(round(t * NS))


def test_imports_no_rclpy():
    code = (
        'import sys, rov_sim.core, rov_sim.sim_params; '
        'sys.exit(any(m.split(".")[0] == "rclpy" for m in sys.modules))'
    )
    assert subprocess.run([sys.executable, '-c', code]).returncode == 0


def test_default_config_is_the_param_list():
    cfg = default_config()
    assert list(cfg) == [s.name for s in SPECS]
    assert cfg['dt'] == 0.01 and cfg['frame_period_s'] == 0.02 and cfg['faults'] == ['']
    cfg['initial_pose'].append(1.0)  # a copy: the declared default stays
    assert default_config()['initial_pose'] == [0.0, 0.0, 5.0, 0.0]


def test_frames_equal_the_plant_and_sensors_stepped_by_hand():
    """Field noise, a held command: every frame's truth and every sample (value, stamp) equal
    a Paper4DofPlant and a SensorSuite stepped dt at a time, sensors sampled after each step."""
    core = SimCore(dict(noise='field', seed=4))
    plant = Paper4DofPlant(load_vehicle(), [50.0, 50.0, 0.0, 0.0], [0.0, 0.0, 5.0, 0.0])
    suite = SensorSuite('field', 4)
    got, want = [], []

    def sample(t):
        ms = suite.sample(t, plant.eta, plant.nu) if t >= suite.next_event_ns else []
        order = sorted(ms, key=lambda m: c.SENSOR_FUSION_ORDER.index(m.name))
        return [sample_of(m) for m in order]

    f = core.first_frame()
    got += f.sensors
    want += sample(0)
    for k in range(1, 301):  # 6 s: latent and dropped USBL fixes included
        core.on_command(core.t_ns, U)
        f = core.frame()
        for subs in f.substep_sensors:
            got += subs
        got += f.sensors
        for j in (2 * k - 1, 2 * k):
            plant.step(0.01, U)
            want += sample(j * 10_000_000)
        assert f.t_ns == k * 20_000_000
        np.testing.assert_array_equal(f.truth.eta, plant.eta)
        np.testing.assert_array_equal(f.truth.nu, plant.nu)
    assert len(got) == len(want) > 100
    for a, b in zip(got, want):
        assert (a.name, a.t_ns) == (b.name, b.t_ns)
        for x, y in zip(a.values, b.values):
            np.testing.assert_array_equal(x, y)
    assert core.frames == 301 and core.steps == 600 and core.stale_steps == 0


def test_publish_order_and_stamps():
    """dt 0.03 s, frames of 0.09 s: the sensors due at the inner steps (10 Hz depth and compass,
    5 Hz DVL) come before the frame's own, each list in the contract's fusion order, stamped in
    integer ns; frame 0 carries all four sensors and no inner steps."""
    core = _core(dt=0.03, frame_period_s=0.09)
    f0 = core.first_frame()
    assert isinstance(f0, Frame) and f0.t_ns == 0 and f0.substep_sensors == []
    assert [s.name for s in f0.sensors] == list(c.SENSOR_FUSION_ORDER)
    assert all(s.t_ns == 0 for s in f0.sensors)
    np.testing.assert_array_equal(f0.truth.eta, [0.0, 0.0, 5.0, 0.0])
    assert f0.truth.quaternion is None and f0.truth.rates is None
    np.testing.assert_array_equal(f0.applied, np.zeros(6))
    got = []
    for _ in range(8):
        f = core.frame()
        assert type(f.t_ns) is int and f.health is None and f.events == []
        got.append(
            (
                f.t_ns,
                [[(s.name, s.t_ns) for s in subs] for subs in f.substep_sensors],
                [(s.name, s.t_ns) for s in f.sensors],
            )
        )
    ms = 1_000_000
    assert got[1] == (180 * ms, [[('depth', 120 * ms), ('compass', 120 * ms)], []], [])
    assert got[2] == (
        270 * ms,
        [[('depth', 210 * ms), ('compass', 210 * ms), ('dvl', 210 * ms)], []],
        [],
    )
    assert got[7] == (720 * ms, [[], []], [('depth', 720 * ms), ('compass', 720 * ms)])
    depth = f0.sensors[1]
    assert isinstance(depth, Sample) and depth.name == 'depth' and len(depth.values) == 2
    assert depth.values == (5.0, depth.values[1]) and isinstance(depth.values[1], float)


def test_six_dof_truth_has_the_attitude():
    f = _core(plant='6dof').first_frame()
    assert len(f.truth.quaternion) == 4 and len(f.truth.rates) == 2
    assert 'current velocity NED' in _core(plant='6dof').current_text()


def test_ack_rule():
    core = _core()
    assert not core.on_command(0, U)  # before frame 0 nothing is an ack
    core.first_frame()
    assert core.on_command(0, U)  # stamped at t_k
    core.frame()
    assert not core.on_command(10_000_000, U)  # older than t_k = 20 ms
    assert core.on_command(20_000_000, U)
    assert core.on_command(10 * NS, U)  # from the future: an ack as well
    assert core.accepted_commands == 5


def test_command_timeout():
    """The held command drives the plant until it is older than command_timeout_s, then zero;
    a future stamp ages from its arrival."""
    core = _core(command_timeout_s=0.1)
    core.first_frame()
    core.on_command(0, U)
    thrust = core.vehicle.normalized_to_thrust(U)
    while core.t_ns < _ns(0.1):
        core.frame()
        np.testing.assert_array_equal(core.plant.thrust, thrust)
    assert core.stale_steps == 0
    core.frame()  # steps at 0.10 (age 0.1 s, still fresh) and 0.11 (stale)
    np.testing.assert_array_equal(core.plant.thrust, np.zeros(6))
    assert core.stale_steps == 1
    np.testing.assert_array_equal(core.frame().applied, np.zeros(6))
    assert core.stale_steps == 3
    core.on_command(_ns(100.0), U)  # a wrong clock: the age counts from now (0.14 s)
    assert core.command_ns == core.t_ns == _ns(0.14)
    for _ in range(5):
        core.frame()
    np.testing.assert_array_equal(core.plant.thrust, thrust)
    for _ in range(2):
        core.frame()
    np.testing.assert_array_equal(core.plant.thrust, np.zeros(6))


def test_no_command_is_zero_thrust():
    core = _core()
    core.first_frame()
    for _ in range(3):
        core.frame()
    assert core.stale_steps == core.steps == 6
    np.testing.assert_array_equal(core.plant.thrust, np.zeros(6))


def test_rejected_command_keeps_the_last_good_one():
    core = _core()
    core.first_frame()
    core.on_command(0, U)
    ev = core.reject_command('thruster command has 5 efforts, expected 6')
    assert ev == Event(
        'warning',
        'rejected thruster command (thruster command has 5 efforts, expected 6); keeping the '
        'last good one',
        1.0,
    )
    assert core.rejected_commands == 1 and core.accepted_commands == 1
    np.testing.assert_array_equal(core.command, U)


def test_thruster_fault_switches_on_with_health():
    core = _core(
        faults=['thruster_dead:2@0.1', 'thruster_efficiency:3=0.5@0.2+0.1'],
        publish_thruster_health=True,
        command_timeout_s=60.0,
    )
    assert core.init_events == [
        Event('warning', 'faults scheduled: thruster_dead:2@0.1, thruster_efficiency:3=0.5@0.2+0.1')
    ]
    f = core.first_frame()
    np.testing.assert_array_equal(f.health[0], np.ones(6))  # the healthy state, once
    core.on_command(0, U)
    ok = core.vehicle.normalized_to_thrust(U)
    frames = [core.frame() for _ in range(20)]  # to 0.4 s
    published = [(fr.t_ns, fr.health[0].tolist()) for fr in frames if fr.health is not None]
    assert published == [
        (_ns(0.1), [1.0, 0.0, 1.0, 1.0, 1.0, 1.0]),
        (_ns(0.2), [1.0, 0.0, 0.5, 1.0, 1.0, 1.0]),
        (_ns(0.3), [1.0, 0.0, 1.0, 1.0, 1.0, 1.0]),
    ]
    ev = frames[4].events
    assert ev == [
        Event('info', 'thrusters/health published: effort [1.0, 0.0, 1.0, 1.0, 1.0, 1.0]')
    ]
    assert core.plant.thrust[1] == 0.0
    np.testing.assert_array_equal(np.delete(core.plant.thrust, 1), np.delete(ok, 1))


def test_health_not_published_unflagged():
    core = _core(faults=['thruster_dead:2@0'])
    core.on_command(0, U)
    assert core.first_frame().health is None
    assert core.frame().health is None
    assert core.plant.thrust[1] == 0.0


def test_sensor_fault_at_run_time():
    """faults set at run time: USBL lost from 1 s, back at 2 s; cleared: 'faults: none'."""
    core = _core()
    assert core.init_events == [] and core.faults is None
    core.first_frame()
    ev = core.set_param('faults', ['usbl_lost@1+1'])
    assert ev == [Event('warning', 'faults scheduled: usbl_lost@1+1')]
    usbl = []
    while core.t_ns < _ns(3.0):
        f = core.frame()
        usbl += [s.t_ns for subs in f.substep_sensors for s in subs if s.name == 'usbl']
        usbl += [s.t_ns for s in f.sensors if s.name == 'usbl']
    assert usbl == [_ns(2.0), _ns(3.0)]
    assert core.set_param('faults', ['']) == [Event('info', 'faults: none')]
    assert core.faults.faults == []


def test_current_parameters():
    core = _core()
    ev = core.set_param('current_force_ned', [10.0, -5.0, 0.0, 0.0])
    assert ev == [Event('info', 'current force NED set to [10.0, -5.0, 0.0, 0.0]')]
    np.testing.assert_array_equal(core.plant.tau_c_ned, [10.0, -5.0, 0.0, 0.0])
    assert core.set_param('current_velocity_ned', [0.1, 0.0, 0.0]) == []  # paper4dof: unused
    six = _core(plant='6dof', current_from_force=False, current_gm_sigma=0.0)
    ev = six.set_param('current_velocity_ned', [0.1, 0.2, 0.0])
    assert ev == [Event('info', 'current velocity NED set to [0.1, 0.2, 0.0] m/s')]
    np.testing.assert_allclose(six.plant.current_velocity_ned, [0.1, 0.2, 0.0])
    assert six.set_param('current_force_ned', [1.0, 0.0, 0.0, 0.0]) == []


@pytest.mark.parametrize('plant', ['paper4dof', '6dof'])
def test_turning_current(plant):
    core = _core(
        plant=plant,
        current_turn_rate_deg_s=90.0,
        current_gm_sigma=0.0,
        current_from_force=False,
        current_velocity_ned=[0.2, 0.0, 0.0],
    )
    core.first_frame()
    while core.t_ns < _ns(1.0):
        core.frame()
    core.frame()  # its first step turns the current to the frame time, 1 s: 90 deg
    if plant == '6dof':  # the velocity: North -> East
        np.testing.assert_allclose(core.plant.current_velocity_ned, [0.0, 0.2, 0.0], atol=1e-12)
    else:  # the force [50, 50]
        np.testing.assert_allclose(core.plant.tau_c_ned, [-50.0, 50.0, 0.0, 0.0], atol=1e-9)
