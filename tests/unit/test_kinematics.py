"""rov_msgs_py.kinematics: angle wraps (ranges, end points, exactness), rotations, J4, J6, S."""

import math

import numpy as np
import pytest

from rov_msgs_py import kinematics as kin

PI = math.pi
RNG = np.random.default_rng(12)
ANGLES = np.concatenate(
    [
        RNG.uniform(-50.0, 50.0, 2000),
        [0.0, -0.0, PI, -PI, 2 * PI, -2 * PI, 3 * PI, -3 * PI, 1e-300, -1e-300],
    ]
)


def _reference_fmod_wrap(a: float) -> float:
    """The math.fmod form of the (-pi, pi] wrap (formerly rov_bridge.frames.wrap_pi)."""
    w = math.fmod(a + PI, 2.0 * PI)
    if w <= 0.0:
        w += 2.0 * PI
    return w - PI


# ------------------------------------------------------------------------------------------
# wraps
# ------------------------------------------------------------------------------------------
def test_wrap_angle_boundaries():
    assert kin.wrap_angle(PI) == PI
    assert kin.wrap_angle(-PI) == PI
    assert kin.wrap_angle(3 * PI) == pytest.approx(PI)
    assert kin.wrap_angle(-3 * PI) == pytest.approx(PI)
    assert kin.wrap_angle(2 * PI) == pytest.approx(0.0, abs=1e-15)
    assert kin.wrap_angle(math.nextafter(-PI, 0.0)) == math.nextafter(-PI, 0.0)
    just_above = kin.wrap_angle(math.nextafter(PI, 4.0))  # a + pi rounds to 2 pi here
    assert -PI < just_above <= PI and abs(abs(just_above) - PI) < 1e-15
    assert kin.wrap_angle(1.5 * PI) == pytest.approx(-0.5 * PI)
    assert kin.wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * PI)
    assert type(kin.wrap_angle(np.float64(7.0))) is float


def test_wrap_angle_in_range_is_exact_and_idempotent():
    inside = RNG.uniform(-PI, PI, 5000)
    for a in inside:
        assert kin.wrap_angle(a) == a  # exact, not merely close
    for a in ANGLES:
        w = kin.wrap_angle(a)
        assert -PI < w <= PI
        assert kin.wrap_angle(w) == w
        assert math.remainder(w - a, 2 * PI) == pytest.approx(0.0, abs=1e-12)


def test_wrap_angle_array_range_and_scalar_type():
    w = kin.wrap_angle_array(ANGLES)
    assert isinstance(w, np.ndarray) and w.shape == ANGLES.shape
    assert np.all((w > -PI) & (w <= PI))
    assert np.allclose(np.remainder(w - ANGLES + PI, 2 * PI) - PI, 0.0, atol=1e-12)
    assert kin.wrap_angle_array(-PI) == PI and kin.wrap_angle_array(PI) == PI
    assert type(kin.wrap_angle_array(0.3)) is float
    assert np.array_equal(kin.wrap_angle_array(w), kin.wrap_angle_array(kin.wrap_angle_array(w)))


def test_wrap_angle_array_equals_the_fmod_form_bit_for_bit():
    vals = list(ANGLES)
    for k in range(-8, 9):
        x = k * PI
        for _ in range(4):
            vals += [x, -x]
            x = math.nextafter(x, math.inf)
    arr = np.array(vals)
    ref = np.array([_reference_fmod_wrap(float(a)) for a in arr])
    assert np.array_equal(kin.wrap_angle_array(arr).view(np.int64), ref.view(np.int64))
    pairs = zip(arr[:200], ref[:200], strict=True)
    assert all(kin.wrap_angle_array(float(a)) == r for a, r in pairs)


def test_wrap_angle_agrees_with_array_wrap_outside_the_range():
    out = ANGLES[np.abs(ANGLES) > PI + 1e-9]
    assert np.allclose(
        [kin.wrap_angle(a) for a in out], kin.wrap_angle_array(out), rtol=0.0, atol=1e-12
    )


