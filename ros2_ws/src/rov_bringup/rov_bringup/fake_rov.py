"""A fake Argus-style ROV for bench rehearsals of the bridge and for tests, without hardware
(no ROS): ``ros2 run rov_bringup fake_rov`` / ``python -m rov_bringup.fake_rov --help``.

:class:`FakeRov` is "the world": the simulator's plant and sensor models (rov_sim) advanced in
real time on a thread; the sensors are encoded in the device protocols (inverse mountings of
rov_bridge.frames), served on the device ends of rov_bridge.endpoints, and the thruster frames
the bridge writes are decoded and applied to the plant through the vehicle's thrust mapping (the
one the allocator normalizes with). It lives here, not in rov_bridge, so that the bridge that
runs on a vehicle does not depend on the simulator.

A first dive, as the bench command (``main``) plays it: the vehicle is launched at the surface
(D = 0; it is positively buoyant, the plant stops it at the free surface) and the launch crew
holds it there by its tether until it is driven: the plant stands still (sensors still report,
with their noise) until the first non-zero thruster value arrives, i.e. until the operator has
armed (``scripts/bridgectl arm``) and engaged DP (``scripts/rovctl dp on``); from then on it
is free, in the current. ``depth_offset_m`` is the depth sensor's zero offset: at the surface
a real sensor reads a few cm either side of 0 (``--depth-offset -0.05`` reads -0.05 m there),
which the bridge publishes as it is (``depth.surface_band_m``, docs/bridge.md). The class
defaults (5 m deep, no hold) are the graph tests' bench.
"""

import argparse
import json
import math
import threading
import time
from typing import Dict, Optional

import numpy as np

from rov_bridge import bar30, nmea, waterlinked
from rov_bridge.endpoints import PtyPort, TcpLineServer, UdpLineSender
from rov_bridge.frames import DepthCorrection, DvlMounting, HeadingCorrection, UsblFrame
from rov_bridge.output import make_decoder
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.sensors import SensorSuite

__all__ = ['FakeRov', 'dvl_json_report', 'psimssb', 'hhmmss']


def hhmmss(unix_t: float) -> str:
    tod = unix_t % 86400.0
    h, rem = divmod(tod, 3600.0)
    m, s = divmod(rem, 60.0)
    return '%02d%02d%06.3f' % (h, m, s)


def dvl_json_report(
    v_dvl, sigma: float, unix_t: float, dt_ms: float, valid: bool = True, altitude: float = 10.0
) -> str:
    var = float(sigma) ** 2
    us = int(unix_t * 1e6)
    return json.dumps(
        {
            'type': 'velocity',
            'time': round(float(dt_ms), 3),
            'vx': round(float(v_dvl[0]), 6),
            'vy': round(float(v_dvl[1]), 6),
            'vz': round(float(v_dvl[2]), 6),
            'fom': round(float(sigma), 6),
            'covariance': [[var, 0.0, 0.0], [0.0, var, 0.0], [0.0, 0.0, var]],
            'altitude': altitude,
            'transducers': [],
            'velocity_valid': bool(valid),
            'status': 0,
            'time_of_validity': us,
            'time_of_transmission': us + 2000,
            'format': 'json_v3.1',
        }
    )


def dvl_wrz(v_dvl, sigma: float, unix_t: float, dt_ms: float, valid: bool = True) -> str:
    var = float(sigma) ** 2
    cov = ';'.join('%.6g' % x for x in (var, 0, 0, 0, var, 0, 0, 0, var))
    us = int(unix_t * 1e6)
    return waterlinked.with_crc(
        'wrz,%.5f,%.5f,%.5f,%s,10.00,%.5f,%s,%d,%d,%.2f,0'
        % (v_dvl[0], v_dvl[1], v_dvl[2], 'y' if valid else 'n', sigma, cov, us, us + 2000, dt_ms)
    )


def psimssb(
    unix_t: float, x: float, y: float, depth: float, accuracy: float, transponder: str = 'B01'
) -> str:
    return nmea.with_checksum(
        'PSIMSSB,%s,%s,A,,C,N,M,%.3f,%.3f,%.3f,%.3f,N,,'
        % (hhmmss(unix_t), transponder, x, y, depth, accuracy)
    )


