"""`--foxglove`: the Foxglove WebSocket server of the suite, checked as a Foxglove client would
use it (subprotocol foxglove.sdk.v1): every topic of the graph is advertised with its ros2msg
schema (cdr), a subscription delivers binary message frames (opcode 1, subscription id u32,
log time u64, payload) whose CDR payload deserializes into the ROS message (odometry), and the 3D
scene (foxglove.SceneUpdate, protobuf) decodes with the schema the server advertises."""

import asyncio
import base64
import json
import math
import struct
import threading
import time

import pytest

from rov_bringup import live, mission, suite
from rov_msgs_py import contract as c

NS = c.DEFAULT_NAMESPACE
ODOM = f'{NS}/{c.TOPIC_ODOM_FILTERED}'
SCENE = f'{NS}/scene'
HIDDEN = {'/rosout', '/parameter_events'}


class FoxgloveClient(threading.Thread):
    """aiohttp WebSocket client on its own thread: collects the advertised channels, subscribes
    to ``topics`` once they are advertised and keeps the first ``want`` payloads of each."""

    def __init__(self, url, topics, want=5, timeout=60.0):
        super().__init__(daemon=True)
        self.url, self.topics, self.want, self.timeout = url, topics, want, timeout
        self.protocol = None
        self.server_info = None
        self.channels = {}  # id -> advertisement
        self.frames = {t: [] for t in topics}  # topic -> [(log_time, payload)]
        self.error = None
        self.collected = threading.Event()  # every topic has its frames (still connected)
        self.release = threading.Event()  # the test has looked: disconnect
        self.done = threading.Event()

    def run(self):
        try:
            asyncio.run(asyncio.wait_for(self._main(), self.timeout))
        except BaseException as err:  # noqa: BLE001 - reported by the test
            self.error = err
        finally:
            self.done.set()

    async def _main(self):
        import aiohttp

        subs = {}  # subscription id -> topic
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(self.url, protocols=('foxglove.sdk.v1',)) as ws:
                self.protocol = ws.protocol
                async for m in ws:
                    if m.type == aiohttp.WSMsgType.TEXT:
                        d = json.loads(m.data)
                        if d['op'] == 'serverInfo':
                            self.server_info = d
                        elif d['op'] == 'advertise':
                            new = []
                            for ch in d['channels']:
                                self.channels[ch['id']] = ch
                                if ch['topic'] in self.topics:
                                    sid = len(subs) + 1
                                    subs[sid] = ch['topic']
                                    new.append({'id': sid, 'channelId': ch['id']})
                            if new:
                                msg = {'op': 'subscribe', 'subscriptions': new}
                                await ws.send_str(json.dumps(msg))
                    elif m.type == aiohttp.WSMsgType.BINARY:
                        b = m.data
                        assert b[0] == 1, f'opcode {b[0]}'
                        sid, log_time = struct.unpack_from('<IQ', b, 1)
                        got = self.frames[subs[sid]]
                        if len(got) < self.want:
                            got.append((log_time, bytes(b[13:])))
                        if all(len(v) >= self.want for v in self.frames.values()):
                            # stay connected (subscribed) until the test has checked the
                            # server's lazy subscriptions: a disconnect unsubscribes at once
                            self.collected.set()
                            while not self.release.is_set():
                                await asyncio.sleep(0.02)
                            return
                    else:
                        return

    def advertised(self):
        return {ch['topic']: ch for ch in self.channels.values()}


@pytest.fixture
def fox_suite():
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(sc, suite.scenario_overrides(sc, noise='field', seed=3, speed=0.0))
    fox = live.make_foxglove(port=0, scene_rate_hz=20.0, discovery_period_s=0.5)
    s.nodes['foxglove'] = fox
    s.add_node(fox)
    yield s, fox
    s.close()


