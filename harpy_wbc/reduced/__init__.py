"""Reduced models: the 3D linear inverted pendulum and its capture point."""
