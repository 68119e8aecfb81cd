# scripts/tune.py --law integral-backstepping: best of 8 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 1.63922
    - 1.63922
    - 0.281877
    - 5.79634
    K2:
    - 284.371
    - 284.371
    - 350.901
    - 0.231689
    K_I:
    - 307.101
    - 26.717
    - 168.236
    - 1.38403
    controller: integral-backstepping
