# A second vehicle: the Argus Mini with a 20 kg tooling skid (heavier, nearly neutral, CG lower).
# Same thruster layout (so the same allocation matrix); every other number is its own.
name: argus_mini_heavy
rigid_body_mass: [110.0, 110.0, 110.0, 16.0]
added_mass: [66.0, 88.0, 420.0, 6.4]
linear_damping: [290.0, 240.0, 210.0, 18.0]
quadratic_damping: [400.0, 400.0, 460.0, 85.0]
restoring: [0.0, 0.0, 9.9, 0.0]                  # B - W = 1089 - 1079.1 N
thrusters:
  - {name: thruster_1, position: [0.202, -0.216, 0.0], azimuth_deg: 35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_2, position: [-0.202, 0.216, 0.0], azimuth_deg: -35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_3, position: [0.195, -0.265, 0.0], azimuth_deg: -35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_4, position: [-0.195, 0.265, 0.0], azimuth_deg: 35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_5, position: [0.0, 0.0, 0.0], azimuth_deg: 0.0, elevation_deg: -90.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_6, position: [0.0, 0.0, 0.0], azimuth_deg: 0.0, elevation_deg: -90.0, max_forward_n: 117.0, max_reverse_n: 95.0}
slew_rate_per_s: 1.5
six_dof:
  mass: 110.0
  inertia_cg: [[10.0, 0.0, 0.2], [0.0, 13.5, 0.0], [0.2, 0.0, 16.0]]
  r_g: [0.0, 0.0, 0.10]
  r_b: [0.0, 0.0, 0.0]
  buoyancy_n: 1089.0
  added_mass: [66.0, 88.0, 420.0, 4.0, 6.0, 6.4]
  linear_damping: [290.0, 240.0, 210.0, 24.0, 24.0, 18.0]
  quadratic_damping: [400.0, 400.0, 460.0, 24.0, 24.0, 85.0]
  tether_point: [-0.25, 0.0, -0.15]
  thrusters: {time_constant_s: 0.15, deadband: 0.04, curve_linear: 0.8}
# Forward-looking DVL (issue 28: net inspection; rov_msgs_py/dvl_forward.py): a Water Linked A50
# turned forward, 4 beams at 22.5 deg from its boresight. Mount: position in base_link_frd (m),
# orientation roll/pitch/yaw (deg, ZYX, sensor -> body): pitch 90 puts the boresight on body +x.
# The sim simulates it, and the estimator fits the net plane to it, only when enabled.
dvl_forward:
  enabled: false
  position: [0.35, 0.0, 0.0]
  rpy_deg: [0.0, 90.0, 0.0]
  beam_tilt_deg: 22.5
  beam_azimuths_deg: [45.0, 135.0, 225.0, 315.0]  # about the boresight, from the sensor x to y
  min_range_m: 0.05
  max_range_m: 50.0
  max_incidence_deg: 70.0    # beam to net normal; beyond: no usable return (grazing)
  rate_hz: 5.0
  range_sigma_m: 0.01        # range noise hypot(sigma0, frac * range)
  range_sigma_frac: 0.005
  velocity_sigma_m_s: 0.01
  dropout_prob: 0.0          # random per-beam dropout probability per sample
  field_of_view_deg: 2.2     # sensor_msgs/Range field_of_view
