"""The simulated plant: MuJoCo built from Harpy's URDF."""
