"""rov_bridge.frames: mounting rotations, DVL lever arm, USBL transceiver frame, heading and
depth corrections; each against a hand computation and its inverse."""

import math

import numpy as np
import pytest

from rov_bridge import frames as fr


def test_rot_rpy_is_zyx_and_orthonormal():
    R = fr.rot_rpy(10.0, -20.0, 30.0)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(fr.rot_rpy(0, 0, 90) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(fr.rot_rpy(0, 90, 0) @ [1, 0, 0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(fr.rot_rpy(90, 0, 0) @ [0, 1, 0], [0, 0, 1], atol=1e-12)


def test_dvl_yawed_45_deg_and_lever_arm_by_hand():
    m = fr.DvlMounting([0, 0, 45], [-0.5, 0.2, 0.1])
    s = math.sqrt(0.5)
    # DVL x axis points 45 deg to starboard: 1 m/s along it is (s, s) in the body frame
    np.testing.assert_allclose(m.to_body([1, 0, 0]), [s, s, 0], atol=1e-12)
    # yaw rate r: the DVL point moves with omega x r = (-r*0.2, r*(-0.5), 0); it is removed
    r = 0.3
    v_point_body = np.array([0.1, 0.0, 0.0]) + np.cross([0, 0, r], [-0.5, 0.2, 0.1])
    v_dvl = m.R.T @ v_point_body
    np.testing.assert_allclose(m.to_body(v_dvl, r), [0.1, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.from_body([0.1, 0, 0], r), v_dvl, atol=1e-12)
    C = np.diag([1e-4, 4e-4, 9e-4])
    Cb = m.cov_to_body(C)
    np.testing.assert_allclose(Cb, m.R @ C @ m.R.T)
    assert np.trace(Cb) == pytest.approx(np.trace(C))
    assert fr.DvlMounting(lever_arm=False, xyz_m=[1, 1, 1]).to_body(
        [1, 2, 3], 5.0
    ) == pytest.approx([1, 2, 3])
    with pytest.raises(ValueError):
        fr.DvlMounting([0, 0], [0, 0, 0])
    with pytest.raises(ValueError):
        fr.DvlMounting([0, 0, float('nan')])


def test_usbl_frame_offsets_rotation_axes_and_transponder():
    f = fr.UsblFrame([10.0, -5.0, 2.0], 90.0, 'north_east')
    # x of a frame turned 90 deg from north points east
    np.testing.assert_allclose(f.to_ned(1.0, 0.0, 7.0, None), [10.0, -4.0, 7.0], atol=1e-12)
    g = fr.UsblFrame([0, 0, 2.0], 0.0, 'east_north', depth_relative=True)
    np.testing.assert_allclose(g.to_ned(1.0, 3.0, 5.0, None), [3.0, 1.0, 7.0])
    h = fr.UsblFrame(transponder_xyz_m=[0.0, 0.0, -0.2])
    np.testing.assert_allclose(h.to_ned(1, 2, 5, 0.3), [1, 2, 5.2])
    k = fr.UsblFrame(transponder_xyz_m=[0.5, 0.0, 0.0])
    # transponder 0.5 m ahead; heading east: the CO is 0.5 m west of the fix
    np.testing.assert_allclose(k.to_ned(0, 0, 5, math.pi / 2), [0, -0.5, 5], atol=1e-12)
    np.testing.assert_allclose(k.to_ned(0, 0, 5, None), [0, 0, 5])
    for fo in (f, g, h, k, fr.UsblFrame([3, -2, 1], 30.0, 'east_north', False, [0.1, 0.2, -0.2])):
        x, y, d = fo.from_ned([1.5, -2.5, 6.0], 0.7)
        np.testing.assert_allclose(fo.to_ned(x, y, d, 0.7), [1.5, -2.5, 6.0], atol=1e-12)
    with pytest.raises(ValueError, match='xy_axes'):
        fr.UsblFrame(xy_axes='up_down')


def test_heading_true_magnetic_declination_mount():
    h = fr.HeadingCorrection(declination_deg=2.5, mount_yaw_deg=1.0)
    assert math.degrees(h.from_true(91.0)) == pytest.approx(90.0)
    # HDG without variation: declination applied; with variation: the sentence's wins
    assert math.degrees(h.from_magnetic(88.5)) == pytest.approx(90.0)
    assert math.degrees(h.from_magnetic(88.5, 0.5, -1.0)) == pytest.approx(87.0)
    h2 = fr.HeadingCorrection(2.5, use_sentence_variation=False)
    assert math.degrees(h2.from_magnetic(88.5, None, -1.0)) == pytest.approx(91.0)
    # wrap to (-pi, pi]: 359 true -> -1 deg; 180 -> +pi
    assert math.degrees(fr.HeadingCorrection().from_true(359.0)) == pytest.approx(-1.0)
    assert fr.HeadingCorrection().from_true(180.0) == pytest.approx(math.pi)
    for psi in (-3.0, -0.1, 0.0, 1.0, 3.1):
        assert h.from_magnetic(h.to_magnetic_deg(psi)) == pytest.approx(psi)


def test_depth_correction_matches_the_ekf_inversion():
    from rov_msgs_py import contract as c
    from rov_msgs_py import convert as cv

    d = fr.DepthCorrection(1025.0, c.ATMOSPHERIC_PRESSURE_PA, 101300.0, sensor_z_m=0.1)
    # a DPT of 5.1 m at a sensor 0.1 m below the CO: the EKF must get the CO at 5.0 m
    assert cv.pressure_to_depth(d.from_depth(5.1)) == pytest.approx(5.0)
    # a pressure sensor reading 101300 Pa at the surface: the surface offset is removed
    p_sensor = 101300.0 + 1025.0 * c.GRAVITY * 5.1
    assert cv.pressure_to_depth(d.from_pressure(p_sensor)) == pytest.approx(5.0)
    assert d.sensor_pressure_for_co_depth(5.0) == pytest.approx(p_sensor)
    assert d.depth_variance_to_pressure(0.02) == pytest.approx((0.02 * 1025 * c.GRAVITY) ** 2)
    with pytest.raises(ValueError):
        fr.DepthCorrection(water_density=0.0)


def test_yaw_rate_estimator():
    e = fr.YawRateEstimator(tau_s=0.0001)
    assert e.update(0.0, 0.0) == 0.0
    assert e.update(0.1, 0.05) == pytest.approx(0.5, rel=1e-3)
    # across +-pi: the wrapped difference
    e2 = fr.YawRateEstimator(tau_s=0.0001)
    e2.update(0.0, math.pi - 0.01)
    assert e2.update(0.1, -math.pi + 0.01) == pytest.approx(0.2, rel=1e-3)
    assert e2.value(0.5) == pytest.approx(0.2, rel=1e-3)
    assert e2.value(5.0) == 0.0  # stale heading: no rate