def test_foxglove_server_streams_every_topic_and_the_scene(fox_suite):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    s, fox = fox_suite
    assert s.spin_until_sim_time(8.0, 120.0), 'the suite did not reach t = 8 s'
    fox.discover()
    graph = {t for t, _types in fox.get_topic_names_and_types()} - HIDDEN
    assert {ODOM, f'{NS}/{c.TOPIC_DP_STATE}', '/clock', '/diagnostics'} <= graph

    cli = FoxgloveClient(f'ws://127.0.0.1:{fox.port}', [ODOM, SCENE], want=5)
    cli.start()
    t_end = time.monotonic() + 90.0
    while not (cli.collected.is_set() or cli.done.is_set()) and time.monotonic() < t_end:
        s.executor.spin_once(timeout_sec=0.02)
    subs_while_connected = set(fox.subs)
    cli.release.set()
    cli.join(10.0)
    assert cli.error is None, repr(cli.error)
    assert cli.collected.is_set(), 'the client did not get its frames'
    assert cli.protocol == 'foxglove.sdk.v1'
    assert cli.server_info['name'].startswith('rov-dp')

    # every topic of the graph, with its ros2msg schema; the scene and its frame
    adv = cli.advertised()
    missing = graph - set(adv)
    assert not missing, f'not advertised: {sorted(missing)}'
    for topic in graph:
        ch = adv[topic]
        assert ch['encoding'] == 'cdr' and ch['schemaEncoding'] == 'ros2msg', ch
        assert '/msg/' in ch['schemaName'] and ch['schema'], ch['topic']
    assert adv[ODOM]['schemaName'] == 'nav_msgs/msg/Odometry'
    assert 'MSG: geometry_msgs/PoseWithCovariance' in adv[ODOM]['schema']
    assert adv[SCENE]['schemaName'] == 'foxglove.SceneUpdate'
    assert adv[f'{NS}/scene_tf']['schemaName'] == 'foxglove.FrameTransforms'

    # odometry: the CDR bytes of the suite, stamped on sim time
    for log_time, payload in cli.frames[ODOM]:
        m = deserialize_message(payload, Odometry)
        assert m.header.frame_id == c.WORLD_FRAME and m.child_frame_id == c.BODY_FRAME
        assert abs(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - log_time * 1e-9) < 5.0
        assert 0.0 < m.pose.pose.position.z < 20.0

    # the scene: protobuf, decoded with the FileDescriptorSet the server advertised
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(adv[SCENE]['schema']))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    SceneUpdate = message_factory.GetMessageClass(
        pool.FindMessageTypeByName('foxglove.SceneUpdate')
    )
    upd = SceneUpdate.FromString(cli.frames[SCENE][-1][1])
    ents = {e.id: e for e in upd.entities}
    want = {'cage', 'cage_margin', 'vehicle', 'truth', 'setpoint', 'usbl', 'covariance', 'track'}
    assert want <= set(ents), set(ents)
    assert all(e.frame_id == c.WORLD_FRAME for e in ents.values())
    cage = ents['cage'].cylinders[0]
    assert cage.size.x == pytest.approx(2 * 25.0) and cage.size.z == pytest.approx(20.0)
    # the site file's margin (config/site.yaml: radius 25 - margin 2 at 0 and 20 - 2 m)
    rings = ents['cage_margin'].lines
    assert [round(ln.points[0].z, 6) for ln in rings] == [0.0, 18.0]
    assert all(math.hypot(p.x, p.y) == pytest.approx(23.0) for ln in rings for p in ln.points)
    if s.nodes['foxglove'].state.dp_state.get('mode') == 'dp':  # the stop point DP holds
        assert 'stop_point' in ents, set(ents)
    veh = ents['vehicle'].cubes[0].pose.position
    est = s.nodes['foxglove'].state.est[1]
    assert abs(veh.x - est[0]) < 1.0 and abs(veh.y - est[1]) < 1.0
    assert len(ents['usbl'].spheres) >= 3
    # a subscribed topic has its raw ROS subscription; the others have none (lazy)
    assert ODOM in subs_while_connected and f'{NS}/{c.TOPIC_DVL}' not in subs_while_connected
    assert fox.forwarded >= 5


def test_foxglove_scene_has_the_net_and_the_coverage():
    """With the forward DVL on (the vehicle 1.5 m from the net, facing it) and the coverage
    node: the scene's net plane about 1.5 m ahead and the coverage band on the cage cylinder."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    from rov_bringup.coverage_node import make_coverage

    sc = mission.get_scenario('station-keeping')
    extra = {'sim': dict(dvl_forward=True, initial_pose=[23.5, 0.0, 5.0, 0.0])}
    s = suite.InProcessSuite(
        sc, suite.scenario_overrides(sc, noise='field', seed=3, speed=0.0, extra=extra)
    )
    try:
        fox = live.make_foxglove(port=0, scene_rate_hz=20.0, discovery_period_s=0.5)
        s.nodes['foxglove'] = fox
        s.add_node(fox)
        s.nodes['coverage'] = make_coverage(s.param_files)
        s.add_node(s.nodes['coverage'])
        assert s.spin_until_sim_time(4.0, 120.0)
        cli = FoxgloveClient(f'ws://127.0.0.1:{fox.port}', [SCENE], want=400)
        cli.start()
        t_end = time.monotonic() + 90.0
        seen = set()
        while not cli.done.is_set() and time.monotonic() < t_end:
            s.executor.spin_once(timeout_sec=0.02)
            if cli.collected.is_set():
                break
        cli.release.set()
        cli.join(10.0)
        assert cli.error is None, repr(cli.error)
        adv = cli.advertised()
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(adv[SCENE]['schema']))
        pool = descriptor_pool.DescriptorPool()
        for f in fds.file:
            pool.Add(f)
        SceneUpdate = message_factory.GetMessageClass(
            pool.FindMessageTypeByName('foxglove.SceneUpdate')
        )
        band = plane = None
        for _lt, payload in cli.frames[SCENE]:
            for e in SceneUpdate.FromString(payload).entities:
                seen.add(e.id)
                if e.id == 'net_coverage' and e.triangles:
                    band = e
                elif e.id == 'net_plane':
                    plane = e
        assert band is not None and plane is not None, seen
        pts = band.triangles[0].points
        assert len(pts) >= 6 and len(pts) % 6 == 0
        assert all(math.hypot(p.x, p.y) == pytest.approx(24.95, abs=1e-6) for p in pts)
        assert all(abs(math.degrees(math.atan2(p.y, p.x))) < 10.0 for p in pts)
        foot = plane.cubes[0].pose.position  # the net about 1.5 m ahead of the vehicle (north)
        assert abs(math.hypot(foot.x, foot.y) - 25.0) < 0.5  # (the deformed net: +-0.5 m)
        assert abs(foot.z - fox.state.est[1][2]) < 0.5  # at the vehicle's depth (it drifts)
        assert s.nodes['coverage'].cov.fraction > 0.0
    finally:
        s.close()
