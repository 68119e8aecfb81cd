"""rov_ekf: asynchronous EKF (DVL, USBL, pressure, compass) -> odometry/filtered."""
