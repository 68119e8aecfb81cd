# Sec. 4.3.2 backstepping with integral augmentation, eq. 44 (Appendix B).
/**/dp_controller:
  ros__parameters:
    controller: integral-backstepping
    K1: [5.0, 5.0, 5.0, 1.0]
    K2: [30.0, 30.0, 30.0, 30.0]
    K_I: [50.0, 50.0, 20.0, 50.0]
    ref_omega: [0.2, 0.2, 0.2, 0.5]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
