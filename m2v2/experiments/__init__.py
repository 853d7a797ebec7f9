"""Scenarios and runs: the scenario file format, the runner that builds and simulates it."""
