# scripts/tune.py --law integral-backstepping: best of 40 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 1.02904
    - 1.02904
    - 0.930207
    - 1.22845
    K2:
    - 110.975
    - 110.975
    - 72.2095
    - 6.41117
    K_I:
    - 3.23119
    - 7.35216
    - 7.02218
    - 9.07747
    controller: integral-backstepping
