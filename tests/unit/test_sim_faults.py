"""Fault injection of the simulator (rov_sim/faults.py): spec parsing and each kind's effect, and
the plants' thrust gain."""

import math

import numpy as np
import pytest

from rov_msgs_py.vehicle import load_vehicle
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.faults import (
    KINDS,
    NS,
    Fault,
    FaultInjector,
    check_faults,
    parse_fault,
    parse_faults,
)
from rov_sim.plant6dof import SixDofPlant
from rov_sim.sensors.base import Measurement

VEH = load_vehicle()


def _ns(t):
    return int(round(t * NS))


# ------------------------------------------------------------------ parsing
@pytest.mark.parametrize(
    'spec, fault',
    [
        ('thruster_dead:3@20', Fault('thruster_dead', 2, 20.0, math.inf, 0.0)),
        ('thruster_stuck:2=0.5@20+10', Fault('thruster_stuck', 1, 20.0, 10.0, 0.5)),
        ('thruster_efficiency:1=0.5@0', Fault('thruster_efficiency', 0, 0.0, math.inf, 0.5)),
        ('usbl_lost@30+20', Fault('usbl_lost', None, 30.0, 20.0, 0.0)),
        ('usbl_multipath=5@30+10', Fault('usbl_multipath', None, 30.0, 10.0, 5.0)),
        ('usbl_multipath:90=5@30+10', Fault('usbl_multipath', 90.0, 30.0, 10.0, 5.0)),
        ('dvl_lost@30+10', Fault('dvl_lost', None, 30.0, 10.0, 0.0)),
        ('compass_step=-10@30', Fault('compass_step', None, 30.0, math.inf, -10.0)),
        ('depth_stuck@30', Fault('depth_stuck', None, 30.0, math.inf, 0.0)),
        ('clock_offset:usbl=0.5@30', Fault('clock_offset', 'usbl', 30.0, math.inf, 0.5)),
        ('transport_loss=20@0', Fault('transport_loss', None, 0.0, math.inf, 20.0)),
        (' transport_loss:dvl=20@1.5e1 ', Fault('transport_loss', 'dvl', 15.0, math.inf, 20.0)),
    ],
)
def test_parse_and_round_trip(spec, fault):
    f = parse_fault(spec)
    assert f == fault
    assert parse_fault(f.spec()) == f


def test_every_kind_parses():
    examples = {
        'thruster_dead': 'thruster_dead:1@1',
        'thruster_stuck': 'thruster_stuck:1=-1@1',
        'thruster_efficiency': 'thruster_efficiency:6=1@1',
        'usbl_lost': 'usbl_lost@1',
        'usbl_multipath': 'usbl_multipath=5@1',
        'usbl_spoof': 'usbl_spoof:45=30@1+10',
        'dvl_lost': 'dvl_lost@1',
        'compass_step': 'compass_step=10@1',
        'depth_stuck': 'depth_stuck@1',
        'clock_offset': 'clock_offset:depth=-0.2@1',
        'transport_loss': 'transport_loss=100@1',
        'dvlf_beam_lost': 'dvlf_beam_lost:4@1+2',
        'dvlf_lost': 'dvlf_lost@1',
    }
    assert set(examples) == set(KINDS)
    assert [f.kind for f in parse_faults(list(examples.values()))] == list(examples)


@pytest.mark.parametrize(
    'spec, why',
    [
        ('thruster_dead@20', 'thruster 1..6'),
        ('thruster_dead:7@20', 'thruster 1..6'),
        ('thruster_dead:0@20', 'thruster 1..6'),
        ('thruster_dead:3=1@20', 'takes no value'),
        ('thruster_stuck:3@20', 'needs a value'),
        ('thruster_stuck:3=1.5@20', 'outside'),
        ('thruster_efficiency:3=-0.1@20', 'outside'),
        ('usbl_lost:dvl@20', 'takes no target'),
        ('clock_offset=0.5@20', 'needs a sensor'),
        ('transport_loss:gps=5@0', 'unknown sensor'),
        ('transport_loss=101@0', 'outside'),
        ('thruster_gone:3@20', 'unknown kind'),
        ('thruster_dead:3', 'not of the form'),
        ('thruster_dead:3@-5', 'start must be'),
        ('dvl_lost@5+0', 'duration must be > 0'),
        ('usbl_multipath=nan@5', 'not of the form'),
    ],
)
def test_bad_specs_rejected_with_reason(spec, why):
    with pytest.raises(ValueError, match=why):
        parse_fault(spec)
    reason = check_faults(['dvl_lost@1', spec])
    assert reason is not None and why in reason


