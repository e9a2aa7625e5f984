"""State estimation: the thesis's IMU filter chain."""
