"""Scripted pilots and missions (issue 26): the cases of ``scripts/missions.py``, each a
scenario of flying actions (mission.FLIGHT_KINDS) run on the headless twin or the graph, measured
on ground truth (metrics.py) against the issue's limits, reported as JSON, markdown and PNGs.

- flight.py: FlightLog, the per-frame log a run keeps (truth, dp/state, dp/wrench, answers);
- cases.py: the cases (scenario, metrics, limits);
- metrics.py: the metric functions (pure, on arrays);
- runner.py: a case on an engine (headless: headless.Twin; graph: suite.InProcessSuite);
- report.py: missions.json, missions.md and the figures.
"""
