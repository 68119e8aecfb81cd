# scripts/tune.py --law adaptive-backstepping: best of 8 trials
/**/dp_controller:
  ros__parameters:
    K1:
    - 2.05469
    - 2.05469
    - 0.481987
    - 3.27337
    K2:
    - 35.1638
    - 35.1638
    - 558.221
    - 0.616029
    controller: adaptive-backstepping
    gamma:
    - 25.9951
    - 25.9951
    - 25.9951
    - 0.259951
    - 25.9951
    - 25.9951
    - 25.9951
    - 0.259951
    - 25.9951
    - 25.9951
    - 25.9951
    - 0.259951
    - 25.9951
    - 25.9951
    - 25.9951
