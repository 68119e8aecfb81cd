"""Net inspection (issue 28): the cases of ``scripts/net_inspection.py`` on the headless twin
with the net (the sim's forward DVL beams -> the net-relative estimator -> the supervisor's net
modes), measured on ground truth against the issue's limits, and the camera coverage of the net.

- coverage.py: the camera footprint on the net, the azimuth x depth coverage grid (pure);
- metrics.py: the metrics on ground truth (pure);
- cases.py: the cases (scenario, metrics, limits);
- runner.py: a case on the twin (headless.Twin with the sim's ``dvl_forward`` on);
- report.py: net_inspection.json, .md, the figures and the coverage MCAP;
- inspection.py: the command line of scripts/net_inspection.py.
"""
