# Thrust allocator (rov_dp_controller/allocator_node.py), Appendix A of Ohrem et al. (2022).
/**/thrust_allocator:
  ros__parameters:
    vehicle_file: ''                 # '' = rov_msgs_py/config/argus_mini.yaml
    allocator: bounded-lsq           # bounded-lsq | pseudo-inverse
    dof_priority: [2, 2, 1, 1]       # [X, Y, Z, N]: depth and heading first, then surge/sway
    degraded_dof_priority: [1, 1, 1, 1]  # while thrusters/health reports a fault: one level (the controller's fault heading steers the turn)
    dof_weights: [1.0, 1.0, 1.0, 1.0]
    thrust_curve: linear             # linear (the 4-DOF plant) | vehicle (file curve / 6-DOF model)
    thrusters_enabled_at_start: true # sim suite: gate open; a bridge must honour thrusters/enabled
    slew_rate: 1.5                   # 1/s on the normalized command
    watchdog_timeout_s: 0.4         # no wrench for 0.4 s -> zero (within 0.42 s at the 50 Hz tick)
    max_wrench: [2000.0, 2000.0, 2000.0, 1000.0]
    output_rate: 50.0                # idle/watchdog timer (Hz); period = the sim frame_period_s
