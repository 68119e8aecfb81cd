"""rov_sim.net without ROS: the cage's ray intersections against hand-derived values (a ray from
the centre hits at R, an off-axis chord, the flat and conical bottoms, the leaning wall of the
deformed net), the deformed radius at a known point, distance, azimuth / depth, contact, the
config file; and hypothesis properties (every hit lies on the net, rays down always hit)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rov_msgs_py.site import load_site
from rov_sim.net import NetCage, NetConfig, load_net, load_net_config

R, H = 25.0, 20.0
FLAT = NetCage(0.0, 0.0, R, H, NetConfig(bottom='flat'))
CONE = NetCage(0.0, 0.0, R, H, NetConfig(bottom='cone', cone_depth_m=5.0))
#: 0.35 m/s north with U_ref 0.7 m/s: tan(lean) = (0.35 / 0.7)^2 = 0.25
CUR = (0.35, 0.0)
K = 0.25


def test_packaged_net_is_the_site_cage():
    net = load_net()
    c = load_site().cage
    assert (net.centre_n, net.centre_e, net.radius_m, net.depth_m) == (
        c.centre_n,
        c.centre_e,
        c.radius_m,
        c.depth_m,
    )
    assert load_net_config() == net.config


@pytest.mark.parametrize('az_deg', [0.0, 37.0, 90.0, 180.0, -123.0])
def test_ray_from_the_centre_hits_at_the_radius(az_deg):
    a = math.radians(az_deg)
    assert FLAT.ray([0, 0, 5], [math.cos(a), math.sin(a), 0.0]) == pytest.approx(R, abs=1e-12)


def test_off_axis_chord():
    # from (0, 10, 5) due north: the chord's half length sqrt(R^2 - 10^2) = sqrt(525)
    assert FLAT.ray([0, 10, 5], [1, 0, 0]) == pytest.approx(math.sqrt(525.0), abs=1e-12)
    # from (-10, -10, 5) towards north-east: along d = (1, 1)/sqrt(2), |o + s d|^2 = R^2 with
    # o.d = -10 sqrt(2), |o|^2 = 200: s = 10 sqrt(2) + sqrt(200 - 200 + 625) = 14.142 + 25
    d = 1 / math.sqrt(2)
    assert FLAT.ray([-10, -10, 5], [d, d, 0]) == pytest.approx(10 * math.sqrt(2) + 25, abs=1e-12)
    # a chord that misses within the maximum range
    assert FLAT.ray([0, 10, 5], [1, 0, 0], max_range=20.0) == math.inf


def test_offset_centre():
    net = NetCage(100.0, -50.0, 10.0, 8.0)
    assert net.ray([100, -50, 3], [0, -1, 0]) == pytest.approx(10.0, abs=1e-12)
    assert net.azimuth_depth([100, -40, 3]) == pytest.approx((math.pi / 2, 3.0))


def test_flat_and_conical_bottoms():
    assert FLAT.ray([0, 0, 5], [0, 0, 1]) == pytest.approx(15.0, abs=1e-12)
    # 45 deg down towards north from (0, 0, 5): the wall at s cos45 = 25 is at depth
    # 5 + 25 = 30 > H, so the bottom: s sin45 = 15 -> s = 15 sqrt(2)
    d = 1 / math.sqrt(2)
    assert FLAT.ray([0, 0, 5], [d, 0, d]) == pytest.approx(15 * math.sqrt(2), abs=1e-12)
    # the cone's tip is 5 m below the ring, on the axis: 25 - 5 = 20 m straight down
    assert CONE.ray([0, 0, 5], [0, 0, 1]) == pytest.approx(20.0, abs=1e-12)
    # horizontal at D = 22 in the cone: the section radius 25 (25 - 22) / 5 = 15
    assert CONE.ray([0, 0, 22], [0, 1, 0]) == pytest.approx(15.0, abs=1e-12)
    assert CONE.section_radius(22.0) == pytest.approx(15.0)
    assert CONE.bottom_depth_m == 25.0 and FLAT.bottom_depth_m == 20.0
    # upward rays leave through the surface: no target
    assert FLAT.ray([0, 0, 5], [0, 0, -1]) == math.inf


def test_deformed_radius_at_known_points():
    # at D = 8 the section's centre is k D = 2 m downstream (north)
    assert FLAT.displacement(8.0, CUR) == pytest.approx((2.0, 0.0))
    assert FLAT.radius_at(0.0, 8.0, CUR) == pytest.approx(27.0)  # downstream: R + 2
    assert FLAT.radius_at(math.pi, 8.0, CUR) == pytest.approx(23.0)  # upstream: R - 2
    assert FLAT.radius_at(math.pi / 2, 8.0, CUR) == pytest.approx(math.sqrt(625.0 - 4.0))
    # the collar does not move, the ring moves k H = 5 m; below the ring the bottom moves with it
    assert FLAT.radius_at(0.0, 0.0, CUR) == pytest.approx(25.0)
    assert FLAT.displacement(20.0, CUR) == pytest.approx((5.0, 0.0))
    assert FLAT.displacement(30.0, CUR) == pytest.approx((5.0, 0.0))
    # more with speed (quadratic) and capped at max_lean_deg (30 deg)
    assert FLAT.displacement(8.0, (0.7, 0.0))[0] == pytest.approx(8.0 * math.tan(math.radians(30)))
    assert FLAT.displacement(8.0, (0.0, 0.175))[1] == pytest.approx(0.5)
    # no deformation when switched off
    assert FLAT.with_config(deformation=False).radius_at(0.0, 8.0, CUR) == 25.0


def test_ray_on_the_leaning_wall():
    # horizontal from the centre at D = 8: the displaced circle, 27 m north
    assert FLAT.ray([0, 0, 8], [1, 0, 0], CUR) == pytest.approx(27.0, abs=1e-12)
    # 10 deg down towards north: n - k D = 25 on the downstream wall, n = s cos b,
    # D = 8 + s sin b -> s = 27 / (cos b - k sin b)
    b = math.radians(10.0)
    s = 27.0 / (math.cos(b) - K * math.sin(b))
    assert FLAT.ray([0, 0, 8], [math.cos(b), 0, math.sin(b)], CUR) == pytest.approx(s, abs=1e-12)
    # straight down: the flat bottom, still 12 m below (it moves sideways, not up)
    assert FLAT.ray([0, 0, 8], [0, 0, 1], CUR) == pytest.approx(12.0, abs=1e-12)


def test_distance():
    assert FLAT.distance([0, 0, 5]) == pytest.approx(15.0)  # the bottom is nearer than the wall
    assert FLAT.distance([20, 0, 5]) == pytest.approx(5.0)
    assert FLAT.distance([0, 0, 19]) == pytest.approx(1.0)
    assert FLAT.distance([26, 0, 5]) == pytest.approx(-1.0)
    assert FLAT.distance([0, 0, 21]) == pytest.approx(-1.0)
    # the leaning downstream wall at D = 8: the line n = 25 + k D in the meridional plane,
    # perpendicular distance from (20, 8): |20 - 2 - 25| / sqrt(1 + k^2)
    assert FLAT.distance([20, 0, 8], CUR) == pytest.approx(7.0 / math.sqrt(1 + K * K), abs=1e-12)
    # upstream the wall came 2 m nearer
    assert FLAT.distance([-20, 0, 8], CUR) == pytest.approx(3.0 / math.sqrt(1 + K * K), abs=1e-12)
    # the cone: above its generator from (25, 20) to (0, 25): from (0, 24) straight up to it
    # is 1 m, perpendicular 1 * 25 / sqrt(25^2 + 5^2)
    assert CONE.distance([0, 0, 24]) == pytest.approx(25 / math.sqrt(650.0), abs=1e-12)
    assert CONE.distance([0, 0, 26]) < 0.0


def test_contact():
    assert FLAT.contact([24.5, 0, 5], clearance_m=1.0)
    assert not FLAT.contact([23.5, 0, 5], clearance_m=1.0)
    assert FLAT.contact([-23.5, 0, 8], CUR, clearance_m=1.0)  # the upstream net came closer
    assert FLAT.contact([30.0, 0, 5])  # outside


@pytest.mark.parametrize(
    'pos, az',
    [
        ([10, 0, 3], 0.0),
        ([0, 10, 3], math.pi / 2),
        ([0, -10, 3], -math.pi / 2),
        ([-10, 0, 3], -math.pi),
    ],
)
def test_azimuth_depth(pos, az):
    a, d = FLAT.azimuth_depth(pos)
    assert a == pytest.approx(az) and -math.pi <= a < math.pi and d == 3.0


def test_normal():
    assert FLAT.normal([25, 0, 5]) == pytest.approx((1.0, 0.0, 0.0))
    assert FLAT.normal([0, 0, 20.5]) == (0.0, 0.0, 1.0)
    # the leaning wall's outward normal tilts up: (1, 0, -k) / sqrt(1 + k^2)
    n = FLAT.normal([27, 0, 8], CUR)
    assert n == pytest.approx((1 / math.sqrt(1 + K * K), 0.0, -K / math.sqrt(1 + K * K)))


def test_bad_config(tmp_path):
    with pytest.raises(ValueError, match='bottom'):
        NetConfig(bottom='round')
    with pytest.raises(ValueError, match='cone_depth_m'):
        NetConfig(bottom='cone', cone_depth_m=0.0)
    with pytest.raises(ValueError, match='lean_ref'):
        NetConfig(lean_ref_speed_m_s=0.0)
    with pytest.raises(ValueError, match='radius'):
        NetCage(0, 0, -1.0, 5.0)
    p = tmp_path / 'net.yaml'
    p.write_text('net: {bottom: flat, colour: green}\n')
    with pytest.raises(ValueError, match='unknown net keys'):
        load_net_config(str(p))


_coord = st.floats(-0.9, 0.9)
_dirs = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: math.sqrt(sum(x * x for x in v)) > 0.1
)


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(_coord, _coord, st.floats(0.05, 0.95)),
    _dirs,
    st.sampled_from([FLAT, CONE]),
    st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
)
def test_every_hit_lies_on_the_net(frac, d, net, cur):
    # an origin inside the (possibly deformed) cage, a random direction
    z = frac[2] * H
    dn, de = net.displacement(z, cur)
    o = [dn + frac[0] * R * 0.7, de + frac[1] * R * 0.7, z]
    n = math.sqrt(sum(x * x for x in d))
    u = [x / n for x in d]
    s = net.ray(o, u, cur)
    if u[2] > 0.0:  # downwards: the net closes the cage below, there is always a hit
        assert math.isfinite(s)
    if math.isfinite(s):
        p = [o[i] + s * u[i] for i in range(3)]
        assert abs(net.distance(p, cur)) < 1e-6
        assert 0.0 <= p[2] <= net.bottom_depth_m + 1e-9
        # nothing nearer along the ray: the point halfway is inside
        assert net.distance([o[i] + 0.5 * s * u[i] for i in range(3)], cur) > 0.0


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(0.0, H),
    st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
)
def test_radius_at_matches_the_horizontal_ray(az, z, cur):
    r = FLAT.radius_at(az, z, cur)
    s = FLAT.ray([0.0, 0.0, z], [math.cos(az), math.sin(az), 0.0], cur)
    assert r == pytest.approx(s, abs=1e-9)
