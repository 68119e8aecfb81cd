# Sec. 4.3.1 disturbance-only adaptation (Appendix B): Gamma = 0 except g_z, tau_cN, tau_cE = 50.
# The model parameters are not adapted: they keep psi_hat_initial, the same prior as the proposed
# law's (zero here, like the 4.1 run of adaptive-backstepping; scripts/reproduce also runs both
# from the nominal Appendix A model, see docs/results/table1.md).
/**/dp_controller:
  ros__parameters:
    controller: disturbance-adaptive
    K1: [5.0, 5.0, 5.0, 1.0]
    K2: [30.0, 30.0, 30.0, 30.0]
    gamma: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 50.0, 50.0, 50.0]
    psi_hat_initial: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    ref_omega: [0.2, 0.2, 0.2, 0.5]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