def test_ssa_is_half_open_below():
    assert kin.ssa(PI) == -PI
    assert kin.ssa(-PI) == -PI
    assert kin.ssa(0.25) == pytest.approx(0.25)
    w = kin.ssa(ANGLES)
    assert np.all((w >= -PI) & (w < PI))
    # same as the (-pi, pi] wrap except exactly at the end point
    wa = kin.wrap_angle_array(ANGLES)
    differ = w != wa
    assert np.all(w[differ] == -PI) and np.all(wa[differ] == PI)
    assert type(kin.ssa(np.float64(4.0))) is float


# ------------------------------------------------------------------------------------------
# rotations
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize('rot', [kin.rot_x, kin.rot_y, kin.rot_z])
def test_elementary_rotations_are_proper_orthonormal(rot):
    for a in RNG.uniform(-2 * PI, 2 * PI, 50):
        R = rot(a)
        assert R.shape == (3, 3)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_array_equal(rot(0.0), np.eye(3))


def test_elementary_rotation_axes_and_sense():
    a = 0.4
    for rot, axis in ((kin.rot_x, 0), (kin.rot_y, 1), (kin.rot_z, 2)):
        e = np.eye(3)[axis]
        np.testing.assert_allclose(rot(a) @ e, e)  # the axis is fixed
        np.testing.assert_allclose(rot(a) @ rot(-a), np.eye(3), atol=1e-15)
        np.testing.assert_allclose(rot(a) @ rot(0.3), rot(a + 0.3), atol=1e-15)
    # NED heading: psi = +90 deg turns the body x axis (forward) to east
    np.testing.assert_allclose(kin.rot_z(PI / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    # pitch +90 deg (bow up) turns forward to up = -D
    np.testing.assert_allclose(kin.rot_y(PI / 2) @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], atol=1e-15)
    # roll +90 deg (starboard down) turns the starboard axis to down
    np.testing.assert_allclose(kin.rot_x(PI / 2) @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-15)


def test_rzyx_is_the_composition_of_elementary_rotations():
    for phi, th, psi in RNG.uniform(-PI, PI, (100, 3)):
        R = kin.Rzyx(phi, th, psi)
        np.testing.assert_allclose(R, kin.rot_z(psi) @ kin.rot_y(th) @ kin.rot_x(phi), atol=1e-15)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-13)
    np.testing.assert_array_equal(kin.Rzyx(0.0, 0.0, 0.7), kin.rot_z(0.7))


def test_tzyx_maps_body_rates_to_euler_rates():
    phi, th, psi = 0.3, -0.4, 1.1
    T = kin.Tzyx(phi, th)
    np.testing.assert_array_equal(kin.Tzyx(0.0, 0.0), np.eye(3))
    # omega_body = Rx^T (e_phi phi_dot) + Rx^T Ry^T (e_theta theta_dot) + (Rzyx^T e_psi) psi_dot
    rates = np.array([0.05, -0.2, 0.3])
    e = np.eye(3)
    Rx, Ry = kin.rot_x(phi), kin.rot_y(th)
    omega = e[0] * rates[0] + Rx.T @ e[1] * rates[1] + Rx.T @ Ry.T @ e[2] * rates[2]
    np.testing.assert_allclose(T @ omega, rates, atol=1e-15)
    # finite difference of the rotation: R_dot = R S(omega)
    h = 1e-6
    R0 = kin.Rzyx(phi, th, psi)
    R1 = kin.Rzyx(*(np.array([phi, th, psi]) + h * rates))
    np.testing.assert_allclose((R1 - R0) / h, R0 @ kin.Smtrx(omega), atol=1e-6)


