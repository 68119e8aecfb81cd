# scripts/tune.py --law sliding-mode: best of 8 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 0.475468
    - 0.475468
    - 0.175704
    - 0.517675
    K2:
    - 24.1673
    - 24.1673
    - 871.17
    - 0.769927
    controller: sliding-mode
    smc_boundary:
    - 0.292186
    - 0.292186
    - 0.292186
    - 0.292186
    smc_gain_max:
    - 512.45
    - 512.45
    - 512.45
    - 85.4084
    smc_gain_rate:
    - 17462.1
    - 17462.1
    - 17462.1
    - 1746.21
