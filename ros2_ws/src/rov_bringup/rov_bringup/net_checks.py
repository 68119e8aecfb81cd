"""How the net model and the net-relative estimator were checked (issue 28), as numbers:
``python -m rov_bringup.net_checks [--out DIR]`` prints them and writes DIR/net_model.md and
.json (docs/results). The unit tests (tests/unit/test_net.py, test_net_relative.py,
test_bridge_forward_dvl.py) assert the same properties with their bounds; this prints the
values measured.

* ray-net intersections against values derived by hand (docs/net.md);
* the plane fit on known planes: the largest error over random planes, 4 beams and every 3;
* the covariance propagated from the range noise against the spread of noisy fits;
* the fit on the simulated 25 m cage from 1.5 m (curvature) at several headings;
* the fit on the genuine A50 report of the Water Linked protocol page against its altitude.
"""

import argparse
import json
import math
import os

import numpy as np

K = 0.25  # tan(lean) of the deformed cases: 0.35 m/s north with U_ref 0.7 m/s
CUR = (0.35, 0.0)
A37 = math.radians(37.0)


def ray_checks():
    from rov_sim.net import NetCage, NetConfig

    flat = NetCage(0.0, 0.0, 25.0, 20.0, NetConfig(bottom='flat'))
    cone = NetCage(0.0, 0.0, 25.0, 20.0, NetConfig(bottom='cone', cone_depth_m=5.0))
    d2 = 1 / math.sqrt(2)
    b = math.radians(10.0)
    cases = [
        (
            'centre, horizontal, azimuth 37 deg',
            flat.ray([0, 0, 5], [math.cos(A37), math.sin(A37), 0]),
            25.0,
        ),
        ('chord from (0, 10) north', flat.ray([0, 10, 5], [1, 0, 0]), math.sqrt(525.0)),
        (
            'from (-10, -10) north-east',
            flat.ray([-10, -10, 5], [d2, d2, 0]),
            10 * math.sqrt(2) + 25,
        ),
        ('45 deg down to the flat bottom', flat.ray([0, 0, 5], [d2, 0, d2]), 15 * math.sqrt(2)),
        ('down to the cone tip', cone.ray([0, 0, 5], [0, 0, 1]), 20.0),
        ('horizontal in the cone at D = 22', cone.ray([0, 0, 22], [0, 1, 0]), 15.0),
        ('deformed, downstream at D = 8', flat.ray([0, 0, 8], [1, 0, 0], CUR), 27.0),
        ('deformed, upstream radius at D = 8', flat.radius_at(math.pi, 8.0, CUR), 23.0),
        (
            'deformed, 10 deg down onto the leaning wall',
            flat.ray([0, 0, 8], [math.cos(b), 0, math.sin(b)], CUR),
            27.0 / (math.cos(b) - K * math.sin(b)),
        ),
        (
            'deformed wall distance from (20, 0, 8)',
            flat.distance([20, 0, 8], CUR),
            7 / math.sqrt(1 + K * K),
        ),
    ]
    return [dict(case=n, computed=v, by_hand=h, error=abs(v - h)) for n, v, h in cases]


def _plane_ranges(g, d, rel, tilt=0.0, roll=0.0, pitch=0.0):
    from rov_msgs_py.kinematics import Rzyx

    n = np.array([math.cos(tilt) * math.cos(rel), math.cos(tilt) * math.sin(rel), math.sin(tilt)])
    n = Rzyx(roll, pitch, 0.0).T @ n  # the levelled normal in the (rolled, pitched) body
    return (d - n @ g.origin_body) / (g.beams_body @ n)


def attitude_checks():
    """The EKF node fits without roll and pitch (its filter is 4-DOF): the error that makes on
    a vertical net, 1.5 m off, for the 6-DOF plant's small angles."""
    from rov_ekf.net_relative import NetRelativeEstimator
    from rov_msgs_py.dvl_forward import geometry

    g = geometry()
    est = NetRelativeEstimator()
    out = []
    for roll, pitch, rel in ((2.0, 0.0, 0.0), (0.0, 2.0, 0.0), (2.0, 2.0, 17.0), (5.0, 5.0, 17.0)):
        r = _plane_ranges(g, 1.5, math.radians(rel), 0.0, math.radians(roll), math.radians(pitch))
        d, rr = est.fit(r)[0][:2]
        out.append(
            dict(
                roll_deg=roll,
                pitch_deg=pitch,
                rel_heading_deg=rel,
                distance_err_m=d - 1.5,
                rel_heading_err_deg=math.degrees(rr) - rel,
            )
        )
    return out