class FakeRov:
    """The simulated vehicle behind fake devices (see the module docstring).

    ``outputs`` maps each input name ('dvl', 'usbl', 'compass', 'depth') to a line sink
    (TcpLineServer / UdpLineSender / PtyPort); ``thruster_port`` is the PtyPort the bridge
    writes to. The mounting / frame objects must be the ones the bridge is configured with.
    """

    def __init__(
        self,
        outputs: Dict[str, object],
        thruster_port: PtyPort,
        protocol: str = 'imc',
        ids=(0, 1, 2, 3, 4, 5),
        noise: str = 'field',
        seed: int = 1,
        eta0=(0.0, 0.0, 5.0, 0.0),
        current_force_ned=(50.0, 50.0, 0.0, 0.0),
        dvl_format: str = 'json',
        dvl_mounting: Optional[DvlMounting] = None,
        usbl_frame: Optional[UsblFrame] = None,
        compass_format: str = 'hdt',
        compass: Optional[HeadingCorrection] = None,
        depth_format: str = 'dpt',
        depth: Optional[DepthCorrection] = None,
        bar30_prom=None,
        dt: float = 0.01,
        vehicle_file: Optional[str] = None,
        depth_offset_m: float = 0.0,
        hold_until_thrust: bool = False,
    ):
        self.vehicle = load_vehicle(vehicle_file or DEFAULT_VEHICLE_FILE)
        self.plant = Paper4DofPlant(
            self.vehicle, current_force_ned, [eta0[0], eta0[1], eta0[2], math.radians(eta0[3])]
        )
        self.sensors = SensorSuite(noise, seed)
        self.outputs = outputs
        self.port = thruster_port
        self.protocol = protocol
        self.decoder = make_decoder(protocol)
        self.index_of = (
            {int(i): k for k, i in enumerate(ids)}
            if protocol == 'imc'
            else {k: k for k in range(6)}
        )
        self.dvl_format = dvl_format
        self.dvl_mounting = dvl_mounting or DvlMounting()
        self.usbl_frame = usbl_frame or UsblFrame()
        self.compass_format = compass_format
        self.compass = compass or HeadingCorrection()
        self.depth_format = depth_format
        self.depth = depth or DepthCorrection()
        self.prom = list(bar30_prom or [34982, 36352, 20328, 22354, 26646, 26146])
        self.dt_ns = int(round(dt * 1e9))
        self.u = np.zeros(6)
        self.received = []  # (monotonic, thruster index, value, header timestamp)
        self.truth = []  # (unix time, eta[4], u[6]) at 10 Hz
        self.sent = {k: 0 for k in ('dvl', 'usbl', 'compass', 'depth')}
        self.lag_resets = 0
        self.steps = 0
        self._last_dvl_t = None
        self._stop = threading.Event()
        self._thread = None
        self.unix0 = None
        self.mono0 = None
        self.hold = False  # True: do not read the thruster port (tests)
        self.depth_offset_m = float(depth_offset_m)  # the depth sensor's zero offset (m)
        #: the launch crew holds the vehicle (the plant stands still) until a non-zero thrust
        self.held = bool(hold_until_thrust)
        self.released_at = None  # unix time of the first non-zero thrust while held

    # ------------------------------------------------------------------ run
    def start(self) -> 'FakeRov':
        self.mono0 = time.monotonic()
        self.unix0 = time.time()
        self._thread = threading.Thread(target=self._run, daemon=True, name='fake-rov')
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)

    def _read_thrusters(self, timeout):
        data = self.port.read(timeout)
        if not data:
            return
        now = time.monotonic()
        for tid, v, ts in self.decoder.feed(data):
            k = self.index_of.get(int(tid))
            if k is None:
                continue
            self.u[k] = v
            self.received.append((now, k, v, ts))

    def _run(self):
        k = 0
        anchor_m, anchor_k = self.mono0, 0
        while not self._stop.is_set():
            t_next = anchor_m + (k + 1 - anchor_k) * self.dt_ns * 1e-9
            now = time.monotonic()
            if now - t_next > 0.25:  # starved (loaded machine): no burst
                anchor_m, anchor_k = now, k + 1
                self.lag_resets += 1
                t_next = now
            self._read_thrusters(max(0.0, t_next - now))
            if time.monotonic() < t_next:
                continue
            unix_now = self.unix0 + (time.monotonic() - self.mono0)
            if self.held and np.any(self.u):
                self.held = False
                self.released_at = unix_now
            if not self.held:
                self.plant.step(self.dt_ns * 1e-9, self.u.copy())
            k += 1
            self.steps += 1
            t_ns = k * self.dt_ns
            if k % 10 == 0:
                self.truth.append((unix_now, self.plant.eta, self.u.copy()))
            if t_ns >= self.sensors.next_event_ns:
                for m in self.sensors.sample(t_ns, self.plant.eta, self.plant.nu):
                    # the measurement time on the wall clock: now minus its age in sim time
                    self._emit(m, unix_now - (t_ns - m.t_ns) * 1e-9)

    # ------------------------------------------------------------------ encodings
    def _emit(self, m, unix_t):
        eta, nu = self.plant.eta, self.plant.nu
        sink = self.outputs.get(m.name)
        if sink is None:
            return
        if m.name == 'dvl':
            v = self.dvl_mounting.from_body(m.value, nu[3])
            sigma = float(np.max(m.sigma))
            dt_ms = 200.0 if self._last_dvl_t is None else (unix_t - self._last_dvl_t) * 1e3
            self._last_dvl_t = unix_t
            line = (
                dvl_json_report(v, sigma, unix_t, dt_ms)
                if self.dvl_format == 'json'
                else dvl_wrz(v, sigma, unix_t, dt_ms)
            )
        elif m.name == 'usbl':
            x, y, d = self.usbl_frame.from_ned(m.value, eta[3])
            line = psimssb(unix_t, x, y, d, float(m.sigma[0]))
        elif m.name == 'compass':
            if self.compass_format == 'hdt':
                h = (math.degrees(float(m.value[0])) + self.compass.mount_yaw_deg) % 360.0
                line = nmea.with_checksum('HEHDT,%.2f,T' % h)
            else:
                h = self.compass.to_magnetic_deg(float(m.value[0]))
                line = nmea.with_checksum('HCHDG,%.2f,,,,' % h)
        else:
            d_co = float(m.value[0]) + self.depth_offset_m
            if self.depth_format == 'dpt':
                line = nmea.with_checksum('SDDPT,%.3f,' % (d_co + self.depth.z_s))
            else:
                p = self.depth.sensor_pressure_for_co_depth(d_co)
                if self.depth_format == 'xdr':
                    line = nmea.with_checksum('YXXDR,P,%.6f,B,PRESS' % (p / 1e5))
                else:
                    line = bar30.sentence(bar30.raw_for_pressure(p / 100.0, self.prom), 6815414)
        if sink.send_line(line):
            self.sent[m.name] += 1

    # ------------------------------------------------------------------ results
    def commands_since(self, t_mono: float):
        return [r for r in list(self.received) if r[0] >= t_mono]


