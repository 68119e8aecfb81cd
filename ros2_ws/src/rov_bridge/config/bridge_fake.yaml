# The bridge against the fake ROV on this machine (bench rehearsal without hardware):
#     .venv/lib/rov_bringup/fake_rov          # terminal 1 (after any scripts/ command made .venv)
#     ./scripts/run --vehicle bridge --bridge-config ros2_ws/src/rov_bridge/config/bridge_fake.yaml
#     ./scripts/bridgectl arm; ./scripts/rovctl dp on      (docs/bridge.md, docs/first-dive.md)
/**/bridge:
  ros__parameters:
    thrusters:
      transport: /tmp/rov_bridge_thrusters     # the fake ROV's pty (symlink)
      protocol: imc
    dvl:
      transport: tcp://127.0.0.1:16171
      format: json
    usbl:
      transport: udp://127.0.0.1:10110
      latency_s: 0.5                # the simulated HiPAP's latency (field profile)
    compass:
      transport: udp://127.0.0.1:10110
    depth:
      transport: udp://127.0.0.1:10110
      format: dpt
