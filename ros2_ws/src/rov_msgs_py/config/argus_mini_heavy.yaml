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
