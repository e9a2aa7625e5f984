"""Model-predictive control on the thruster-augmented LIP (CasADi)."""
