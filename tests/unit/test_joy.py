"""rov_msgs_py.joy (the gamepad mapping of the controller's joy input) and the flying
conversions of rov_msgs_py.convert (dp/path, dp/cmd_vel), without ROS nodes."""

import math

import numpy as np
import pytest

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.joy import ACTIONS, JoyError, JoyMapper, JoyMapping, load_joy_mapping


def _msg(mapping, axes=None, pressed=(), deadman=True, n_axes=6, n_buttons=21):
    a = [0.0] * n_axes
    for k, v in (axes or {}).items():
        a[k] = v
    b = [0] * n_buttons
    if mapping.deadman >= 0:
        b[mapping.deadman] = int(deadman)
    for act in pressed:
        b[mapping.buttons[act]] = 1
    return a, b


def test_the_packaged_mapping_loads_with_every_action():
    m = load_joy_mapping()
    assert set(m.buttons) == set(ACTIONS)  # "off" quoted: YAML 1.1 would read false
    assert m.deadman >= 0 and m.min_axes == 4
    assert len(set(m.buttons.values()) | {m.deadman}) == len(ACTIONS) + 1  # no button twice


def test_axes_are_scaled_and_the_deadman_zeroes_them():
    m = load_joy_mapping()
    jm = JoyMapper(m)
    (i_surge, k_surge), (i_sway, k_sway) = m.axes[0], m.axes[1]
    stick, acts = jm.update(*_msg(m, {i_surge: 0.5, i_sway: 1.0}))
    assert acts == []
    assert stick[0] == pytest.approx(0.5 * k_surge) and stick[1] == pytest.approx(k_sway)
    assert stick[2] == 0.0 and stick[3] == 0.0
    stick, _ = jm.update(*_msg(m, {i_surge: 0.5, i_sway: 1.0}, deadman=False))
    assert np.all(stick == 0.0)
    # no deadman configured: the axes always count; scale clipped into [-1, 1]
    jm = JoyMapper(JoyMapping(axes=((0, 3.0), (-1, 1.0), (-1, 1.0), (-1, 1.0))))
    stick, _ = jm.update([0.5], [])
    assert stick.tolist() == [1.0, 0.0, 0.0, 0.0]


def test_buttons_fire_on_the_press_once_and_not_at_start():
    m = load_joy_mapping()
    jm = JoyMapper(m)
    assert jm.update(*_msg(m, pressed=('assisted',)))[1] == []  # held at start-up: nothing
    assert jm.update(*_msg(m))[1] == []
    assert jm.update(*_msg(m, pressed=('assisted', 'depth_hold')))[1] == [
        'assisted',
        'depth_hold',
    ]
    assert jm.update(*_msg(m, pressed=('assisted', 'depth_hold')))[1] == []  # still held
    assert jm.update(*_msg(m, pressed=('off',), deadman=False))[1] == ['off']


@pytest.mark.parametrize(
    'axes, buttons, why',
    [
        ([0.0] * 2, [0] * 21, 'axes'),
        ([0.0] * 6, [0] * 3, 'buttons'),
        ([float('nan')] + [0.0] * 5, [0] * 21, 'finite'),
        ([1.5] + [0.0] * 5, [0] * 21, 'within'),
        ([0.0] * 6, [2] + [0] * 20, '0 or 1'),
    ],
)
def test_a_message_no_joystick_gives_is_rejected(axes, buttons, why):
    m = load_joy_mapping()
    jm = JoyMapper(m)
    jm.update(*_msg(m))
    with pytest.raises(JoyError, match=why):
        jm.update(axes, buttons)
    # its buttons are not recorded: a press after it still fires
    assert jm.update(*_msg(m, pressed=('hold',)))[1] == ['hold']


@pytest.mark.parametrize(
    'text, why',
    [
        ('axes: {surge: {index: 1, scale: 1.0}}\nbuttons: {off: 4}\n', 'quote'),
        ('axes: {thrust: {index: 1}}\n', 'axes must map'),
        ('axes: {surge: {index: -3}}\n', 'index'),
        ('axes: {surge: {index: 1, scale: .nan}}\n', 'scale'),
        ('buttons: {warp: 2}\n', 'not one of'),
        ('deadman: 1.5\n', 'deadman'),
        ('gain: 2\n', 'keys'),
        ('[1, 2\n', 'cannot be read'),
    ],
)
def test_a_bad_mapping_file_says_why(tmp_path, text, why):
    f = tmp_path / 'joy.yaml'
    f.write_text(text)
    with pytest.raises(ValueError, match=why) as e:
        load_joy_mapping(str(f))
    assert str(f) in str(e.value)


def test_path_conversion_checks_frame_count_and_values():
    wp = [[1.0, 2.0, 5.0], [3.0, -1.0, 6.0]]
    np.testing.assert_array_equal(cv.path_from_msg(cv.path_to_msg(1.0, wp)), wp)
    m = cv.path_to_msg(0.0, wp)
    m.header.frame_id = ''  # '' = map_ned
    m.poses[0].header.frame_id = ''
    assert cv.path_from_msg(m).shape == (2, 3)
    bad = []
    m = cv.path_to_msg(0.0, wp)
    m.header.frame_id = 'odom'
    bad.append((m, 'frame'))
    m = cv.path_to_msg(0.0, wp)
    m.poses[1].header.frame_id = c.BODY_FRAME
    bad.append((m, 'pose 1 frame'))
    bad.append((cv.path_to_msg(0.0, np.zeros((0, 3))), '0 poses'))
    bad.append((cv.path_to_msg(0.0, np.zeros((cv.MAX_PATH_POSES + 1, 3))), 'poses'))
    bad.append((cv.path_to_msg(0.0, [[1.0, float('inf'), 5.0]]), 'non-finite'))
    for m, why in bad:
        with pytest.raises(cv.MessageError, match=why):
            cv.path_from_msg(m)


def test_cmd_vel_conversion_checks_frame_values_and_the_unused_rates():
    v = [0.2, -0.1, 0.05, math.radians(5.0)]
    np.testing.assert_allclose(cv.cmd_vel_from_msg(cv.cmd_vel_to_msg(0.0, v)), v)
    m = cv.cmd_vel_to_msg(0.0, v)
    m.header.frame_id = ''
    np.testing.assert_allclose(cv.cmd_vel_from_msg(m), v)
    m.header.frame_id = c.WORLD_FRAME
    with pytest.raises(cv.MessageError, match='frame'):
        cv.cmd_vel_from_msg(m)
    m = cv.cmd_vel_to_msg(0.0, v)
    m.twist.linear.y = float('nan')
    with pytest.raises(cv.MessageError, match='non-finite'):
        cv.cmd_vel_from_msg(m)
    m = cv.cmd_vel_to_msg(0.0, v)
    m.twist.angular.y = 0.1
    with pytest.raises(cv.MessageError, match='roll / pitch'):
        cv.cmd_vel_from_msg(m)
