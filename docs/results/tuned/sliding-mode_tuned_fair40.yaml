# scripts/tune.py --law sliding-mode: best of 40 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 1.56278
    - 1.56278
    - 2.45972
    - 3.81002
    K2:
    - 36.5412
    - 36.5412
    - 385.352
    - 3.1729
    controller: sliding-mode
    smc_boundary:
    - 0.0119766
    - 0.0119766
    - 0.0119766
    - 0.0119766
    smc_gain_max:
    - 45.7531
    - 45.7531
    - 45.7531
    - 7.62552
    smc_gain_rate:
    - 2024.97
    - 2024.97
    - 2024.97
    - 202.497
