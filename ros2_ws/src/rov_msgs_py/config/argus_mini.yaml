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
# 6-DOF description (the `6dof` plant of the simulator; issue 4). DOF order [u, v, w, p, q, r].
# Consistent with the 4-DOF model above: M_RB + M_A, D_l, D_n in [u, v, w, r] equal the 4-DOF
# values (the yaw inertia about the CO is 13 kg m^2), and B - W = 98.1 N is the 4-DOF restoring
# force. CG 15 cm below the CB (at the CO): K_phi = M_theta = z_g W = 132.4 N m/rad, natural periods
# 2 pi sqrt(M_ii / K) = 2.0 s (roll) and 2.3 s (pitch), with the added inertia.
# Why 15 cm (an observation ROV with its foam on top; the paper gives no roll/pitch data): with a
# current through the relative velocity, the Munk moments (Z_wdot - Y_vdot) v_r w_r and
# (Z_wdot - X_udot) u_r w_r couple heave velocity into roll and pitch (about 50 N m per m/s of
# heave at the 0.18 m/s of the 50 N current), and a tilted vehicle turns vertical thrust into
# horizontal force. Measured offline (law + this plant, truth feedback, field gains, 200 s from
# rest): with 3 cm and 6 N m s of roll/pitch damping the vehicle capsized within 10 s of engaging
# DP; mean N-E error 0.103 m with 10 cm, 0.066 m with 15 cm / 40-60 N m s, 0.054 m with 20 cm
# (the 4-DOF plant: 0.029 m). scripts/bench_sim.py and tests/unit/test_sim_plant6dof.py use it.
six_dof:
  mass: 90.0                         # m (kg); W = m g = 882.9 N
  inertia_cg: [8.0, 11.0, 13.0]      # I_x, I_y, I_z about the CG (kg m^2), principal axes
  r_g: [0.0, 0.0, 0.15]              # centre of gravity (m, body FRD)
  r_b: [0.0, 0.0, 0.0]               # centre of buoyancy
  buoyancy_n: 981.0                  # B (N): 98.1 N net buoyancy
  added_mass: [54.0, 72.0, 360.0, 3.0, 5.0, 5.2]
  linear_damping: [250.0, 200.0, 175.0, 40.0, 40.0, 15.0]
  quadratic_damping: [350.0, 350.0, 400.0, 40.0, 40.0, 75.0]
  tether_point: [-0.25, 0.0, -0.15]  # where the tether pulls (m, body)
  thrusters:                         # dynamics of every thruster (limits above)
    time_constant_s: 0.12            # first-order lag of the thrust
    deadband: 0.03                   # |u| below: no thrust
    curve_linear: 0.85               # f / f_lim = a u' + (1 - a) u' |u'|, u' = (|u| - db) / (1 - db)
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
