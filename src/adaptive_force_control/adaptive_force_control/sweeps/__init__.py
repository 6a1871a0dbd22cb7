"""Scenario sweeps: a grid or list of scenario overrides run in parallel, one table and a map figure."""
