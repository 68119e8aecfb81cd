"""rov_bridge.safety: arming only through the explicit enable, fresh commands, the watchdog,
link loss, and the reconnect backoff (time passed in)."""

import numpy as np
import pytest

from rov_bridge.safety import ARMED, DISARMED, LINK_DOWN, WAITING, WATCHDOG, Backoff, ThrusterGuard

U = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]


def armed_guard(**kw):
    g = ThrusterGuard(**kw)
    g.on_gate(False, 0.0)
    g.on_gate(True, 1.0)
    return g


def test_disarmed_until_the_gate_and_unknown_gate_is_zero():
    g = ThrusterGuard()
    g.on_command(U, 0.5)
    u, st = g.output(0.6)
    assert st == DISARMED and not np.any(u)
    g.on_gate(False, 1.0)
    assert g.output(1.0)[1] == DISARMED
    assert 'ARMED' in g.on_gate(True, 2.0)
    # a command from before the arming is not used
    assert g.output(2.01)[1] == WAITING
    g.on_command(U, 2.05)
    u, st = g.output(2.06)
    assert st == ARMED
    np.testing.assert_allclose(u, U)


def test_latched_true_at_start_does_not_arm():
    g = ThrusterGuard()
    msg = g.on_gate(True, 0.0)
    assert 'switch thrusters/enable off and on' in msg
    g.on_command(U, 0.1)
    assert g.output(0.2)[1] == DISARMED
    assert g.arm_refused_reason
    g.on_gate(False, 1.0)
    g.on_gate(True, 2.0)
    g.on_command(U, 2.1)
    assert g.output(2.2)[1] == ARMED
    # without the edge requirement the latched true arms
    g2 = ThrusterGuard(arm_requires_edge=False)
    g2.on_gate(True, 0.0)
    g2.on_command(U, 0.1)
    assert g2.output(0.2)[1] == ARMED


def test_watchdog_trips_after_timeout_and_recovers_with_a_new_command():
    g = armed_guard(timeout_s=0.4)
    g.on_command(U, 2.0)
    assert g.output(2.4)[1] == ARMED
    u, st = g.output(2.4001)
    assert st == WATCHDOG and not np.any(u)
    g.output(2.5)
    assert g.watchdog_trips == 1
    g.on_command(U, 3.0)
    assert g.output(3.1)[1] == ARMED
    g.output(3.5)
    assert g.watchdog_trips == 2


def test_gate_off_disarms_at_once():
    g = armed_guard()
    g.on_command(U, 2.0)
    assert 'DISARMED' in g.on_gate(False, 2.1)
    assert g.output(2.1)[1] == DISARMED


def test_link_loss_zero_then_fresh_command_needed():
    g = armed_guard()
    g.on_command(U, 2.0)
    g.on_link(False, 2.1)
    assert g.output(2.1)[1] == LINK_DOWN
    g.on_link(True, 2.3)
    assert g.output(2.31)[1] == WAITING  # the old command is not replayed
    g.on_command(U, 2.35)
    assert g.output(2.36)[1] == ARMED
    # disarm_on_link_loss: a re-arm through the gate is needed
    h = armed_guard(disarm_on_link_loss=True)
    h.on_link(False, 2.0)
    h.on_link(True, 2.2)
    h.on_command(U, 2.3)
    assert h.output(2.3)[1] == DISARMED
    h.on_gate(True, 2.4)
    assert not h.armed  # needs off -> on
    h.on_gate(False, 2.5)
    h.on_gate(True, 2.6)
    h.on_command(U, 2.7)
    assert h.output(2.7)[1] == ARMED


def test_command_validation_and_clip():
    g = armed_guard()
    with pytest.raises(ValueError):
        g.on_command([0.0] * 5, 2.0)
    with pytest.raises(ValueError):
        g.on_command([float('nan')] + [0.0] * 5, 2.0)
    g.on_command([2.0, -2.0, 0, 0, 0, 0], 2.0)
    np.testing.assert_allclose(g.output(2.0)[0], [1.0, -1.0, 0, 0, 0, 0])
    with pytest.raises(ValueError):
        ThrusterGuard(timeout_s=0.0)


def test_backoff_doubles_to_the_maximum_and_resets():
    b = Backoff(0.1, 1.0, 2.0, jitter=0.0)
    assert [b.next_delay() for _ in range(6)] == pytest.approx([0.1, 0.2, 0.4, 0.8, 1.0, 1.0])
    b.reset()
    assert b.next_delay() == pytest.approx(0.1)
    j = Backoff(0.1, 1.0, 2.0, jitter=0.2, seed=3)
    ds = [j.next_delay() for _ in range(20)]
    assert all(0.08 <= d <= 1.0 for d in ds)
    with pytest.raises(ValueError):
        Backoff(2.0, 1.0)
