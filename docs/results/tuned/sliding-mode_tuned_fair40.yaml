# scripts/tune.py --law sliding-mode: best of 40 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 1.90823
    - 1.90823
    - 1.26565
    - 0.968011
    K2:
    - 21.0385
    - 21.0385
    - 998.07
    - 1.91092
    controller: sliding-mode
    smc_boundary:
    - 0.0184902
    - 0.0184902
    - 0.0184902
    - 0.169724
    smc_gain_max:
    - 47.5748
    - 47.5748
    - 47.5748
    - 7.92914
    smc_gain_rate:
    - 6751.41
    - 6751.41
    - 6751.41
    - 675.141
