# DP controller (rov_dp_controller/controller_node.py). Default gains: the paper's field trial
# (Ohrem et al. 2022, Appendix B) except heave (issue 13); reference model of Sec. 4.1 (zeta 1, omega 0.2 N/E/D, 0.5 psi).
/**/dp_controller:
  ros__parameters:
    odometry_topic: odometry/filtered      # ground_truth/odometry for full state feedback
    controller: adaptive-backstepping      # adaptive-backstepping | disturbance-adaptive | integral-backstepping
    # K1, K2, Gamma: the field trial's except heave (K1 1, K2 90, g_z gain 10; its prior is the
    # vehicle file's): Routh-Hurwitz margin with +-40 % mass / damping (controller_params.K1_DEFAULT)
    K1: [0.5, 0.5, 1.0, 10.0]
    K2: [30.0, 30.0, 90.0, 0.5]
    gamma: [50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 10.0, 50.0, 50.0]
    psi_hat_initial: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance_model: extended            # paper (the 15 parameters of eq. 28) | extended (+ yaw moment, body-fixed force)
    gamma_ext: [0.1, 10.0, 10.0]           # extended: adaptation gains of [tau_dN, b_X, b_Y]
    ext_bound: [30.0, 200.0, 200.0]        # extended: projection bounds |Theta_i| (N m, N, N)
    ext_eps: [0.5, 5.0, 5.0]               # extended: projection boundary layers
    gz_prior_from_vehicle: true            # initial g_z := the nominal vehicle file's net buoyancy
    vehicle_file: ''                       # '' = rov_msgs_py argus_mini.yaml (the nominal vehicle)
    engage_brake_s: 2.0                    # engage on a moving vehicle: reference brakes (s); 0 = paper
    K_I: [50.0, 50.0, 20.0, 50.0]
    ref_omega: [0.2, 0.2, 0.2, 0.5]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
    workspace_min: [-50.0, -50.0, 0.0]
    workspace_max: [50.0, 50.0, 100.0]
    odom_timeout_s: 0.5
    max_wrench: [800.0, 800.0, 400.0, 200.0]
    setpoint: [0.0, 0.0, 5.0, 0.0]
    auto_enable: false
    reset_estimates_on_enable: true
    state_rate_hz: 10.0
