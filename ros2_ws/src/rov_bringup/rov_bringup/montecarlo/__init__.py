"""The EKF Monte Carlo (its command line: scripts/ekf_montecarlo.py), in parts:

* ``truth``: the seeded truth runs (plant, PID on the true state, sensor samples with the
  figures of rov_sim's `field` profile);
* ``filters``: the filter configurations, the measurement variants (outliers, delay, dropout)
  and one filter over one truth run;
* ``metrics``: statistics over the runs and the report (nested sections) with its checks;
* ``report``: the console summary, docs/results/ekf.md and the plots.
"""
