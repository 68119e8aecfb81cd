"""rov_bringup: start-up and operation of the ROV DP suite (launcher, scenarios, operator node,
CLIs, fake ROV). The nodes of the DP loop live in rov_sim, rov_ekf, rov_dp_controller and
rov_bridge; this package only starts, commands and watches them."""
