# scripts/tune.py --law pd-bias: best of 8 trials
/**/dp_controller:
  ros__parameters:
    Kd:
    - 2.58417
    - 2.58417
    - 478.093
    - 0.0661272
    Kp:
    - 47.7417
    - 47.7417
    - 1076.1
    - 26.1826
    bias_time_constant:
    - 3.39498
    - 3.39498
    - 3.39498
    - 3.39498
    controller: pd-bias
