"""Logs, figures of merit and plots of runs."""
