"""Controllers: each maps a Measurement to a Command."""
