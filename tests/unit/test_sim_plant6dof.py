"""6-DOF Fossen plant (rov_sim.plant6dof): energy, steady state, roll/pitch natural periods,
skew-symmetric Coriolis, drift with the current, thruster dynamics, Gauss-Markov current, and the
agreement with the paper's 4-DOF plant for slow motions."""

import dataclasses
import math

import numpy as np
import pytest

from rov_msgs_py.vehicle import appendix_a_B, load_vehicle
from rov_sim.dynamics import Paper4DofPlant, steady_state_speed
from rov_sim.plant6dof import SixDofPlant, coriolis, current_velocity_for_force


@pytest.fixture(scope='module')
def vehicle():
    return load_vehicle()


def neutral(v):
    """The same vehicle with B = W (no net heave force), restoring moments kept."""
    return dataclasses.replace(
        v, six_dof=dataclasses.replace(v.six_dof, buoyancy_n=v.six_dof.weight_n)
    )


def pure_wrench_command(v, tau4):
    """Normalized commands (ideal linear thrusters) giving the body wrench [X, Y, Z, N]."""
    f = np.linalg.lstsq(v.B, np.asarray(tau4, dtype=float), rcond=None)[0]
    return v.thrust_to_normalized(f)


def test_consistent_with_the_4dof_description(vehicle):
    sd = vehicle.six_dof
    M = sd.M
    idx = [0, 1, 2, 5]
    np.testing.assert_allclose(np.diag(M)[idx], vehicle.M, rtol=1e-12)
    np.testing.assert_allclose(sd.D_l[idx], vehicle.D_l)
    np.testing.assert_allclose(sd.D_n[idx], vehicle.D_n)
    assert sd.buoyancy_n - sd.weight_n == pytest.approx(vehicle.g[2], abs=1e-9)
    np.testing.assert_allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    T = sd.natural_periods_s
    assert np.all((1.5 <= T) & (T <= 6.0)), T  # roll 2.0 s, pitch 2.3 s (vehicle file)


def test_second_vehicle_file():
    import os

    from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

    w = load_vehicle(os.path.join(os.path.dirname(DEFAULT_VEHICLE_FILE), 'argus_mini_heavy.yaml'))
    assert w.name == 'argus_mini_heavy' and w.six_dof is not None
    np.testing.assert_allclose(w.B, appendix_a_B(), atol=1e-12)
    assert w.six_dof.mass != load_vehicle().six_dof.mass
    p = SixDofPlant(w)
    for _ in range(100):
        p.step(0.01, np.zeros(6))
    assert np.all(np.isfinite(p.eta6))


def test_coriolis_skew_symmetric(vehicle):
    p = SixDofPlant(vehicle)
    rng = np.random.default_rng(3)
    for _ in range(20):
        nu, nur = rng.normal(size=6), rng.normal(size=6)
        C_RB, C_A = p.coriolis_matrices(nu, nur)
        np.testing.assert_allclose(C_RB + C_RB.T, 0.0, atol=1e-12)
        np.testing.assert_allclose(C_A + C_A.T, 0.0, atol=1e-12)
        assert abs(nu @ C_RB @ nu) < 1e-9 and abs(nur @ C_A @ nur) < 1e-9


def test_kernel_matches_matrix_form(vehicle):
    # no restoring, no damping, no current: M nu_dot = -C_RB(nu) nu - C_A(nu) nu
    sd = dataclasses.replace(vehicle.six_dof, D_l=np.zeros(6), D_n=np.zeros(6))
    v0 = neutral(dataclasses.replace(vehicle, six_dof=sd))
    p = SixDofPlant(v0)
    rng = np.random.default_rng(5)
    for _ in range(10):
        x = np.zeros(12)
        x[6:] = rng.normal(size=6)
        x[2] = 10.0
        d = p.derivative(x, np.zeros(6))
        nu = x[6:]
        M = p.M
        Mrb, Ma = v0.six_dof.M_RB, v0.six_dof.M_A
        rhs = -(coriolis(Mrb, nu) @ nu + coriolis(Ma, nu) @ nu)
        np.testing.assert_allclose(d[6:], np.linalg.solve(M, rhs), rtol=1e-9, atol=1e-12)


