"""Campaigns of launcher runs (scripts/campaign.py, scripts/tune.py, scripts/reproduce.py
--fair): spec (expansion of a campaign into runs), variations (the vehicle variations), store (the
resumable result store and its table), worker (one run on the machine that executes it), engine
(the backends, local worker processes or Dask distributed, and the loop that runs a campaign on
one), objective (the tuning cost and the laws' search spaces), tuning, fair, plots.
docs/campaigns.md has the user's view."""
