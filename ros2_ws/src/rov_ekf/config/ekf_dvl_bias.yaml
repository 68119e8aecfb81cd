# EKF preset for a DVL whose velocity bias wanders (the sim's `harsh` profile: bias random walk
# 1e-3 m/s/sqrt(s); a poorly calibrated or aged DVL): two more states, the DVL's horizontal
# velocity bias [b_u, b_v] in the body frame as a random walk (the DVL measures
# [u + b_u, v + b_v, w]). Load it on top of ekf.yaml:
#   ./scripts/run --noise harsh --params ros2_ws/src/rov_ekf/config/ekf_dvl_bias.yaml
# Measured (scripts/plant_acceptance.py, 300 s station keeping, ne_mean): see
# docs/results/plant.md. It is not the default: in the 140 s Monte Carlo of docs/results/ekf.md
# (field-level DVL bias or none) the bias states cannot converge and make the filter
# conservative (average NEES 8.13 below the 10-state band [8.80, 11.28]; RMSE 0.060 m).
/**/ekf:
  ros__parameters:
    extra_states: dvl_bias
    extra_states_sigma: 0.0005        # bias random walk (m/s/sqrt(s))
