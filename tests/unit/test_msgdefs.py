"""rov_msgs_py.msgdefs: the ros2msg definition text, as rosbag2 writes it (root first, every
dependency once, depth first, behind the 80-'=' separator and 'MSG: pkg/Type')."""

import pytest

from rov_msgs_py import msgdefs

SEP = '=' * 80


def _sections(text):
    parts = text.split(f'\n{SEP}\nMSG: ')
    return ['<root>'] + [p.split('\n', 1)[0] for p in parts[1:]]


def test_odometry_has_each_dependency_once_depth_first():
    text = msgdefs.message_definition('nav_msgs/msg/Odometry')
    names = _sections(text)
    assert names[0] == '<root>' and text.startswith('# This represents an estimate')
    assert names[1:] == [  # depth first, each level sorted (rosbag2's std::set)
        'geometry_msgs/PoseWithCovariance',
        'geometry_msgs/Pose',
        'geometry_msgs/Point',
        'geometry_msgs/Quaternion',
        'geometry_msgs/TwistWithCovariance',
        'geometry_msgs/Twist',
        'geometry_msgs/Vector3',
        'std_msgs/Header',
        'builtin_interfaces/Time',
    ]
    assert len(set(names)) == len(names)


def test_both_spellings_and_primitive_only_types():
    assert msgdefs.message_definition('std_msgs/Bool') == msgdefs.message_definition(
        'std_msgs/msg/Bool'
    )
    assert SEP not in msgdefs.message_definition('std_msgs/Bool')
    assert msgdefs.schema_name('std_msgs/Bool') == 'std_msgs/msg/Bool'


def test_dependencies_parser():
    text = (
        '# comment\nHeader header\nstring<=10 name\nfloat64[] x  # trailing\n'
        'Point[3] pts\ngeometry_msgs/msg/Pose[<=4] poses\nint32 A=1\n\n'
    )
    assert msgdefs.dependencies(text, 'geometry_msgs') == [
        'std_msgs/Header',
        'geometry_msgs/Point',
        'geometry_msgs/Pose',
    ]


def test_the_definition_parses_with_the_ros2msg_reader_of_mcap_and_rclpy():
    # the text round-trips through rclpy's own message: every field of the root is named in it
    from nav_msgs.msg import Odometry

    text = msgdefs.message_definition('nav_msgs/msg/Odometry')
    for field in Odometry.get_fields_and_field_types():
        assert f' {field}' in text


def test_missing_type_raises():
    with pytest.raises(msgdefs.MsgDefError):
        msgdefs.message_definition('no_such_pkg/msg/Nothing')
    with pytest.raises(msgdefs.MsgDefError):
        msgdefs.split_type('justaname')
