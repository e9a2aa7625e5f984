"""The simulated plant: MuJoCo built from Harpy's URDF."""

from harpy_wbc.sim.imu import ImuNoise
from harpy_wbc.sim.plant import HarpyPlant, PlantConfig

__all__ = ["HarpyPlant", "ImuNoise", "PlantConfig"]
