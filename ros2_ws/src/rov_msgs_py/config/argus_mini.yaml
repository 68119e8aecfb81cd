# Argus Mini-like observation ROV: the vehicle of Ohrem et al. (2022), Appendix A.
# One description shared by the simulator (plant) and the thrust allocator. SI units,
# body frame forward-right-down (base_link_frd), origin at the centre of origin (CO).
name: argus_mini
# 4-DOF control plant model [surge u, sway v, heave w, yaw r] (paper eqs. 1-2)
rigid_body_mass: [90.0, 90.0, 90.0, 13.0]        # M_RB diagonal (kg, kg m^2)
added_mass: [54.0, 72.0, 360.0, 5.2]             # M_A diagonal
linear_damping: [250.0, 200.0, 175.0, 15.0]      # D_l diagonal
quadratic_damping: [350.0, 350.0, 400.0, 75.0]   # D_n(nu) = diag(k |nu|)
restoring: [0.0, 0.0, 98.1, 0.0]                 # g: net buoyancy 98.1 N (positively buoyant)
# Thrusters: position (m) and unit direction in the body frame; forward/reverse thrust limits (N).
# Positions and directions reproduce the Appendix A allocation matrix exactly (alpha = 35 deg);
# the yaw lever arms are the b1..b4 of Appendix A.
thrusters:
  - {name: thruster_1, position: [0.202, -0.216, 0.0], azimuth_deg: 35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_2, position: [-0.202, 0.216, 0.0], azimuth_deg: -35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_3, position: [0.195, -0.265, 0.0], azimuth_deg: -35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_4, position: [-0.195, 0.265, 0.0], azimuth_deg: 35.0, elevation_deg: 0.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_5, position: [0.0, 0.0, 0.0], azimuth_deg: 0.0, elevation_deg: -90.0, max_forward_n: 117.0, max_reverse_n: 95.0}
  - {name: thruster_6, position: [0.0, 0.0, 0.0], azimuth_deg: 0.0, elevation_deg: -90.0, max_forward_n: 117.0, max_reverse_n: 95.0}
# Normalized command u in [-1, 1] -> thrust: f = u * max_forward (u >= 0), u * max_reverse (u < 0)
slew_rate_per_s: 1.5      # Appendix A rate slew limiter on the normalized command