def test_j6_is_blockdiag_and_matches_the_6dof_plant_kinematics():
    phi, th, psi = 0.1, -0.2, 2.5
    J = kin.J6(phi, th, psi)
    np.testing.assert_array_equal(J[:3, :3], kin.Rzyx(phi, th, psi))
    np.testing.assert_array_equal(J[3:, 3:], kin.Tzyx(phi, th))
    np.testing.assert_array_equal(J[:3, 3:], np.zeros((3, 3)))
    np.testing.assert_array_equal(J[3:, :3], np.zeros((3, 3)))
    # the plant kernel inlines the same kinematics: eta_dot = J6 nu (no current)
    from rov_msgs_py.vehicle import load_vehicle
    from rov_sim.plant6dof import SixDofPlant

    plant = SixDofPlant(load_vehicle())
    nu = np.array([0.3, -0.1, 0.05, 0.02, -0.03, 0.1])
    x = np.concatenate([[1.0, 2.0, 5.0, phi, th, psi], nu])
    np.testing.assert_allclose(plant.derivative(x)[:6], J @ nu, rtol=1e-13, atol=1e-15)


def test_j4_matches_rot_z_and_is_orthogonal():
    for psi in RNG.uniform(-2 * PI, 2 * PI, 50):
        J = kin.J4(psi)
        assert J.shape == (4, 4)
        np.testing.assert_array_equal(J[:3, :3], kin.rot_z(psi))
        np.testing.assert_array_equal(J[3], [0.0, 0.0, 0.0, 1.0])
        np.testing.assert_array_equal(J[:, 3], [0.0, 0.0, 0.0, 1.0])
        np.testing.assert_allclose(J.T @ J, np.eye(4), atol=1e-15)
        # at roll = pitch = 0 the 4-DOF transform is J6 restricted to [N, E, D, psi] / [u..w, r]
        idx = [0, 1, 2, 5]
        np.testing.assert_allclose(kin.J6(0.0, 0.0, psi)[np.ix_(idx, idx)], J, atol=0.0)
    assert kin.J is kin.J4


def test_smtrx_is_the_cross_product():
    for a, b in RNG.normal(size=(100, 2, 3)):
        S = kin.Smtrx(a)
        np.testing.assert_allclose(S @ b, np.cross(a, b), atol=1e-14)
        np.testing.assert_array_equal(S.T, -S)
        np.testing.assert_allclose(S @ a, np.zeros(3), atol=1e-14)
    assert kin.skew is kin.Smtrx
    np.testing.assert_array_equal(
        kin.Smtrx([1.0, 2.0, 3.0]), [[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]
    )


def test_callers_use_the_module():
    """The former duplicates are gone and the users import this module's functions."""
    import importlib

    from rov_bridge import frames
    from rov_bringup import mission
    from rov_dp_controller.laws import base, pd_bias
    from rov_ekf import ekf
    from rov_msgs_py import contract, convert, vehicle
    from rov_sim import dynamics, plant6dof

    with pytest.raises(ImportError):
        importlib.import_module('rov_msgs_py.angles')
    assert not hasattr(convert, 'wrap_angle')
    assert base.N_PSI is contract.N_PSI and pd_bias.N_PSI is contract.N_PSI
    assert base.J is kin.J4 and dynamics.J4 is kin.J4
    assert base.wrap is kin.wrap_angle and ekf.wrap is kin.wrap_angle
    assert dynamics.wrap_angle is kin.wrap_angle and plant6dof.wrap_angle is kin.wrap_angle
    assert frames.rot_z is kin.rot_z and frames.wrap_angle_array is kin.wrap_angle_array
    assert vehicle.skew is kin.Smtrx and plant6dof.Smtrx is kin.Smtrx
    assert mission.ssa is kin.ssa


def test_rotate_ne_turns_north_east_only():
    from rov_msgs_py.kinematics import rot_z, rotate_ne

    v = [0.3, -0.2, 0.1, 7.0]
    for a in (0.0, 0.4, math.pi / 2, -2.5):
        out = rotate_ne(v, a)
        np.testing.assert_allclose(out[:2], rot_z(a)[:2, :2] @ v[:2], rtol=0, atol=1e-15)
        assert out[2:] == v[2:]
    np.testing.assert_allclose(rotate_ne([1.0, 0.0, 0.0], math.pi / 2), [0.0, 1.0, 0.0], atol=1e-15)
