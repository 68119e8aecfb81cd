# Sec. 4.2 simulation gains (Appendix B): PE in North, reference model omega = 1.
/**/dp_controller:
  ros__parameters:
    controller: adaptive-backstepping
    K1: [0.5, 0.5, 0.5, 0.5]
    K2: [30.0, 30.0, 30.0, 30.0]
    gamma: [1000.0, 50.0, 50.0, 50.0, 1000.0, 50.0, 50.0, 50.0, 300.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0]
    ref_omega: [1.0, 1.0, 1.0, 1.0]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
