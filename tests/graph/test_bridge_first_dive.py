"""A first dive through the bridge, in the order docs/first-dive.md gives, on the fake ROV.

The fake ROV is launched at the surface (D = 0) and held there, as by the launch crew, until
the first non-zero thrust (FakeRov ``hold_until_thrust``); its depth sensor reads DPT with a
zero offset of -0.05 m (plus the field profile's 0.02 m noise and ~+0.01 m atmosphere), so at
the surface it reports depths around -0.04 m. The operator's steps: wait for the estimate,
``bridgectl arm``, ``rovctl dp on`` (at the surface), ``rovctl setpoint`` 1.2 m down, ``rovctl
dp off``. Checked: nothing is dropped as malformed (every input's parse_errors stays 0, the
depth input rejects nothing), the negative depths reach the EKF with their value (its surface
estimate is below 0, not clamped to 0), the vehicle does not move before DP drives it, and it
dives and stops on command. About 50 s of wall time.
"""

import math
import time

import numpy as np
import pytest

from rov_bridge.frames import DepthCorrection
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

OFFSET_M = -0.05
DIVE_D = 1.2


@pytest.fixture(scope='module')
def dive(tmp_path_factory, bench_kit):
    from rov_bringup import bridgectl, rovctl

    m = bench_kit.MOUNTING
    b = bench_kit.Bench(
        tmp_path_factory.mktemp('bridge_first_dive'),
        bridge_params={'depth': {'format': 'dpt', 'sensor_z_m': 0.0}},
        world=dict(
            eta0=(0.0, 0.0, 0.0, 0.0),
            depth_format='dpt',
            depth=DepthCorrection(m['water_density'], c.ATMOSPHERIC_PRESSURE_PA, 101325.0, 0.0),
            depth_offset_m=OFFSET_M,
            hold_until_thrust=True,
        ),
    )
    ev = {}
    try:
        pr, ex, w = b.probe, b.executor, b.world
        assert b.spin_until(lambda: len(pr.odom) > 10, 20.0), 'the EKF never initialized'
        b.spin_for(3.0)  # disarmed, at the surface
        ev['odom_disarmed'] = list(pr.odom)
        ok, msg = bridgectl.arm(pr.node, ex)
        assert ok, msg
        b.spin_for(1.0)
        ev['held_after_arm'] = w.held
        ev['t_dp_on'] = time.time()
        ok, msg = rovctl.dp_enable(pr.node, ex, True)
        assert ok, msg
        b.spin_for(8.0)  # holding at the surface
        ev['state_surface'] = dict(pr.dp_state)
        sp = ev['state_surface']
        ok, msg = rovctl.set_setpoint(
            pr.node,
            ex,
            sp['setpoint_n'],
            sp['setpoint_e'],
            DIVE_D,
            sp.get('setpoint_yaw_deg', 0.0),
        )
        assert ok, msg
        ev['t_dive'] = time.time()
        ev['dived'] = b.spin_until(lambda: w.plant.eta[2] > DIVE_D - 0.2, 40.0)
        b.spin_for(3.0)
        ev['state_deep'] = dict(pr.dp_state)
        ok, msg = rovctl.dp_enable(pr.node, ex, False)
        assert ok, msg
        ev['t_dp_off'] = time.monotonic()
        b.spin_for(4.0)  # DP off: zero thrust, the buoyant vehicle rises
        ev['state_off'] = dict(pr.dp_state)
        ev['guard_output'] = b.bridge.guard.output(time.monotonic())[0]
        yield b, ev
    finally:
        b.close()


def test_nothing_is_dropped_as_malformed(dive):
    b, _ = dive
    st = b.bridge.stats
    print(
        'first dive: '
        + ', '.join(
            f'{n} received {s.received} published {s.published} parse_errors {s.parse_errors} '
            f'rejected {s.rejected}'
            for n, s in st.items()
        )
    )
    for name, s in st.items():
        if name not in b.bridge.decoders:  # an optional input not configured (the forward DVL)
            assert s.received == 0, name
            continue
        assert s.received > 0, name
        assert s.parse_errors == 0, (name, s.last_error)
    assert st['depth'].rejected == 0, st['depth'].last_error
    assert st['depth'].published == st['depth'].received
    # the diagnostics say the same (what `bridgectl status` prints)
    for name in ('dvl', 'usbl', 'compass', 'depth'):
        _, vals = b.probe.diag[f'bridge/{name}']
        assert vals['parse_errors'] == '0', (name, vals)


def test_negative_surface_depths_reach_the_ekf_with_their_value(dive):
    b, ev = dive
    depths = [cv.pressure_to_depth(msg.fluid_pressure) for msg in b.probe.sensors[c.TOPIC_PRESSURE]]
    negative = [d for d in depths if d < 0.0]
    print(
        f'depth messages {len(depths)}, below the surface reading 0: {len(negative)}, '
        f'min {min(depths):.3f} m'
    )
    assert len(negative) > 50
    assert min(depths) > -0.2  # inside depth.surface_band_m
    est_d = [o[1][2] for o in ev['odom_disarmed'][-50:]]
    # not clamped: the surface estimate carries the sensor's offset (-0.05 m + ~0.01 m)
    assert -0.09 < float(np.mean(est_d)) < -0.015, np.mean(est_d)


def test_the_vehicle_waits_at_the_surface_until_dp_drives_it(dive):
    b, ev = dive
    w = b.world
    before = [eta for t, eta, _u in w.truth if t < ev['t_dp_on']]
    assert len(before) > 30
    spread = np.ptp(np.array(before), axis=0)
    assert np.all(spread == 0.0), spread  # held: not drifting in the 50/50 N current
    assert before[-1][2] == 0.0  # at the surface
    assert ev['held_after_arm'] is True  # arming alone gives zero thrust
    assert w.released_at is not None and w.released_at >= ev['t_dp_on']


def test_it_dives_on_command_and_dp_off_stops_the_thrusters(dive):
    b, ev = dive
    assert ev['state_surface'].get('mode') == 'dp', ev['state_surface']
    assert ev['state_surface']['setpoint_d'] == pytest.approx(0.0, abs=1e-6)  # latched, clamped
    assert ev['dived'], 'did not reach the dive setpoint'
    deep = ev['state_deep']
    assert deep['setpoint_d'] == pytest.approx(DIVE_D)
    assert abs(deep['estimate_d'] - DIVE_D) < 0.3, deep
    assert ev['state_off'].get('mode') != 'dp', ev['state_off']
    assert not np.any(ev['guard_output'])
    last = [u for t, _s, u in b.probe.cmds if t > ev['t_dp_off'] + 1.0]
    assert last and all(not np.any(u) for u in last)
    assert math.isfinite(b.world.plant.eta[2])
