"""Locomotion: the walking reference that drives the whole-body QP."""
