"""Figures and replays of runs."""