def test_unforced_motion_loses_energy(vehicle):
    p = SixDofPlant(
        vehicle,
        eta0=[
            0,
            0,
            50.0,
            0.1,
            -0.1,
            0.3,
        ][:6],
        nu0=[0.8, -0.5, 0.3, 0.4, -0.3, 0.5],
        thruster_dynamics=False,
    )
    e = [p.kinetic_energy() + p.potential_energy()]
    for _ in range(3000):
        p.step(0.01, np.zeros(6))
        e.append(p.kinetic_energy() + p.potential_energy())
    e = np.array(e)
    # total energy (kinetic + restoring potential) never rises; Coriolis does no work
    assert np.all(np.diff(e) < 1e-9), np.max(np.diff(e))
    ke0 = (
        0.5
        * np.array([0.8, -0.5, 0.3, 0.4, -0.3, 0.5])
        @ p.M
        @ np.array([0.8, -0.5, 0.3, 0.4, -0.3, 0.5])
    )
    assert e[0] - e[-1] > 0.5 * ke0


@pytest.mark.parametrize('dynamics', [False, True])
def test_steady_state_speed_matches_balance(vehicle, dynamics):
    v0 = neutral(vehicle)
    p = SixDofPlant(v0, eta0=[0, 0, 20.0, 0.0], thruster_dynamics=dynamics)
    u = pure_wrench_command(v0, [80.0, 0.0, 0.0, 0.0])
    if dynamics:  # the inverse thrust curve gives the same pure surge wrench
        f = np.linalg.lstsq(v0.B, [80.0, 0.0, 0.0, 0.0], rcond=None)[0]
        u = v0.six_dof.thrust_curve_inverse(f, v0.f_max, v0.f_min)
    for _ in range(6000):
        p.step(0.01, u)
    tau = p.tau6
    assert tau[0] > 50.0
    v_expected = steady_state_speed(v0.six_dof.D_l[0], v0.six_dof.D_n[0], tau[0])
    assert p.nu6[0] == pytest.approx(float(v_expected), rel=1e-4)
    np.testing.assert_allclose(p.nu6[1:], 0.0, atol=1e-4)
    assert tau[0] == pytest.approx(80.0, rel=1e-9)


def _period_and_decay(sig, dt):
    s = np.sign(sig)
    up = np.where((s[:-1] < 0) & (s[1:] >= 0))[0]
    t = up * dt - sig[up] / (sig[up + 1] - sig[up]) * dt  # interpolated up-crossings
    return np.diff(t), [np.max(np.abs(sig[a:b])) for a, b in zip(up[:-1], up[1:])]


@pytest.mark.parametrize('dof', [3, 4])  # roll, pitch
def test_roll_pitch_natural_period(vehicle, dof):
    # the vehicle file's roll / pitch damping (zeta ~ 0.5) leaves too few swings to time: the
    # period is a property of M and the restoring coefficient, so time it on a copy with a tenth
    # of the roll / pitch damping
    v0 = neutral(vehicle)
    sd0 = v0.six_dof
    scale = np.array([1, 1, 1, 0.1, 0.1, 1.0])
    v0 = dataclasses.replace(
        v0, six_dof=dataclasses.replace(sd0, D_l=sd0.D_l * scale, D_n=sd0.D_n * scale)
    )
    sd = v0.six_dof
    eta0 = np.zeros(6)
    eta0[2] = 20.0
    eta0[dof] = math.radians(2.0)
    p = SixDofPlant(v0, eta0=eta0, thruster_dynamics=False)
    dt = 0.005
    sig = []
    for _ in range(int(30.0 / dt)):
        p.step(dt, np.zeros(6))
        sig.append(p.eta6[dof])
    periods, amps = _period_and_decay(np.array(sig), dt)
    assert len(periods) >= 4
    # prediction from the restoring coefficient: the linearised system M x'' + D_l x' + K x = 0
    # (K = z_g W - z_b B on this DOF) -> damped period 2 pi / Im(lambda)
    K = np.zeros((6, 6))
    K[dof, dof] = sd.restoring_stiffness[dof - 3]
    Minv = np.linalg.inv(sd.M)
    A = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ K, -Minv @ np.diag(sd.D_l)]])
    lam = np.linalg.eigvals(A)
    w_d = np.max(np.abs(lam.imag))
    T_pred = 2 * math.pi / w_d
    assert np.mean(periods[:4]) == pytest.approx(T_pred, rel=0.02)
    # and the undamped period of the vehicle description (M_ii / K) is within 5 %
    assert np.mean(periods[:4]) == pytest.approx(sd.natural_periods_s[dof - 3], rel=0.05)
    assert 1.5 < T_pred < 6.0
    assert all(a2 < a1 for a1, a2 in zip(amps, amps[1:]))  # decays
    assert amps[-1] < 0.5 * amps[0]


