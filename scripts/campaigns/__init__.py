"""Campaigns of ``scripts/launch.py`` runs (scripts/campaign.py, scripts/tune.py,
scripts/reproduce.py --fair): spec (expansion of a campaign into runs), store (the resumable
result store and its table), engine (the backends: local worker
processes or Dask distributed), engine (runs a campaign on a backend), objective (the tuning
cost and the laws' search spaces), plots. docs/campaigns.md has the user's view."""
