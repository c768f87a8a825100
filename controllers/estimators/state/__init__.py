"""Vehicle-state estimators (seed 004): joint state and parameter estimation on ECU models."""
