# Simulator node parameters (rov_sim/sim_node.py). Ranges and descriptions: `ros2 param describe`.
/**/sim:
  ros__parameters:
    dt: 0.01                  # RK4 step (s, sim time); read-only
    frame_period_s: 0.02      # lockstep frame = /clock step (50 Hz); a multiple of dt; read-only
    lockstep: true            # advance only after thrusters/command stamped >= t_k (or timeout)
    lockstep_timeout_s: 0.25  # wall seconds to wait for that ack
    speed: 1.0                # sim s per wall s; 0 = as fast as the graph allows
    noise: field              # none | field
    seed: 1                   # sensor noise seed
    initial_pose: [0.0, 0.0, 5.0, 0.0]          # [N, E, D (m), yaw_deg]
    current_force_ned: [50.0, 50.0, 0.0, 0.0]   # [X_N, X_E, Z, N] (N); settable at run time
    vehicle_file: ''          # '' = rov_msgs_py/config/argus_mini.yaml
    command_timeout_s: 0.5    # sim s: older thruster commands -> zero thrust
    wait_for_graph_s: 10.0    # wall s to wait for a thrusters/command publisher before frame 0
    wait_for_nodes: [ekf, dp_controller, thrust_allocator]   # up before frame 0; [''] = none
    publish_clock: true
