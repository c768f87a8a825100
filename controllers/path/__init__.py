"""Path-following controllers (ECU side)."""