def fit_checks(n=300, seed=1):
    from rov_ekf.net_relative import NetRelativeEstimator
    from rov_msgs_py.dvl_forward import geometry

    g = geometry()
    est = NetRelativeEstimator()
    rng = np.random.default_rng(seed)
    worst = {'4 beams': [0.0, 0.0], '3 beams': [0.0, 0.0]}
    for _ in range(n):
        d, rel, tilt = rng.uniform(0.8, 10.0), rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)
        r = _plane_ranges(g, d, rel, tilt)
        sets = [('4 beams', r)] + [
            ('3 beams', np.where(np.arange(4) == k, np.nan, r)) for k in range(4)
        ]
        for key, rr in sets:
            f = est.fit(rr)[0]
            worst[key][0] = max(worst[key][0], abs(f[0] - d))
            worst[key][1] = max(worst[key][1], abs(f[1] - rel))
    return dict(
        planes=n,
        **{k: dict(distance_err_max_m=v[0], heading_err_max_rad=v[1]) for k, v in worst.items()},
    )


def covariance_checks(n=4000, seed=5):
    from rov_ekf.net_relative import NetRelativeEstimator, fit_plane
    from rov_msgs_py.dvl_forward import geometry

    g = geometry()
    est = NetRelativeEstimator()
    rng = np.random.default_rng(seed)
    out = []
    for d, rel_deg in ((1.5, 0.0), (1.5, 15.0), (4.0, -10.0)):
        r0 = _plane_ranges(g, d, math.radians(rel_deg))
        cov = est.fit(r0)[0][2]
        sig = np.array([est.sigma(x) for x in r0])
        noisy = r0 + sig * rng.standard_normal((n, 4))
        fits = np.array([fit_plane(g.hit_points_body(r))[:2] for r in noisy])
        mc = np.cov(fits.T)
        out.append(
            dict(
                distance_m=d,
                rel_heading_deg=rel_deg,
                samples=n,
                sigma_d_predicted_m=math.sqrt(cov[0, 0]),
                sigma_d_monte_carlo_m=math.sqrt(mc[0, 0]),
                sigma_r_predicted_deg=math.degrees(math.sqrt(cov[1, 1])),
                sigma_r_monte_carlo_deg=math.degrees(math.sqrt(mc[1, 1])),
                corr_predicted=cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]),
                corr_monte_carlo=mc[0, 1] / math.sqrt(mc[0, 0] * mc[1, 1]),
            )
        )
    return out


def cage_checks():
    from rov_ekf.net_relative import NetRelativeEstimator
    from rov_msgs_py.dvl_forward import geometry
    from rov_msgs_py.kinematics import Rzyx
    from rov_sim.net import NetCage
    from rov_sim.sensors.sensor_dvl_forward import ForwardDvlModel

    g = geometry()
    net = NetCage(0.0, 0.0, 25.0, 20.0)
    m = ForwardDvlModel(g, net, np.random.default_rng(1), False)
    out = []
    for hd in (0.0, 10.0, -20.0, 30.0):
        psi = math.radians(hd)
        s = m.measure(0, [23.5, 0.0, 5.0], Rzyx(0, 0, psi), [0, 0, 0], [0, 0, 0])
        d, rel = NetRelativeEstimator().fit(s.ranges)[0][:2]
        foot = np.nanmean(g.hit_points_body(s.ranges), axis=0)
        pf = np.array([23.5, 0.0, 5.0]) + Rzyx(0, 0, psi) @ foot
        true_rel = math.remainder(math.atan2(pf[1], pf[0]) - psi, 2 * math.pi)
        out.append(
            dict(
                heading_deg=hd,
                distance_m=d,
                distance_err_m=d - 1.5,
                rel_heading_deg=math.degrees(rel),
                rel_heading_err_deg=math.degrees(rel - true_rel),
            )
        )
    return out


def a50_check(samples_dir):
    from rov_bridge.forward_dvl import ForwardDvlDecoder
    from rov_ekf.net_relative import NetRelativeEstimator, NetRelativeParams
    from rov_msgs_py.dvl_forward import geometry

    path = os.path.join(samples_dir, 'waterlinked_docs_dvl_protocol.txt')
    if not os.path.exists(path):
        return None
    text = open(path, encoding='utf-8').read()
    block = text.split('## sample json_velocity_v3_1 ')[1].split('\n## sample')[0]
    body = '\n'.join(ln for ln in block.splitlines()[1:] if not ln.startswith('## '))
    m = ForwardDvlDecoder().decode(body)
    est = NetRelativeEstimator(NetRelativeParams(geometry=geometry({'position': [0, 0, 0]})))
    d, rel, _, rms, n = est.fit(m.ranges)[0]
    alt = json.loads(body)['altitude']
    return dict(
        ranges_m=m.ranges.tolist(),
        fit_distance_m=d,
        a50_altitude_m=alt,
        difference_m=d - alt,
        residual_rms_m=rms,
    )


