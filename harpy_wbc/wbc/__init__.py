"""The whole-body QP: Pinocchio dynamics allocate ground reaction forces and thruster forces."""
