"""Gait building blocks: Bezier curves, the thesis's swing curve, gait schedules."""
