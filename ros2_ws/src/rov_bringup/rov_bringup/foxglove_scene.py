"""The Foxglove 3D scene of the suite (foxglove-sdk schemas; no rclpy), built from the console's
state (``console_state.ConsoleState``): the net cage of the site file (cylinder, and the
margin's ring: radius - margin at depth 0 and at depth - margin, the line the geofence keeps
setpoints, paths and surveys inside), the vehicle at the estimate (box + heading arrow), its
ghost at ground truth (sim only), the setpoint (sphere + arrow), the stop point (the setpoint
DP holds in station: a ring of the in-position tolerance), the active plan (``plan``: the goto
goal, the path or the survey as a line through its waypoints, spheres at them), the last USBL
fixes (spheres), the track and the estimate's 2-sigma N-E covariance ellipse.

With the forward DVL on (issue 28; ``console_net.NetView``): the net plane the estimator
fitted (``net_plane``: a 2 x 2 m square at the foot of the perpendicular, normal to its
heading, green while locked, grey after the lock is lost, and a line from the vehicle to it)
and the camera coverage (``net_coverage``: the seen cells of net/coverage as a green band on the
cage cylinder, one quad per run of seen cells along a depth row, split every
COVERAGE_SEGMENT_CELLS so that it follows the curve; :func:`coverage_entity`, sent when a new
map arrives).

Everything is in ``map_ned`` (the contract's world frame, z down); :func:`frame_transforms`
gives the z-up display frame ``world`` (x North, y West, z up: ``map_ned`` rotated 180 deg about
North) that the shipped layout (``config/foxglove_layout.json``) follows.
"""

import math
from typing import List, Sequence, Tuple

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

from rov_bringup.console_state import ConsoleState
from rov_msgs_py import contract as c

DISPLAY_FRAME = 'world'
VEHICLE_SIZE = (0.9, 0.6, 0.5)  # m, about the Argus Mini's
ELLIPSE_SIGMA = 2.0

CAGE_COLOR = Color(r=0.37, g=0.66, b=0.83, a=0.18)
EST_COLOR = Color(r=1.0, g=0.82, b=0.29, a=0.95)
TRUTH_COLOR = Color(r=0.62, g=0.9, b=0.63, a=0.35)
SP_COLOR = Color(r=1.0, g=0.42, b=0.42, a=0.9)
USBL_COLOR = Color(r=0.44, g=0.76, b=1.0, a=0.8)
TRACK_COLOR = Color(r=0.79, g=0.64, b=0.23, a=0.9)
MARGIN_COLOR = Color(r=1.0, g=0.55, b=0.2, a=0.9)
PLAN_COLOR = Color(r=0.3, g=1.0, b=0.85, a=0.95)
STOP_COLOR = Color(r=1.0, g=1.0, b=1.0, a=0.9)
#: the stop point's ring: the controller's in-position N-E tolerance (supervisor.IN_POSITION_TOL)
STOP_RING_M = 0.10
RING_POINTS = 72
NET_LOCKED_COLOR = Color(r=0.25, g=0.9, b=0.45, a=0.6)
NET_LOST_COLOR = Color(r=0.6, g=0.6, b=0.6, a=0.35)
COVERAGE_COLOR = Color(r=0.25, g=0.85, b=0.45, a=0.75)
#: the net plane's square (m) and thickness (m)
NET_PLANE_SIZE = 2.0
#: a run of seen cells is drawn as quads of at most this many cells (0.25 m cells at R = 25 m:
#: 2 m chords, 2 cm from the circle)
COVERAGE_SEGMENT_CELLS = 8
#: the band sits this much inside the net (m), so it is not hidden in the cage cylinder
COVERAGE_INSET_M = 0.05


def _ring(n, e, d, r, k=RING_POINTS):
    return [
        Point3(
            x=n + r * math.cos(2 * math.pi * i / k), y=e + r * math.sin(2 * math.pi * i / k), z=d
        )
        for i in range(k + 1)
    ]


def _line(points, color, thickness=2.0):
    return LinePrimitive(
        pose=_pose(0, 0, 0),
        thickness=thickness,
        scale_invariant=True,
        points=points,
        color=color,
    )


def _stamp(t: float) -> Timestamp:
    t = max(float(t), 0.0)
    sec = int(t)
    return Timestamp(sec, int(round((t - sec) * 1e9)) % 1_000_000_000)


