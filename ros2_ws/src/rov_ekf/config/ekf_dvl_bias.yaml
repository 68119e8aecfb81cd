# EKF preset for a DVL whose velocity bias wanders fast (the sim's `harsh` profile: bias random
# walk 1e-3 m/s/sqrt(s); a poorly calibrated or aged DVL). The default filter (ekf.yaml) already
# carries the DVL's horizontal body-frame bias [b_u, b_v] as two states, with the `field` DVL's
# bias stability (2e-4 m/s/sqrt(s)); this preset lets those states move five times faster.
# Load it on top of ekf.yaml:
#   ./scripts/run --noise harsh --params ros2_ws/src/rov_ekf/config/ekf_dvl_bias.yaml
# Measured (scripts/plant_acceptance.py, 300 s station keeping, ne_mean): docs/results/plant.md.
/**/ekf:
  ros__parameters:
    extra_states: dvl_bias
    extra_states_sigma: 0.001         # bias random walk (m/s/sqrt(s)), the harsh DVL's
