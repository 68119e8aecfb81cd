"""The recorder's decisions without rclpy (rov_bringup/recorder_core.py)."""

import json

import pytest

from rov_bringup import recorder_core as rc

pytestmark = [pytest.mark.unit, pytest.mark.quick]


def test_log_time_mode():
    assert rc.log_time_mode('auto', True) == 'clock'
    assert rc.log_time_mode('auto', False) == 'receive'
    assert rc.log_time_mode('receive', True) == 'receive'


def test_topic_filter():
    f = rc.TopicFilter('/rov', include_rosout=True)
    assert f.wanted('/rov/odometry/filtered') and f.wanted('/clock') and f.wanted('/rosout')
    assert not f.wanted('/other/x') and not f.wanted('/rovx')
    assert not rc.TopicFilter('/rov', include_rosout=False).wanted('/rosout')
    assert f.absolute(['dp/state', '/clock']) == {'/rov/dp/state', '/clock'}


def test_record_policies_follow_the_weakest_publisher():
    rel_tl = dict(reliability='reliable', durability='transient_local')
    be_vol = dict(reliability='best_effort', durability='volatile')
    assert rc.record_policies([rel_tl]) == (True, True)
    assert rc.record_policies([rel_tl, be_vol]) == (False, False)


def test_status_and_summary():
    s = dict(dropped=0, lost=0, written=5, channels=2, queue_max=3, queue_size=10,
             taker_cpu_s=0.5, writer_cpu_s=0.25)  # fmt: skip
    assert rc.status(s, None) == (False, 'recording')
    assert rc.status(dict(s, lost=2), None) == (True, '0 dropped, 2 lost')
    assert rc.status(s, 'disk full') == (True, 'writer failed: disk full')
    assert rc.summary('/x.mcap', s) == (
        '/x.mcap: 5 messages on 2 topics, 0 dropped, 0 lost, queue high-water 3 of 10, '
        'threads cpu 0.75 s'
    )


def test_file_metadata():
    m = rc.file_metadata('/rov', 'clock', {'scenario': 'paper-4.1', 'metrics_from_s': 25.0})
    assert m['rov_dp']['namespace'] == '/rov' and 'sim time' in m['rov_dp']['log_time']
    assert json.loads(m['rov_dp_run']['metrics_from_s']) == 25.0
    assert 'rov_dp_run' not in rc.file_metadata('/rov', 'receive', None)