def run(samples_dir):
    return dict(
        rays=ray_checks(),
        fit=fit_checks(),
        covariance=covariance_checks(),
        cage=cage_checks(),
        attitude=attitude_checks(),
        a50=a50_check(samples_dir),
    )


def markdown(r) -> str:
    L = ['# The net model and the net-relative estimator, checked (issue 28)', '']
    L += [
        'Written by `python -m rov_bringup.net_checks --out docs/results` '
        '(rov_bringup/net_checks.py); '
        'the model: [../net.md](../net.md).',
        '',
        '## Ray-net intersections against hand-derived values',
        '',
        '| case | computed (m) | by hand (m) | error (m) |',
        '|---|---|---|---|',
    ]
    L += [
        f'| {x["case"]} | {x["computed"]:.12g} | {x["by_hand"]:.12g} | {x["error"]:.1e} |'
        for x in r['rays']
    ]
    f = r['fit']
    L += [
        '',
        f'## The plane fit on {f["planes"]} known planes (distance 0.8-10 m, heading +-0.5 rad, '
        'tilt +-0.3 rad)',
        '',
        '| beams | largest distance error (m) | largest heading error (rad) |',
        '|---|---|---|',
    ]
    L += [
        f'| {k} | {f[k]["distance_err_max_m"]:.1e} | {f[k]["heading_err_max_rad"]:.1e} |'
        for k in ('4 beams', '3 beams')
    ]
    L += [
        '',
        '## Covariance from the range noise against the spread of noisy fits',
        '',
        '| plane | sigma d predicted / Monte Carlo (mm) | sigma heading predicted / Monte Carlo '
        '(deg) | correlation predicted / Monte Carlo |',
        '|---|---|---|---|',
    ]
    for x in r['covariance']:
        L.append(
            f'| {x["distance_m"]:g} m, {x["rel_heading_deg"]:g} deg ({x["samples"]} fits) | '
            f'{1e3 * x["sigma_d_predicted_m"]:.3f} / {1e3 * x["sigma_d_monte_carlo_m"]:.3f} | '
            f'{x["sigma_r_predicted_deg"]:.3f} / {x["sigma_r_monte_carlo_deg"]:.3f} | '
            f'{x["corr_predicted"]:.3f} / {x["corr_monte_carlo"]:.3f} |'
        )
    L += [
        '',
        '## The fit on the simulated 25 m cage, 1.5 m from the wall (no noise)',
        '',
        '| vehicle heading (deg; the wall normal: 0) | distance (m) | error (m) | '
        'relative heading (deg) | error vs the wall normal at the footprint (deg) |',
        '|---|---|---|---|---|',
    ]
    L += [
        f'| {x["heading_deg"]:g} | {x["distance_m"]:.4f} | {x["distance_err_m"]:+.4f} | '
        f'{x["rel_heading_deg"]:.3f} | {x["rel_heading_err_deg"]:+.4f} |'
        for x in r['cage']
    ]
    L += [
        '',
        '## Roll and pitch left out (the EKF node fits with 0: its filter is 4-DOF)',
        '',
        '| roll, pitch (deg) | relative heading (deg) | distance error (m) | heading error (deg) |',
        '|---|---|---|---|',
    ]
    L += [
        f'| {x["roll_deg"]:g}, {x["pitch_deg"]:g} | {x["rel_heading_deg"]:g} | '
        f'{x["distance_err_m"]:+.1e} | {x["rel_heading_err_deg"]:+.3f} |'
        for x in r['attitude']
    ]
    a = r['a50']
    L += ['', '## The genuine A50 report of the Water Linked protocol page', '']
    if a is None:
        L.append('(../shared/protocol-samples not found)')
    else:
        L.append(
            f'Beam distances {", ".join(f"{x:.4f}" for x in a["ranges_m"])} m (the unit '
            f'looking at the bottom): the fitted plane lies {a["fit_distance_m"]:.4f} m from the '
            f'sensor, the unit reports an altitude of {a["a50_altitude_m"]:.4f} m (difference '
            f'{a["difference_m"]:+.4f} m; fit residual {a["residual_rms_m"]:.4f} m RMS).'
        )
    return '\n'.join(L) + '\n'


def main(argv=None) -> int:
    root = os.path.dirname(
        os.path.dirname(
            os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        )
    )
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--out', default=None, help='write net_model.md and net_model.json here')
    ap.add_argument(
        '--samples', default=os.path.join(os.path.dirname(root), 'shared', 'protocol-samples')
    )
    a = ap.parse_args(argv)
    r = run(a.samples)
    text = markdown(r)
    print(text)
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        with open(os.path.join(a.out, 'net_model.json'), 'w') as f:
            json.dump(r, f, indent=2)
        with open(os.path.join(a.out, 'net_model.md'), 'w') as f:
            f.write(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
