# scripts/tune.py --law pd-bias: best of 40 trials
/**/dp_controller:
  ros__parameters:
    Kd:
    - 126.101
    - 126.101
    - 94.1068
    - 0.133978
    Kp:
    - 94.3856
    - 94.3856
    - 114.972
    - 4.15931
    bias_time_constant:
    - 12.6906
    - 12.6906
    - 12.6906
    - 12.6906
    controller: pd-bias
