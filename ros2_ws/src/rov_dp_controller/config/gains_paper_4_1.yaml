# Sec. 4.1 simulation gains (Appendix B): no PE; full state feedback.
/**/dp_controller:
  ros__parameters:
    controller: adaptive-backstepping
    K1: [5.0, 5.0, 5.0, 1.0]
    K2: [30.0, 30.0, 30.0, 30.0]
    gamma: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0]
    ref_omega: [0.2, 0.2, 0.2, 0.5]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
