# EKF preset for a DVL whose velocity bias wanders (the sim's `harsh` profile: bias random walk
# 1e-3 m/s/sqrt(s); a poorly calibrated or aged DVL): two more states, a NED velocity bias
# [b_N, b_E] as a random walk. Load it on top of ekf.yaml:
#   ./scripts/run --noise harsh --params ros2_ws/src/rov_ekf/config/ekf_dvl_bias.yaml
# Measured (scripts/plant_acceptance.py, 300 s station keeping, ne_mean): 6dof harsh 0.342 ->
# 0.163 m, paper4dof harsh 0.359 -> 0.141 m. It is not the default: on a DVL without that bias
# (Monte Carlo, docs/results/ekf.md) the extra states cost accuracy, horizontal RMSE
# 0.040 -> 0.063 m, and make the filter conservative (bias-state NEES ~0.4).
/**/ekf:
  ros__parameters:
    extra_states: ned_velocity_bias
    extra_states_sigma: 0.0005        # bias random walk (m/s/sqrt(s))