@pytest.mark.parametrize('psi', [0.0, 1.0, -2.5])
def test_unforced_vehicle_drifts_with_the_current(vehicle, psi):
    v0 = neutral(vehicle)
    vc = np.array([0.2, -0.1, 0.0])
    p = SixDofPlant(v0, current_ned=vc, eta0=[0, 0, 20.0, psi])
    for _ in range(12000):  # 120 s
        p.step(0.01, np.zeros(6))
    x = p.derivative(np.concatenate([p.eta6, p.nu6]))
    np.testing.assert_allclose(x[:3], vc, atol=2e-3)
    assert p.eta[0] > 15.0 and p.eta[1] < -7.0


def test_current_gauss_markov_seeded(vehicle):
    def run(seed):
        p = SixDofPlant(
            vehicle, current_ned=[0.1, 0.1, 0.0], current_sigma=0.05, current_tau_s=20.0, seed=seed
        )
        vs = []
        for _ in range(60000):
            p.step(0.01, np.zeros(6))
            if _ % 100 == 0:
                vs.append(p.current_velocity_ned)
        return np.array(vs)

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.std(a[:, 0]) == pytest.approx(0.05, rel=0.35)
    assert np.mean(a[:, 0]) == pytest.approx(0.1, abs=0.04)
    np.testing.assert_allclose(a[:, 2], 0.0)


def test_current_force_equivalent(vehicle):
    v = current_velocity_for_force(vehicle, [50.0, 50.0])
    sd = vehicle.six_dof
    np.testing.assert_allclose(sd.D_l[:2] * v + sd.D_n[:2] * v * v, 50.0)
    assert 0.13 < v[0] < 0.2 and 0.13 < v[1] < 0.2
    p = SixDofPlant(vehicle)
    p.set_current([50.0, 50.0, 0.0, 0.0])
    np.testing.assert_allclose(p.current_velocity_ned[:2], v)


def test_thruster_dynamics(vehicle):
    sd = vehicle.six_dof
    p = SixDofPlant(vehicle, eta0=[0, 0, 20.0, 0.0])
    u = np.array([1.0, -1.0, 0.5 * sd.thruster_deadband, 0.5, 0.0, np.nan])
    p.step(0.01, u)
    f_ss = sd.thrust_curve(np.nan_to_num(u), vehicle.f_max, vehicle.f_min)
    lag = 1 - math.exp(-0.01 / sd.thruster_time_constant_s)
    np.testing.assert_allclose(p.thrust, f_ss * lag, rtol=1e-12)
    steps = int(round(sd.thruster_time_constant_s / 0.01))
    for _ in range(steps - 1):
        p.step(0.01, u)
    np.testing.assert_allclose(p.thrust, f_ss * (1 - math.exp(-1.0)), rtol=1e-9)
    for _ in range(300):
        p.step(0.01, u)
    np.testing.assert_allclose(p.thrust, f_ss, rtol=1e-9)
    assert p.thrust[0] == pytest.approx(117.0) and p.thrust[1] == pytest.approx(-95.0)
    assert p.thrust[2] == 0.0 and p.thrust[5] == 0.0  # deadband, non-finite
    assert 0.0 < p.thrust[3] < 0.5 * 117.0  # curve below linear at mid range
    f = np.linspace(-95, 117, 23)
    np.testing.assert_allclose(
        sd.thrust_curve(sd.thrust_curve_inverse(f, 117, -95), 117, -95), f, atol=1e-9
    )


def _agreement_run(vehicle, u, T=60.0, psi0=0.3):
    p4 = Paper4DofPlant(vehicle, tau_c_ned=[0, 0, 0, 0], eta0=[0, 0, 10.0, psi0])
    p6 = SixDofPlant(vehicle, eta0=[0, 0, 10.0, psi0], thruster_dynamics=False)
    e4, e6, n4, n6 = [], [], [], []
    for _ in range(int(T / 0.01)):
        p4.step(0.01, u)
        p6.step(0.01, u)
        e4.append(p4.eta)
        e6.append(p6.eta)
        n4.append(p4.nu)
        n6.append(p6.nu)
    return [np.array(a) for a in (e4, e6, n4, n6)]


