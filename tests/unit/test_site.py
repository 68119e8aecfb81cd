"""rov_msgs_py.site without ROS: the packaged site file (the console's 25 m cage), contains,
clamp, the refusal reasons, the fade of stick commands toward the net, and bad files."""

import math

import numpy as np
import pytest

from rov_bringup.console_state import DEFAULT_CAGE, cage_json
from rov_bringup.console_state import Cage as ConsoleCage
from rov_msgs_py.site import DEFAULT_SITE_FILE, Cage, load_site


def test_packaged_site_is_the_console_cage():
    site = load_site()
    c = site.cage
    assert site.path == DEFAULT_SITE_FILE
    # the console (and Foxglove) draw the site's cage itself, not a display setting of their own
    assert ConsoleCage is Cage and DEFAULT_CAGE == c
    j = cage_json(c, site.path)
    assert (j['center_n'], j['center_e'], j['radius_m'], j['depth_m']) == (
        c.centre_n,
        c.centre_e,
        c.radius_m,
        c.depth_m,
    )
    assert (j['margin_m'], j['inner_radius_m'], j['max_depth_m']) == (2.0, 23.0, 18.0)
    assert c.margin_m == 2.0 and c.inner_radius_m == 23.0 and c.max_depth_m == 18.0


def test_contains_and_reasons():
    c = Cage(centre_n=10.0, centre_e=-5.0, radius_m=25.0, depth_m=20.0, margin_m=2.0)
    assert c.contains([10.0, -5.0, 5.0]) and c.contains([33.0, -5.0, 18.0, 1.2])
    assert c.reason([33.0, -5.0, 18.0]) is None
    assert not c.contains([33.01, -5.0, 5.0])
    why = c.reason([40.0, -5.0, 5.0, 0.0], 'goto goal')
    assert why == (
        'goto goal [40.00, -5.00] N-E is 30.00 m from the cage centre [10, -5], beyond 23 m '
        '(radius 25 - margin 2)'
    )
    assert c.reason([10.0, -5.0, 18.5]).startswith('setpoint depth 18.50 m is below 18 m')
    assert 'above the surface' in c.reason([10.0, -5.0, -0.5])
    assert c.reason([math.nan, 0.0, 5.0]) == 'setpoint is not finite' and not c.contains(
        [0, math.nan, 1]
    )
    assert c.excursion([40.0, -5.0, 5.0]) == pytest.approx(7.0)
    assert c.excursion([10.0, -5.0, 5.0]) == 0.0
    assert c.path_reason([[10, -5, 5], [20, -5, 5]]) is None
    assert c.path_reason([[10, -5, 5], [10, 30, 5]]).startswith('path waypoint 1 [10.00, 30.00]')


def test_clamp_projects_into_the_allowed_region():
    c = Cage()
    p = c.clamp([30.0, 40.0, 25.0, 1.5])
    assert math.hypot(p[0], p[1]) == pytest.approx(23.0) and p[0] / p[1] == pytest.approx(0.75)
    assert p[2] == 18.0 and p[3] == 1.5 and c.contains(p)
    q = [3.0, -4.0, 6.0, 0.2]
    assert list(c.clamp(q)) == q  # inside: the same numbers
    assert c.clamp([0.0, 0.0, -1.0])[2] == 0.0


def test_fade_only_toward_the_net():
    c = Cage(radius_m=25.0, margin_m=2.0, fade_m=1.0)
    np.testing.assert_allclose(c.fade([0.0, 0.0, 5.0], [1.0, 1.0, 1.0]), [1.0, 1.0, 1.0])
    np.testing.assert_allclose(c.fade([21.0, 0.0, 5.0], [1.0, 1.0, 0.0]), [1.0, 1.0, 0.0])
    np.testing.assert_allclose(c.fade([22.5, 0.0, 5.0], [1.0, 1.0, 0.0]), [0.5, 1.0, 0.0])
    np.testing.assert_allclose(c.fade([23.0, 0.0, 5.0], [1.0, 1.0, 0.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(c.fade([24.0, 0.0, 5.0], [-1.0, 0.3, 0.0]), [-1.0, 0.3, 0.0])
    # at 45 deg: only the radial part goes
    f = c.fade([0.0, -23.0, 5.0], [0.5, -1.0, 0.0])
    np.testing.assert_allclose(f, [0.5, 0.0, 0.0], atol=1e-12)
    # down toward the bottom fades, up does not
    np.testing.assert_allclose(c.fade([0, 0, 17.5], [0.0, 0.0, 1.0]), [0, 0, 0.5])
    np.testing.assert_allclose(c.fade([0, 0, 18.0], [0.0, 0.0, -1.0]), [0, 0, -1.0])


def test_bad_cages_and_files(tmp_path):
    with pytest.raises(ValueError, match='margin'):
        Cage(radius_m=2.0, margin_m=3.0)
    with pytest.raises(ValueError, match='fade'):
        Cage(radius_m=5.0, margin_m=2.0, fade_m=4.0)
    with pytest.raises(ValueError, match='finite'):
        Cage(radius_m=math.inf)
    f = tmp_path / 'site.yaml'
    f.write_text('cage:\n  radius_m: 10\n  colour: red\n')
    with pytest.raises(ValueError, match='unknown cage keys'):
        load_site(str(f))
    f.write_text('something: 1\n')
    with pytest.raises(ValueError, match='no cage'):
        load_site(str(f))
    f.write_text('cage:\n  radius_m: 10\n  margin_m: 1\n')
    c = load_site(str(f)).cage
    assert c.radius_m == 10.0 and c.depth_m == 20.0 and c.inner_radius_m == 9.0