def test_empty_list_means_no_fault():
    assert parse_faults(['']) == []
    assert check_faults(['']) is None
    assert FaultInjector.from_specs(['', '  ']).faults == []


# ------------------------------------------------------------------ thrusters
def test_thruster_state_windows_and_combination():
    inj = FaultInjector.from_specs(
        [
            'thruster_dead:1@10+5',
            'thruster_efficiency:2=0.5@10',
            'thruster_efficiency:2=0.5@20',
            'thruster_stuck:3=0.5@10',
            'thruster_stuck:4=-0.3@10',
            'thruster_dead:4@10',
        ]
    )
    g, stuck, us = inj.thruster_state(_ns(9.99))
    np.testing.assert_array_equal(g, np.ones(6))
    assert not stuck.any()
    g, stuck, us = inj.thruster_state(_ns(10.0))
    np.testing.assert_array_equal(g, [0.0, 0.5, 1.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(stuck, [False, False, True, True, False, False])
    g, _, _ = inj.thruster_state(_ns(15.0))  # the dead window has ended
    np.testing.assert_array_equal(g, [1.0, 0.5, 1.0, 0.0, 1.0, 1.0])
    g, _, _ = inj.thruster_state(_ns(25.0))  # efficiencies multiply
    assert g[1] == 0.25
    u = np.full(6, 0.2)
    np.testing.assert_array_equal(inj.apply_command(_ns(9.0), u), u)
    np.testing.assert_array_equal(inj.apply_command(_ns(11.0), u), [0.2, 0.2, 0.5, -0.3, 0.2, 0.2])
    effort, st = inj.health(_ns(11.0))
    np.testing.assert_array_equal(effort, [0.0, 0.5, 0.0, 0.0, 1.0, 1.0])
    np.testing.assert_array_equal(st, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0])  # dead wins over stuck


def test_apply_command_without_stuck_returns_the_same_array():
    inj = FaultInjector.from_specs(['thruster_dead:1@0'])
    u = np.full(6, 0.3)
    assert inj.apply_command(0, u) is u


@pytest.mark.parametrize('plant_cls', [Paper4DofPlant, SixDofPlant])
def test_plant_thrust_gain(plant_cls):
    def run(gain, u):
        p = plant_cls(VEH) if plant_cls is Paper4DofPlant else plant_cls(VEH, seed=1)
        if gain is not None:
            p.set_thrust_gain(gain)
        for _ in range(300):
            p.step(0.01, np.asarray(u, dtype=float))
        return p

    u = np.array([0.4, 0.4, 0.4, 0.4, 0.3, 0.3])
    ref = run(None, u)
    ones = run(np.ones(6), u)
    np.testing.assert_array_equal(ones.thrust, ref.thrust)  # gain 1 = unfaulted, exactly
    np.testing.assert_array_equal(ones.eta, ref.eta)
    g = np.array([0.0, 0.5, 1.0, 1.0, 1.0, 0.0])
    p = run(g, u)
    np.testing.assert_allclose(p.thrust, ref.thrust * g, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError):
        p.set_thrust_gain([2.0] * 6)
    p.set_thrust_gain(None)
    for _ in range(300):
        p.step(0.01, u)
    np.testing.assert_allclose(p.thrust, ref.thrust, rtol=1e-9)


# ------------------------------------------------------------------ sensors
def _m(name, t, value):
    return Measurement(name, _ns(t), np.asarray(value, dtype=float), np.array([0.1]))


def test_lost_sensors_are_dropped_in_their_window():
    inj = FaultInjector.from_specs(['usbl_lost@10+5', 'dvl_lost@12+1'])
    ms = [_m('usbl', 9.0, [1, 2, 3]), _m('usbl', 10.0, [1, 2, 3]), _m('dvl', 12.5, [0, 0, 0])]
    out = inj.apply_sensors(ms)
    assert [(m.name, m.t_ns) for m in out] == [('usbl', _ns(9.0))]
    out = inj.apply_sensors([_m('usbl', 15.0, [1, 2, 3]), _m('dvl', 13.0, [0, 0, 0])])
    assert len(out) == 2
    assert inj.dropped['usbl'] == 1 and inj.dropped['dvl'] == 1


def test_usbl_multipath_offsets_the_fix():
    inj = FaultInjector.from_specs(['usbl_multipath=5@10+2', 'usbl_multipath:90=2@20'])
    (a,) = inj.apply_sensors([_m('usbl', 10.5, [1.0, 2.0, 3.0])])
    np.testing.assert_allclose(a.value, [6.0, 2.0, 3.0])
    (b,) = inj.apply_sensors([_m('usbl', 12.0, [1.0, 2.0, 3.0])])
    np.testing.assert_allclose(b.value, [1.0, 2.0, 3.0])
    (c,) = inj.apply_sensors([_m('usbl', 21.0, [1.0, 2.0, 3.0])])
    np.testing.assert_allclose(c.value, [1.0, 4.0, 3.0], atol=1e-12)


def test_usbl_spoof_adds_fixes_and_leaves_the_genuine_ones():
    inj = FaultInjector.from_specs(['usbl_spoof:90=30@10+2'])
    genuine = _m('usbl', 10.5, [1.0, 2.0, 3.0])
    assert inj.apply_sensors([genuine]) == [genuine]  # unchanged
    assert inj.spoof_fixes(_ns(9.9), [1.0, 2.0, 3.0, 0.0]) == []
    (f,) = inj.spoof_fixes(_ns(11.0), [1.0, 2.0, 3.0, 0.5])
    assert f.name == 'usbl' and f.t_ns == _ns(11.0)
    np.testing.assert_allclose(f.value, [1.0, 32.0, 3.0], atol=1e-12)
    np.testing.assert_array_equal(f.sigma, genuine.sigma)  # as plausible as the genuine fixes
    assert inj.spoof_fixes(_ns(12.0), [0, 0, 0, 0]) == [] and inj.spoofed == 1


def test_compass_step_is_persistent_and_wrapped():
    inj = FaultInjector.from_specs(['compass_step=10@30'])
    (a,) = inj.apply_sensors([_m('compass', 29.9, [0.1])])
    assert a.value[0] == 0.1
    (b,) = inj.apply_sensors([_m('compass', 1000.0, [math.radians(175.0)])])
    assert b.value[0] == pytest.approx(math.radians(-175.0))


def test_depth_stuck_holds_the_last_value():
    inj = FaultInjector.from_specs(['depth_stuck@10+5'])
    inj.apply_sensors([_m('depth', 9.8, [5.0]), _m('depth', 9.9, [5.1])])
    out = inj.apply_sensors([_m('depth', 10.0, [6.0]), _m('depth', 12.0, [7.0])])
    assert [float(m.value[0]) for m in out] == [5.1, 5.1]
    assert out[1].t_ns == _ns(12.0)  # still stamped at its own time
    (m,) = inj.apply_sensors([_m('depth', 15.0, [7.5])])
    assert m.value[0] == 7.5


def test_clock_offset_shifts_one_sensor_only():
    inj = FaultInjector.from_specs(['clock_offset:usbl=-0.5@10'])
    u, d = inj.apply_sensors([_m('usbl', 11.0, [0, 0, 0]), _m('dvl', 11.0, [0, 0, 0])])
    assert u.t_ns == _ns(10.5) and d.t_ns == _ns(11.0)


def test_transport_loss_rate_and_determinism():
    def drops(seed, spec='transport_loss=20@0'):
        inj = FaultInjector.from_specs([spec], seed=seed)
        kept = []
        for k in range(5000):
            out = inj.apply_sensors([_m('dvl', k * 0.2, [0, 0, 0]), _m('depth', k * 0.2, [1])])
            kept.append(tuple(m.name for m in out))
        return kept, inj.dropped

    a, da = drops(1)
    b, db = drops(1)
    assert a == b  # seeded: the same messages are dropped
    frac = (da['dvl'] + da['depth']) / 10000
    assert 0.18 < frac < 0.22
    c, _ = drops(2)
    assert c != a
    _, dd = drops(1, 'transport_loss:dvl=50@0')
    assert dd['depth'] == 0 and 2300 < dd['dvl'] < 2700


def test_no_sensor_fault_returns_the_input_list():
    inj = FaultInjector.from_specs(['thruster_dead:1@0'])
    ms = [_m('usbl', 1.0, [0, 0, 0])]
    assert inj.apply_sensors(ms) is ms
