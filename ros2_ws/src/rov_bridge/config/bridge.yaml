# Bridge to a physical Argus-style ROV (rov_bridge/bridge_node.py; docs/bridge.md explains every
# setting, the frames and the bench checklist). Used with
#     ./scripts/run --vehicle bridge --bridge-config ros2_ws/src/rov_bridge/config/bridge.yaml
# Every parameter is declared with a range/choices in bridge_node.py; a bad value is rejected
# with a reason: at start-up the launch stops (exit 2), at run time the old value stays.
# Transports: tcp://HOST:PORT (client), udp://HOST:PORT (listener), a serial device path (8N1 at <input>.baud) or a pyserial URL; '' = not connected.
/**/bridge:
  ros__parameters:
    # ---- thrusters: IMC SetThrusterActuation (id 301) frames, or PWM microseconds ----------
    thrusters:
      transport: /dev/serial/by-id/usb-FTDI_FT232R_USB_UART_THRUSTERS-if00-port0
      baud: 115200
      protocol: imc                 # imc | pwm ($PROVPWM,us1..us6*hh lines, 1500 + 400 u)
      ids: [0, 1, 2, 3, 4, 5]       # IMC thruster id of thruster_1..thruster_6 (vehicle file order)
      direction: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]   # -1: propeller mounted reversed
      imc_src: 16385                # 0x4001 topside system id
      imc_src_ent: 255
      imc_dst: 65535                # 0xFFFF broadcast (or the vehicle's IMC system id)
      imc_dst_ent: 255
    watchdog_timeout_s: 0.4         # no command for 0.4 s -> zero; with the 100 Hz poll zero is
                                    # on the wire within 0.41 s (< 0.5 s, tests/graph/test_bridge_watchdog.py)
    poll_rate_hz: 100.0
    keepalive_rate_hz: 10.0         # output re-sent at least this often (zeros while disarmed)
    max_output_rate_hz: 50.0        # 6 IMC frames = 162 bytes: 50 Hz is 70 % of 115200 baud
    arm_requires_edge: true         # arm only on thrusters/enabled false -> true (bridgectl arm)
    disarm_on_link_loss: false      # true: a thruster link loss also needs a re-arm
    # ---- DVL: Water Linked A50, JSON reports on TCP 16171 (or serial wrz/wrp) --------------
    dvl:
      transport: tcp://192.168.194.95:16171
      format: json                  # json | serial
      stamp_source: arrival         # arrival | device (time_of_validity; needs NTP on the DVL)
      latency_s: 0.0
      mount_rpy_deg: [0.0, 0.0, 0.0]   # DVL -> body (ZYX); Water Linked: arrow forward, facing down
      mount_xyz_m: [-0.10, 0.0, 0.15]  # DVL position from the CO (m, FRD): lever arm
      lever_arm_correction: true
      min_sigma: 0.005              # m/s floor of the reported covariance
      max_sigma: 0.5                # reports with a larger sigma are rejected
      stale_s: 1.0
    # ---- USBL: Kongsberg HiPAP/HPR $PSIMSSB over UDP (or serial) ---------------------------
    usbl:
      transport: udp://0.0.0.0:10110
      transponder: B01              # '' = any code
      accept_filters: MF            # M measured, F filtered (P predicted rejected)
      stamp_source: arrival         # device: the sentence's hhmmss.ss (UTC; topside NTP)
      latency_s: 0.5                # measured fix latency of the HiPAP, subtracted
      transceiver_ned: [0.0, 0.0, 1.5]   # transceiver in map_ned (m): cage reference frame
      transceiver_yaw_deg: 0.0      # 0 for north-up (orientation N) fixes
      xy_axes: north_east           # X = north, Y = east (check on the bench!)
      depth_relative: false         # the depth field is below the surface
      transponder_xyz_m: [0.0, 0.0, -0.20]  # transponder on the ROV (m, FRD from the CO)
      sigma_h: 0.15                 # when the fix carries no expected accuracy
      min_sigma_h: 0.05
      sigma_v: 0.3
      require_checksum: true
      stale_s: 3.0
    # ---- compass: NMEA HDT (true) or HDG (magnetic) heading ---------------------------------
    compass:
      transport: /dev/serial/by-id/usb-Prolific_PL2303_COMPASS-if00-port0
      baud: 4800
      declination_deg: 2.5          # east positive; used for HDG without a variation field
      use_sentence_variation: true
      mount_yaw_deg: 0.0            # compass forward axis from the body x axis
      sigma_deg: 0.5
      stale_s: 1.0
    # ---- depth: NMEA DPT, XDR pressure, or Bar30 raw conversions ($PBAR30,D1,D2*hh) --------
    depth:
      transport: /dev/serial/by-id/usb-Prolific_PL2303_COMPASS-if00-port0   # same line as the compass
      baud: 4800
      format: dpt                   # dpt | xdr | bar30
      xdr_name: ''                  # XDR transducer name ('' = first pressure)
      sensor_z_m: 0.10              # sensor 10 cm below the CO
      sigma_m: 0.02
      bar30_prom: [34982, 36352, 20328, 22354, 26646, 26146]   # C1..C6 (or C0..C6): YOUR sensor's
      stale_s: 1.0
    water_density: 1025.0           # kg/m^3: must equal the EKF's water_density (997 fresh)
    surface_pressure_pa: 101300.0   # what the depth sensor reads at the surface (bench)
    # ---- robustness -------------------------------------------------------------------------
    reconnect_min_s: 0.1            # reconnect backoff 0.1, 0.2, 0.4 ... 2 s
    reconnect_max_s: 2.0
    tcp_idle_timeout_s: 3.0         # a silent TCP link is reconnected
    max_clock_skew_s: 2.0
    record_file: ''                 # e.g. /var/log/rov/bridge.log -> rov_bridge.replay
    diagnostics_rate_hz: 1.0
