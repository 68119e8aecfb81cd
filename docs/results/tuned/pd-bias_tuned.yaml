# scripts/tune.py --law pd-bias: best of 40 trials
/**/dp_controller:
  ros__parameters:
    Kd:
    - 0.720755
    - 0.720755
    - 29.5596
    - 0.202967
    Kp:
    - 81.9287
    - 81.9287
    - 738.797
    - 7.95959
    bias_time_constant:
    - 6.764
    - 6.764
    - 6.764
    - 6.764
    controller: pd-bias