def main(argv=None):  # pragma: no cover - bench tool
    ap = argparse.ArgumentParser(
        prog='fake_rov',
        description='A simulated ROV behind fake '
        'devices: DVL JSON on TCP, NMEA (USBL, compass, depth) on UDP, '
        'thrusters on a pty. Point a bridge config at it '
        '(ros2_ws/src/rov_bridge/config/bridge_fake.yaml).',
    )
    ap.add_argument('--dvl-port', type=int, default=16171)
    ap.add_argument('--nmea-udp', default='127.0.0.1:10110', help='HOST:PORT the bridge listens on')
    ap.add_argument(
        '--thruster-link',
        default='/tmp/rov_bridge_thrusters',
        help='symlink to the pty slave the bridge opens',
    )
    ap.add_argument('--protocol', choices=['imc', 'pwm'], default='imc')
    ap.add_argument('--noise', choices=['none', 'field', 'harsh'], default='field')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument(
        '--depth',
        type=float,
        default=0.0,
        help='start depth of the CO (m; default 0: launched at the surface)',
    )
    ap.add_argument(
        '--depth-offset',
        type=float,
        default=0.0,
        help='zero offset of the depth sensor (m), e.g. -0.05: it reads -0.05 m at the surface',
    )
    ap.add_argument(
        '--no-hold',
        dest='hold',
        action='store_false',
        help='free in the current from the start (default: held at the start pose, as by the '
        'launch crew, until the first non-zero thrust)',
    )
    a = ap.parse_args(argv)
    import signal

    def _term(_signum, _frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _term)
    host, port = a.nmea_udp.rsplit(':', 1)
    dvl = TcpLineServer('127.0.0.1', a.dvl_port)
    udp = UdpLineSender(host, int(port))
    pty_port = PtyPort(a.thruster_link)
    rov = FakeRov(
        {'dvl': dvl, 'usbl': udp, 'compass': udp, 'depth': udp},
        pty_port,
        protocol=a.protocol,
        noise=a.noise,
        seed=a.seed,
        eta0=(0.0, 0.0, a.depth, 0.0),
        depth_offset_m=a.depth_offset,
        hold_until_thrust=a.hold,
    ).start()
    print(
        f'fake ROV: DVL {dvl.url}, NMEA -> udp://{a.nmea_udp}, thrusters on {pty_port.path} '
        f'({a.protocol}); start depth {a.depth:g} m'
        + (', held there until the first thrust (arm, then dp on)' if a.hold else '')
        + '; Ctrl-C to stop',
        flush=True,
    )
    try:
        while True:
            time.sleep(1.0)
            eta = rov.plant.eta
            print(
                f'truth N {eta[0]:7.2f} E {eta[1]:7.2f} D {eta[2]:6.2f} '
                f'yaw {math.degrees(eta[3]):6.1f} u {np.round(rov.u, 2)}'
                + (' (held)' if rov.held else ''),
                flush=True,
            )
    except KeyboardInterrupt:
        pass
    finally:
        rov.stop()
        dvl.close()
        udp.close()
        pty_port.close()


if __name__ == '__main__':  # pragma: no cover
    main()
