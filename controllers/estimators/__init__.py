"""ECU estimators: each sees sensor frames and the estimates it consumes, never the truth."""
