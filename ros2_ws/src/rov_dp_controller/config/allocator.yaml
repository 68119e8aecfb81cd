# Thrust allocator (rov_dp_controller/allocator_node.py), Appendix A of Ohrem et al. (2022).
/**/thrust_allocator:
  ros__parameters:
    vehicle_file: ''                 # '' = rov_msgs_py/config/argus_mini.yaml
    allocator: pseudo-inverse
    slew_rate: 1.5                   # 1/s on the normalized command
    watchdog_timeout_s: 0.5
    max_wrench: [2000.0, 2000.0, 2000.0, 1000.0]
    output_rate: 50.0                # idle/watchdog timer (Hz); period = the sim frame_period_s
