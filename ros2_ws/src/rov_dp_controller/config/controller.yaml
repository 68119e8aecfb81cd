# DP controller (rov_dp_controller/controller_node.py). Default gains: the paper's field trial
# (Ohrem et al. 2022, Appendix B); reference model of Sec. 4.1 (zeta 1, omega 0.2 N/E/D, 0.5 psi).
/**/dp_controller:
  ros__parameters:
    odometry_topic: odometry/filtered      # ground_truth/odometry for full state feedback
    controller: adaptive-backstepping      # adaptive-backstepping | disturbance-adaptive | integral-backstepping
    K1: [0.5, 0.5, 0.5, 10.0]
    K2: [30.0, 30.0, 30.0, 0.5]
    gamma: [50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0]
    psi_hat_initial: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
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
