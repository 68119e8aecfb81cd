# scripts/tune.py --law adaptive-backstepping: best of 40 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 0.270881
    - 0.270881
    - 0.114552
    - 16.3763
    K2:
    - 26.4944
    - 26.4944
    - 19.1335
    - 0.183613
    controller: adaptive-backstepping
    gamma:
    - 92.3238
    - 92.3238
    - 92.3238
    - 0.923238
    - 92.3238
    - 92.3238
    - 92.3238
    - 0.923238
    - 92.3238
    - 92.3238
    - 92.3238
    - 0.923238
    - 92.3238
    - 92.3238
    - 92.3238
