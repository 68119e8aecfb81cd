"""Paper 4-DOF plant (rov_sim.dynamics): steady state, energy, RK4 order, current, heading wrap."""

import dataclasses
import math

import numpy as np
import pytest

from rov_msgs_py.kinematics import J4, wrap_angle
from rov_msgs_py.vehicle import load_vehicle
from rov_sim.dynamics import Paper4DofPlant, Plant, steady_state_speed


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


def test_is_a_plant(vehicle):
    p = Paper4DofPlant(vehicle)
    assert isinstance(p, Plant)
    np.testing.assert_allclose(p.eta, [0, 0, 5, 0])
    np.testing.assert_allclose(p.nu, 0)
    assert p.thrust.shape == (6,) and p.tau.shape == (4,)


def test_steady_state_speed_solves_balance():
    D_l = np.array([250.0, 200.0, 175.0, 15.0])
    D_n = np.array([350.0, 350.0, 400.0, 75.0])
    tau = np.array([120.0, -80.0, 30.0, -5.0])
    v = steady_state_speed(D_l, D_n, tau)
    np.testing.assert_allclose(D_l * v + D_n * np.abs(v) * v, tau, rtol=1e-12)
    np.testing.assert_allclose(steady_state_speed([10.0], [0.0], [5.0]), [0.5])
    np.testing.assert_allclose(steady_state_speed(D_l, D_n, np.zeros(4)), 0.0)


def test_steady_state_under_constant_thrust(vehicle):
    # no current: the body DOFs are decoupled, each settles at D_l v + D_n |v| v = tau - g
    p = Paper4DofPlant(vehicle, tau_c_ned=[0, 0, 0, 0])
    u = np.array([0.5, 0.5, 0.5, 0.5, 0.6, 0.6])  # surge plus a small yaw moment, heave down
    for _ in range(6000):  # 60 s at 0.01 s
        p.step(0.01, u)
    tau = p.tau
    assert tau[0] > 100.0
    expected = steady_state_speed(vehicle.D_l, vehicle.D_n, tau - vehicle.g)
    nu = p.nu
    assert abs(nu[0] - expected[0]) <= 1e-3 * abs(expected[0])  # surge
    np.testing.assert_allclose(nu, expected, rtol=1e-3, atol=1e-9)
    np.testing.assert_allclose(p.nu_dot, 0.0, atol=1e-6)
    np.testing.assert_allclose(p.thrust, vehicle.normalized_to_thrust(u))
    np.testing.assert_allclose(tau, vehicle.B @ p.thrust)


def test_commands_are_clipped(vehicle):
    p = Paper4DofPlant(vehicle)
    p.step(0.01, [5, -5, 1, -1, 0, 0])
    np.testing.assert_allclose(p.thrust, vehicle.normalized_to_thrust([1, -1, 1, -1, 0, 0]))
    with pytest.raises(ValueError):
        p.step(0.01, [0, 0, 0])


def test_unforced_motion_loses_energy(vehicle):
    v0 = dataclasses.replace(vehicle, g=np.zeros(4))
    p = Paper4DofPlant(v0, tau_c_ned=[0, 0, 0, 0], nu0=[1.0, -0.5, 0.3, 0.4])
    e = [p.kinetic_energy()]
    for _ in range(1000):
        p.step(0.01, np.zeros(6))
        e.append(p.kinetic_energy())
    e = np.array(e)
    assert np.all(np.diff(e) < 0.0)
    assert e[-1] < 1e-2 * e[0]


def _run(vehicle, dt, T=4.0):
    # velocities keep their sign (|v| v is not smooth at 0, which would lower the order)
    p = Paper4DofPlant(
        vehicle, tau_c_ned=[0, 0, 0, 0], eta0=[0, 0, 5, 0.3], nu0=[0.8, 0.5, -0.3, 0.6]
    )
    u = np.zeros(6)
    for _ in range(int(round(T / dt))):
        p.step(dt, u)
    return np.concatenate([p.eta, p.nu])


def test_rk4_fourth_order(vehicle):
    ref = _run(vehicle, 0.1 / 128)
    errs = [np.max(np.abs(_run(vehicle, dt) - ref)) for dt in (0.1, 0.05, 0.025)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.5 < o < 4.5 for o in orders), (errs, orders)


def test_current_only_drift_direction(vehicle):
    # zero thrust, current [50, 50] N in NED: the vehicle drifts north-east whatever its heading,
    # and rises (positively buoyant)
    for psi in (0.0, 1.2, -2.5):
        p = Paper4DofPlant(vehicle, tau_c_ned=[50, 50, 0, 0], eta0=[0, 0, 5, psi])
        for _ in range(3000):
            p.step(0.01, np.zeros(6))
        eta = p.eta
        assert eta[0] > 1.0 and eta[1] > 1.0
        # the current pushes along the NE diagonal; the anisotropic body damping (D_l surge 250,
        # sway 200) turns the drift by less than 45 deg, so it stays in the NE quadrant
        bearing = math.degrees(math.atan2(eta[1], eta[0]))
        assert 20.0 < bearing < 70.0
        assert eta[2] < 5.0
        assert eta[3] == pytest.approx(psi, abs=1e-12)
        # NED velocity at steady state: body velocity solves the balance with J^T tau_c
        v_ned = J4(eta[3]) @ p.nu
        assert v_ned[0] > 0 and v_ned[1] > 0


def test_heading_wrap(vehicle):
    p = Paper4DofPlant(vehicle, tau_c_ned=[0, 0, 0, 0], eta0=[0, 0, 5, 3.1], nu0=[0, 0, 0, 0.5])
    seen_neg = False
    for _ in range(200):
        p.step(0.01, np.zeros(6))
        psi = p.eta[3]
        assert -math.pi < psi <= math.pi
        seen_neg |= psi < 0
    assert seen_neg
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)
    assert Paper4DofPlant(vehicle, eta0=[0, 0, 0, 4.0]).eta[3] == pytest.approx(4.0 - 2 * math.pi)


def test_set_current(vehicle):
    p = Paper4DofPlant(vehicle)
    p.set_current([10, -10, 0, 0])
    np.testing.assert_allclose(p.tau_c_ned, [10, -10, 0, 0])
    with pytest.raises(ValueError):
        p.set_current([np.nan, 0, 0, 0])


def test_free_surface_stops_a_buoyant_vehicle(vehicle):
    p = Paper4DofPlant(vehicle, tau_c_ned=[0, 0, 0, 0], eta0=[0, 0, 0.5, 0])
    for _ in range(3000):  # 30 s unpowered: rises, must stop at D = 0
        p.step(0.01, np.zeros(6))
    assert p.eta[2] == 0.0 and p.nu[2] == 0.0
    u = np.array([0, 0, 0, 0, 1.0, 1.0])  # full down thrust leaves the surface again
    for _ in range(200):
        p.step(0.01, u)
    assert p.eta[2] > 0.0 and p.nu[2] > 0.0
