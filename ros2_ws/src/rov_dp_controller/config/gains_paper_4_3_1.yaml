# Sec. 4.3.1 disturbance-only adaptation (Appendix B): Gamma = 0 except g_z, tau_cN, tau_cE = 50.
# The model parameters are not adapted: psi_hat_initial holds the nominal Appendix A model
# (M, D_l, D_n), g_z and the current start at zero.
/**/dp_controller:
  ros__parameters:
    controller: disturbance-adaptive
    K1: [5.0, 5.0, 5.0, 1.0]
    K2: [30.0, 30.0, 30.0, 30.0]
    gamma: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 50.0, 50.0, 50.0]
    psi_hat_initial: [144.0, 162.0, 450.0, 18.2, 250.0, 200.0, 175.0, 15.0, 350.0, 350.0, 400.0, 75.0, 0.0, 0.0, 0.0]
    ref_omega: [0.2, 0.2, 0.2, 0.5]
    ref_zeta: [1.0, 1.0, 1.0, 1.0]
