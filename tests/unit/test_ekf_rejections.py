"""The EKF's rejection log policy (rov_ekf/rejections.py): one rejection is INFO, a lasting run
of them one WARN, and an accepted sample after it one INFO."""

from rov_ekf.rejections import INFO, WARN, RejectionMonitor


def test_a_single_rejection_is_info():
    m = RejectionMonitor(persist_s=2.0, min_samples=3)
    assert m.on_sample('usbl', 53.0, False, 'gate: NIS 44.2')[0] == INFO
    assert m.on_sample('usbl', 54.0, True) is None
    assert m.persistent() == () and m.run_length('usbl') == 0


def test_a_lasting_run_warns_once_then_says_when_it_ends():
    m = RejectionMonitor(persist_s=2.0, min_samples=3)
    levels = [m.on_sample('dvl', 60.0 + 0.2 * k, False, 'gate')[0] for k in range(15)]
    # 0.0 .. 1.8 s: INFO; at 2.0 s (11th sample) the one WARN; after it INFO again
    assert levels[:10] == [INFO] * 10 and levels[10] == WARN and levels[11:] == [INFO] * 4
    assert m.persistent() == ('dvl',) and m.run_length('dvl') == 15
    level, text = m.on_sample('dvl', 63.2, True)
    assert level == INFO and 'accepted again' in text and '15 rejected' in text
    assert m.persistent() == ()


def test_both_the_time_and_the_count_are_needed():
    m = RejectionMonitor(persist_s=2.0, min_samples=3)
    # two fixes 5 s apart: long, but only two in a row
    assert m.on_sample('usbl', 0.0, False, 'g')[0] == INFO
    assert m.on_sample('usbl', 5.0, False, 'g')[0] == INFO
    assert m.on_sample('usbl', 6.0, False, 'g')[0] == WARN
    # many in a short time: not yet
    for k in range(20):
        assert m.on_sample('depth', 0.05 * k, False, 'g')[0] == INFO


def test_sensors_are_independent_and_reset_clears():
    m = RejectionMonitor(persist_s=1.0, min_samples=2)
    m.on_sample('dvl', 0.0, False, 'g')
    assert m.on_sample('dvl', 1.0, False, 'g')[0] == WARN
    assert m.on_sample('compass', 1.0, False, 'g')[0] == INFO
    assert m.persistent() == ('dvl',)
    m.reset()
    assert m.persistent() == () and m.run_length('dvl') == 0


def test_the_longest_run_is_kept():
    m = RejectionMonitor()
    for k in range(4):
        m.on_sample('dvl', 10.0 + 0.2 * k, False, 'g')
    m.on_sample('dvl', 11.0, True)
    m.on_sample('dvl', 20.0, False, 'g')
    assert m.longest('dvl')[0] == 4
    assert abs(m.longest('dvl')[1] - 0.6) < 1e-9 and m.longest('usbl') == (0, 0.0)
