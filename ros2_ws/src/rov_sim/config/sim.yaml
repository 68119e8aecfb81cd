# Simulator node parameters (rov_sim/sim_node.py). Ranges and descriptions: `ros2 param describe`.
/**/sim:
  ros__parameters:
    dt: 0.01                  # RK4 step (s, sim time); read-only
    frame_period_s: 0.02      # lockstep frame = /clock step (50 Hz); a multiple of dt; read-only
    lockstep: true            # advance only after thrusters/command stamped >= t_k (or timeout)
    lockstep_timeout_s: 0.25  # wall seconds to wait for that ack
    speed: 1.0                # sim s per wall s; 0 = as fast as the graph allows
    plant: paper4dof          # paper4dof (paper eqs. 1-2) | 6dof (Fossen, thruster dynamics)
    noise: field              # none | field | harsh
    seed: 1                   # sensor noise seed
    initial_pose: [0.0, 0.0, 5.0, 0.0]          # [N, E, D (m), yaw_deg]
    current_force_ned: [50.0, 50.0, 0.0, 0.0]   # [X_N, X_E, Z, N] (N); settable at run time
    current_from_force: true  # 6dof: current velocity equivalent to current_force_ned
    current_velocity_ned: [0.15, 0.15, 0.0]     # 6dof, when current_from_force is false (m/s)
    current_turn_rate_deg_s: 0.0  # slowly turning current: mean current turns at this rate (deg/s)
    current_gm_sigma: 0.02    # 6dof: Gauss-Markov current variation std (m/s, horizontal)
    current_gm_tau_s: 300.0   # 6dof: its correlation time (s)
    tether_force_ned: [0.0, 0.0, 0.0]           # 6dof: mean tether force (N, NED)
    tether_gm_sigma_n: 0.0    # 6dof: tether force variation std (N)
    tether_gm_tau_s: 120.0    # 6dof: its correlation time (s)
    thruster_dynamics: true   # 6dof: lag, deadband, thrust curve of the vehicle file
    usbl_transceiver_ned: [0.0, 0.0, 0.0]       # topside USBL transceiver (m, NED)
    vehicle_file: ''          # '' = rov_msgs_py/config/argus_mini.yaml
    command_timeout_s: 0.4    # sim s: older thruster commands -> zero thrust (a dead allocator: zero within 0.42 s)
    faults: ['']              # fault specs KIND[:TARGET][=VALUE]@START[+DURATION] (rov_sim/faults.py)
    publish_thruster_health: false  # flag thruster faults on thrusters/health (the allocator re-allocates)
    wait_for_graph_s: 10.0    # wall s to wait for a thrusters/command publisher before frame 0
    wait_for_nodes: [ekf, dp_controller, thrust_allocator]   # up before frame 0; [''] = none
    publish_clock: true
