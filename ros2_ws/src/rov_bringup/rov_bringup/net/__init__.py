"""Net inspection (issue 28): the cases of ``scripts/net_inspection.py`` on the twin (the sim's
forward DVL beams -> the net-relative estimator -> the supervisor's net modes), measured on
ground truth against the issue's limits, and the camera coverage of the net.

- coverage.py: the camera footprint on the net, the azimuth x depth coverage grid (pure);
"""
