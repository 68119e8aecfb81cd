# scripts/tune.py --law sliding-mode: best of 40 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 0.550853
    - 0.550853
    - 3.73835
    - 1.31998
    K2:
    - 253.049
    - 253.049
    - 232.267
    - 1.88984
    controller: sliding-mode
    smc_boundary:
    - 0.9891
    - 0.9891
    - 0.9891
    - 0.9891
    smc_gain_max:
    - 103.302
    - 103.302
    - 103.302
    - 17.217
    smc_gain_rate:
    - 199.1
    - 199.1
    - 199.1
    - 19.91
