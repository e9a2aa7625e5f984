"""Closed-form leg kinematics, joint saturation and encoder conversion (thesis ch. 4 and 6)."""
