# rov_ekf: EKF fusing DVL, USBL, pressure and compass into odometry/filtered.
# Every parameter is declared with a range in rov_ekf/ekf_node.py (SPECS); bad values are rejected.
/**/ekf:
  ros__parameters:
    publish_rate_hz: 50.0             # output timer; period exactly 1/rate = the sim frame_period_s
    accel_noise_sigma: [0.04, 0.04, 0.05]  # white body acceleration density x y z (m/s^2/sqrt(Hz)); docs/results/ekf.md
    accel_noise_sigma_aided: [0.015, 0.015, 0.05]  # right after a fused DVL sample; ramps to accel_noise_sigma
    aided_ramp_s: 2.0                 # ... over this time after the last DVL sample (s)
    yaw_accel_noise_sigma: 0.016      # white yaw acceleration density (rad/s^2/sqrt(Hz)); = rov_ekf.ekf.DEFAULT_*
    process_model: kinematic         # kinematic | model-aided (needs thrusters/achieved_wrench)
    extra_states: dvl_bias            # dvl_bias (the DVL's body-frame bias b_u b_v) | none | ned_velocity_bias (kinematic) | current_force (model-aided)
    extra_states_sigma: 0.0           # random walk of the extra states; 0 = filter default (dvl_bias: 2e-4 m/s/sqrt(s), the DVL's bias stability)
    extra_states_init_sigma: 0.0      # their initial sigma; 0 = filter default (dvl_bias: 0.003 m/s); docs/results/ekf.md
    # per sensor (robot_localization style): enabled, fuse mask, sigma override (all 0 = message covariance), NIS gate
    usbl.enabled: true
    usbl.fuse: [true, true, true]     # N E D
    usbl.sigma: [0.0, 0.0, 0.0]
    usbl.gate: 16.266                 # chi-square NIS gate, chi2.ppf(0.999, 3); 0 disables it
    usbl.delay_compensation: true     # false: late fixes applied at their arrival time
    # USBL lock-out (docs/architecture.md, "USBL lock-out"): gated fixes are fused only after the
    # lock-out lasted recovery_window_s with >= recovery_min_fixes fixes, all consistent with the
    # newest and with the dead-reckoned motion (pairwise d2 <= recovery_gate); a fused fix ends it
    usbl.recovery_window_s: 20.0      # [0, 3600] s; longer than a multipath burst (10 s)
    usbl.recovery_min_fixes: 5        # [2, 100000]
    usbl.recovery_gate: 16.266        # [0.1, 1e6]; chi2.ppf(0.999, 3)
    usbl.alarm_count: 3               # [1, 100000] consecutive gated fixes -> position alarm (diagnostics WARN, dp/state)
    usbl.alarm_hold_s: 10.0           # [0, 3600] s the alarm is held after the last of them
    dvl.enabled: true
    dvl.fuse: [true, true, true]      # u v w
    dvl.sigma: [0.0, 0.0, 0.0]
    dvl.gate: 16.266                  # chi2.ppf(0.999, 3)
    depth.enabled: true
    depth.fuse: [true]
    depth.sigma: [0.0]
    depth.gate: 10.828                # chi2.ppf(0.999, 1)
    compass.enabled: true
    compass.fuse: [true]
    compass.sigma: [0.0]
    compass.gate: 10.828              # chi2.ppf(0.999, 1)
    buffer_s: 3.0                     # replay buffer for late / out-of-order measurements (s)
    init_velocity_sigma: 0.5          # initial velocity sigma (m/s)
    water_density: 1025.0             # kg/m^3 (contract.SEAWATER_DENSITY); fresh water 997
    atmospheric_pressure_pa: 101325.0 # contract.ATMOSPHERIC_PRESSURE_PA
    stale_timeout_s: 5.0              # no USBL for this long -> diagnostics WARN (still publishes)
    max_future_s: 0.5                 # drop sensor stamps this far ahead of the node clock