def _yaw_q(psi: float) -> Quaternion:
    """A rotation by psi about map_ned's z (down): a heading."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(psi / 2.0), w=math.cos(psi / 2.0))


def _pose(n, e, d, psi=0.0) -> Pose:
    return Pose(position=Vector3(x=float(n), y=float(e), z=float(d)), orientation=_yaw_q(psi))


def _entity(eid: str, t: float, **prims) -> SceneEntity:
    return SceneEntity(timestamp=_stamp(t), frame_id=c.WORLD_FRAME, id=eid, **prims)


def _vehicle(eid, p, t, color, arrow=True) -> SceneEntity:
    psi = math.radians(p['yaw_deg'])
    pose = _pose(p['n'], p['e'], p['d'], psi)
    sx, sy, sz = VEHICLE_SIZE
    arrows = (
        [
            ArrowPrimitive(
                pose=pose,
                shaft_length=0.8,
                shaft_diameter=0.06,
                head_length=0.25,
                head_diameter=0.18,
                color=color,
            )
        ]
        if arrow
        else []
    )
    return _entity(
        eid,
        t,
        cubes=[CubePrimitive(pose=pose, size=Vector3(x=sx, y=sy, z=sz), color=color)],
        arrows=arrows,
    )


def scene_update(
    state: ConsoleState, track: Sequence[Tuple[float, float, float]], t: float, extra=()
):
    """The SceneUpdate of ``state`` at sim time ``t`` (s); ``track``: (N, E, D) points;
    ``extra``: more entities (the net's)."""
    return SceneUpdate(entities=scene_entities(state, track, t) + list(extra))


def scene_entities(state: ConsoleState, track, t: float) -> List[SceneEntity]:
    """The scene's entities (see scene_update)."""
    s = state.snapshot(t_wall=0.0)
    cage = state.cage
    ents: List[SceneEntity] = [
        _entity(
            'cage',
            t,
            cylinders=[
                CylinderPrimitive(
                    pose=_pose(cage.centre_n, cage.centre_e, cage.depth_m / 2.0),
                    size=Vector3(x=2 * cage.radius_m, y=2 * cage.radius_m, z=cage.depth_m),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=CAGE_COLOR,
                )
            ],
        ),
        _entity(
            'cage_margin',
            t,
            lines=[
                _line(_ring(cage.centre_n, cage.centre_e, d, cage.inner_radius_m), MARGIN_COLOR)
                for d in (0.0, cage.max_depth_m)
            ],
        ),
    ]
    plan = s.get('plan')
    if plan and plan['waypoints']:
        wp = plan['waypoints']
        ents.append(
            _entity(
                'plan',
                t,
                lines=[_line([Point3(x=n, y=e, z=d) for n, e, d in wp], PLAN_COLOR, 3.0)],
                spheres=[
                    SpherePrimitive(
                        pose=_pose(n, e, d), size=Vector3(x=0.15, y=0.15, z=0.15), color=PLAN_COLOR
                    )
                    for n, e, d in wp
                ],
            )
        )
    if s['setpoint'] and s['mode'] in ('dp', 'station'):
        sp = s['setpoint']
        ring = _ring(sp['n'], sp['e'], sp['d'], STOP_RING_M, 36)
        ents.append(_entity('stop_point', t, lines=[_line(ring, STOP_COLOR, 2.0)]))
    if s['est']:
        ents.append(_vehicle('vehicle', s['est'], t, EST_COLOR))
        el = s['est']['ellipse']
        if el['a'] is not None and math.isfinite(el['a']):
            ents.append(
                _entity(
                    'covariance',
                    t,
                    spheres=[
                        SpherePrimitive(
                            pose=_pose(
                                s['est']['n'],
                                s['est']['e'],
                                s['est']['d'],
                                math.radians(el['angle_deg']),
                            ),
                            size=Vector3(
                                x=max(2 * el['a'], 1e-3), y=max(2 * el['b'], 1e-3), z=0.02
                            ),
                            color=Color(r=1.0, g=0.82, b=0.29, a=0.35),
                        )
                    ],
                )
            )
    if s['truth']:
        ents.append(_vehicle('truth', s['truth'], t, TRUTH_COLOR, arrow=False))
    if s['setpoint']:
        sp = s['setpoint']
        pose = _pose(sp['n'], sp['e'], sp['d'], math.radians(sp['yaw_deg']))
        ents.append(
            _entity(
                'setpoint',
                t,
                spheres=[
                    SpherePrimitive(pose=pose, size=Vector3(x=0.2, y=0.2, z=0.2), color=SP_COLOR)
                ],
                arrows=[
                    ArrowPrimitive(
                        pose=pose,
                        shaft_length=0.6,
                        shaft_diameter=0.04,
                        head_length=0.2,
                        head_diameter=0.12,
                        color=SP_COLOR,
                    )
                ],
            )
        )
    if s['usbl']:
        ents.append(
            _entity(
                'usbl',
                t,
                spheres=[
                    SpherePrimitive(
                        pose=_pose(f['n'], f['e'], f['d']),
                        size=Vector3(x=0.15, y=0.15, z=0.15),
                        color=USBL_COLOR,
                    )
                    for f in s['usbl']
                ],
            )
        )
    if len(track) > 1:
        ents.append(
            _entity(
                'track',
                t,
                lines=[
                    LinePrimitive(
                        pose=_pose(0, 0, 0),
                        thickness=2.0,
                        scale_invariant=True,
                        points=[Point3(x=n, y=e, z=d) for n, e, d in track],
                        color=TRACK_COLOR,
                    )
                ],
            )
        )
    return ents


def net_entities(net, state: ConsoleState, t: float) -> List[SceneEntity]:
    """The net plane of ``net`` (console_net.NetView) seen from the estimate of ``state``, []
    before a net/relative or without an estimate."""
    if net is None or net.relative is None or not state.est:
        return []
    _tn, d, r = net.relative
    eta = state.est[1]
    est = {'n': float(eta[0]), 'e': float(eta[1]), 'd': float(eta[2])}
    psi = float(eta[3])
    chi = psi + r  # the normal's heading
    n = est['n'] + d * math.cos(chi)
    e = est['e'] + d * math.sin(chi)
    color = NET_LOCKED_COLOR if net.locked else NET_LOST_COLOR
    size = Vector3(x=0.02, y=NET_PLANE_SIZE, z=NET_PLANE_SIZE)
    foot = Point3(x=n, y=e, z=est['d'])
    return [
        _entity(
            'net_plane',
            t,
            cubes=[CubePrimitive(pose=_pose(n, e, est['d'], chi), size=size, color=color)],
            lines=[_line([Point3(x=est['n'], y=est['e'], z=est['d']), foot], color, 2.0)],
        )
    ]


def coverage_entity(net, cage, t: float) -> SceneEntity:
    """The seen cells of the newest net/coverage map of ``net`` (console_net.NetView) on the
    cage cylinder (radius - COVERAGE_INSET_M): per depth row, each run of seen cells as quads
    of at most COVERAGE_SEGMENT_CELLS cells (two triangles each)."""
    pts = []
    if net is not None and net.covered is not None:
        az_deg, dep = net.edges
        az = [math.radians(a) for a in az_deg]
        rho = cage.radius_m - COVERAGE_INSET_M
        cn, ce = cage.centre_n, cage.centre_e

        def p(i, z):
            return Point3(x=cn + rho * math.cos(az[i]), y=ce + rho * math.sin(az[i]), z=z)

        cov = net.covered
        for j in range(cov.shape[1]):
            col = cov[:, j]
            i = 0
            while i < len(col):
                if not col[i]:
                    i += 1
                    continue
                k = i
                while k < len(col) and col[k] and k - i < COVERAGE_SEGMENT_CELLS:
                    k += 1
                z0, z1 = float(dep[j]), float(dep[j + 1])
                a0, a1, b0, b1 = p(i, z0), p(k, z0), p(i, z1), p(k, z1)
                pts += [a0, a1, b1, a0, b1, b0]
                i = k
    return _entity(
        'net_coverage',
        t,
        triangles=[TriangleListPrimitive(pose=_pose(0, 0, 0), points=pts, color=COVERAGE_COLOR)]
        if pts
        else [],
    )


def frame_transforms(t: float) -> FrameTransforms:
    """world (x N, y W, z up) -> map_ned: 180 deg about x."""
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=_stamp(t),
                parent_frame_id=DISPLAY_FRAME,
                child_frame_id=c.WORLD_FRAME,
                translation=Vector3(x=0.0, y=0.0, z=0.0),
                rotation=Quaternion(x=1.0, y=0.0, z=0.0, w=0.0),
            )
        ]
    )
