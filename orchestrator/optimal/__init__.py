"""Fuel-optimal shifting: the dynamic-programming bound over the gear, and a schedule tuned toward it."""