@pytest.mark.parametrize(
    'tau',
    [
        [30.0, 0.0, 98.1, 0.0],  # slow surge at constant depth
        [0.0, -15.0, 98.1, 0.0],  # slow sway
        [0.0, 0.0, 98.1 + 10.0, 0.0],  # slow descent
        [10.0, 0.0, 98.1, 0.3],
    ],
)  # slow turn
def test_4dof_and_6dof_agree_for_slow_motions(vehicle, tau):
    # the paper's assumptions: small roll / pitch, slow speeds. The 6-DOF model has everything
    # else (Coriolis, Munk moments, restoring moments, the CG offset) and must agree within 2 %
    # of each DOF's excursion. (Combined surge and heave is not "slow" in this sense: the Munk
    # moment (Z_w - X_u) u w pitches the vehicle and tilts its 98 N net buoyancy into surge;
    # combined surge and sway without yaw control turns it by the Munk yaw moment
    # (Y_v - X_u) u v.) Velocities: RMS error within 2 % (while accelerating the CG offset
    # pitches the vehicle a little, a transient the 4-DOF model does not have).
    u = pure_wrench_command(vehicle, tau)
    e4, e6, n4, n6 = _agreement_run(vehicle, u)
    # 2 % of the motion: of each DOF's own excursion, and for the translations at least of the
    # largest translation (a turn makes a small centripetal sway the 4-DOF model does not have)
    dpos = np.abs(e4 - e4[0])
    pos_scale = np.max(dpos[:, :3])
    vel_scale = np.max(np.abs(n4[:, :3]))
    for j in range(4):
        span = max(np.max(dpos[:, j]), pos_scale if j < 3 else 0.0)
        vspan = max(np.max(np.abs(n4[:, j])), vel_scale if j < 3 else 0.0)
        if span < 1e-6:
            continue
        err = np.max(np.abs(e6[:, j] - e4[:, j]))
        assert err <= 0.02 * span, (j, err, span)
        assert np.sqrt(np.mean((n6[:, j] - n4[:, j]) ** 2)) <= 0.02 * vspan, j
        assert abs(n6[-1, j] - n4[-1, j]) <= 0.02 * vspan, j


def _dp_offline(vehicle, T=120.0, dt=0.02):
    """The default DP law (field-trial gains) on this plant with truth feedback, bounded-lsq
    allocation through the vehicle's thrust curve, the 50 N current: no ROS."""
    from rov_dp_controller.allocation import make_allocator, make_thrust_curve
    from rov_dp_controller.laws import make_law

    law = make_law('adaptive-backstepping', {})
    alloc = make_allocator(
        'bounded-lsq',
        vehicle.B,
        vehicle.f_min,
        vehicle.f_max,
        curve=make_thrust_curve('vehicle', vehicle),
    )
    p = SixDofPlant(vehicle)
    p.set_current([50.0, 50.0, 0.0, 0.0])
    sp = np.array([0.0, 0.0, 5.0, 0.0])
    ref = (sp, np.zeros(4), np.zeros(4))
    ne, tilt = [], []
    for k in range(int(T / dt)):
        tau = law.compute(p.eta, p.nu, ref, dt if k else 0.0)
        u = alloc.normalize(alloc.allocate(tau).f)
        for _ in range(int(round(dt / 0.01))):
            p.step(0.01, u)
        ne.append(math.hypot(*(p.eta[:2] - sp[:2])))
        tilt.append(max(abs(p.eta6[3]), abs(p.eta6[4])))
    return np.array(ne), np.degrees(np.array(tilt))


def test_default_dp_law_holds_the_6dof_vehicle(vehicle):
    # regression: with 3 cm of metacentric height the Munk moments capsized the vehicle within
    # 10 s of engaging DP (docs in the vehicle file); now it stays upright and holds
    ne, tilt = _dp_offline(vehicle)
    assert np.max(tilt) < 15.0, np.max(tilt)  # 10.4 deg in the engage transient
    assert np.max(tilt[-1500:]) < 2.0, np.max(tilt[-1500:])
    assert np.mean(ne[-1500:]) < 0.05, np.mean(ne[-1500:])  # the last 30 s
    assert np.mean(ne) < 0.15, np.mean(ne)
